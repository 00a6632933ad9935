"""The engine's indirect light from baked probe grids against Cycles with full global illumination
(issue 14, item 1): the same scene, the same rig sky and sun, a grid baked by the project's own
operator. Outdoors (a yard: ground, wall, blocks) the grid brings the sky's occlusion and, through
its sun transfer, the sunlight bounced off the ground into the shadows; indoors (a closed room with
one window) it keeps the room dark instead of lit by the whole sky.

Scores (gi_scenes.indirect_mask and gi_scenes.scores, shared with tools/bench_gi.py): PSNR over
the frame (display-referred, es.psnr) and the mean relative error over the pixels the sun does not
reach directly ("indirect-lit": a Cycles render of the sun's direct light alone is black there),
both against Cycles with 6 diffuse bounces. Printed, and held a margin
under what was measured here."""
import math

import bpy
import numpy as np
import pytest

import engine_scenes as es
import gi_scenes as gs
import harness


def _compare(scene, tmp_path, box, samples, spp):
    mask = gs.indirect_mask(scene, tmp_path)
    gs.cycles_gi(scene, spp)
    ref = es.render(scene, "CYCLES", str(tmp_path / "cycles.exr"))
    scene.firmament_render.samples = 4
    before = es.render(scene, "FIRMAMENT", str(tmp_path / "sky_only.exr"))
    gs.add_grid(scene, *box, samples=samples)
    gs.bake(tmp_path)
    after = es.render(scene, "FIRMAMENT", str(tmp_path / "probes.exr"))
    es.comparison_png(str(tmp_path / "gi.png"), [ref, before, after])
    return ref, before, after, mask


def test_yard_with_a_probe_grid_against_cycles_full_gi(tmp_path):
    scene = gs.yard(harness.new_scene(), 80, 48)
    assert scene.world.light_settings.distance == 1.0     # the rig's world: SSAO is local occlusion
    ref, before, after, mask = _compare(scene, tmp_path, gs.YARD_GRID, 32, 128)
    db0, rel0 = gs.scores(before, ref, mask)
    db1, rel1 = gs.scores(after, ref, mask)
    print(f"yard: sky only {db0:.2f} dB, indirect-lit mean rel err {rel0:.3f}; "
          f"probes {db1:.2f} dB, {rel1:.3f} ({mask.mean() * 100:.0f} % of pixels indirect-lit)")
    assert mask.mean() > 0.1
    assert db1 >= 28.0 and db1 > db0 + 1.0
    assert rel1 <= 0.12 and rel1 < rel0


def test_room_with_a_window_against_cycles_full_gi(tmp_path):
    """The closed room: the grid keeps it dark. Its sun bounce through the 9-coefficient sun transfer
    is too bright here (the window lets the late-morning sun in over a narrow range of directions,
    which 9 coefficients of the sun's direction blur into neighbouring ones); the grid's Sun Bounce
    off leaves the sky's transfer alone. Both are measured and printed: the acceptance's 15 % for an
    interior is not met yet (see the issue's notes)."""
    scene = gs.room(harness.new_scene(), 64, 40)
    ref, before, after, mask = _compare(scene, tmp_path, gs.ROOM_GRID, 32, 128)
    grid = [o for o in scene.objects if o.type == 'EMPTY' and o.firmament_probe.is_grid][0]
    grid.firmament_probe.use_sun_bounce = False
    no_bounce = es.render(scene, "FIRMAMENT", str(tmp_path / "probes_no_sun_bounce.exr"))
    db0, rel0 = gs.scores(before, ref, mask)
    db1, rel1 = gs.scores(after, ref, mask)
    db2, rel2 = gs.scores(no_bounce, ref, mask)
    print(f"room: sky only {db0:.2f} dB, indirect-lit mean rel err {rel0:.3f}; probes {db1:.2f} dB, {rel1:.3f}; "
          f"without the sun bounce {db2:.2f} dB, {rel2:.3f}; mean radiance there: Cycles {ref[mask].mean():.5f}, "
          f"sky only {before[mask].mean():.5f}, probes {after[mask].mean():.5f}, no sun bounce "
          f"{no_bounce[mask].mean():.5f}")
    # the sky alone lights the closed room 9x too bright; the grid brings it to Cycles' order
    assert before[mask].mean() > 4.0 * ref[mask].mean()
    assert db1 > db0 + 6.0 and rel1 < 0.25 * rel0
    assert db2 > db0 + 10.0 and rel2 < 0.1 * rel0


def test_a_moving_grid_lights_like_a_fresh_bake_in_its_turned_pose(tmp_path):
    """A wagon (floor, roof, three walls: open on one side) with a grid and the camera parented to it,
    baked at rest, then turned 180 degrees (its open side from the sun to away from it): the engine's probe light with the kept bake (its SH turned
    with the wagon, the talk's moving probes) against a fresh bake in the turned pose, through the
    probe-irradiance debug view (a white diffuse surface lit by the world alone): within 5 %."""
    scene = harness.new_scene()
    es._base_render_settings(scene)
    scene.render.resolution_x, scene.render.resolution_y = 48, 32
    gs.rig(scene, hour=12.0, month=12)          # a low winter noon sun from the south
    wagon = bpy.data.objects.new("wagon", None)
    scene.collection.objects.link(wagon)
    mat = gs.grey("wagon grey", 0.6)
    for name, centre, size in (("floor", (0, 0, -0.05), (4.2, 2.2, 0.1)), ("roof", (0, 0, 2.05), (4.2, 2.2, 0.1)),
                               ("back", (0, 1.05, 1.0), (4.2, 0.1, 2.0)), ("left", (-2.05, 0, 1.0), (0.1, 2.2, 2.0)),
                               ("right", (2.05, 0, 1.0), (0.1, 2.2, 2.0))):
        gs.slab(scene, name, centre, size, mat).parent = wagon
    grid = gs.add_grid(scene, (0, 0, 1.0), (1.95, 1.0, 0.95), (4, 3, 2), samples=64)
    grid.parent = wagon
    es.camera(scene, (0.0, -4.5, 1.0), (math.radians(90), 0, 0), lens=20.0)
    scene.camera.parent = wagon
    gs.bake(tmp_path)
    scene.firmament_render.debug_view = "PROBES"
    scene.firmament_render.samples = 2
    rest = es.render(scene, "FIRMAMENT", str(tmp_path / "rest.exr"))
    wagon.rotation_euler = (0.0, 0.0, math.radians(180))
    bpy.context.view_layer.update()
    kept = es.render(scene, "FIRMAMENT", str(tmp_path / "kept.exr"))
    grid.firmament_probe.uid = ""                   # a new cache entry: baked again where it stands
    assert bpy.ops.firmament.probe_bake(scope='ALL') == {'FINISHED'}
    fresh = es.render(scene, "FIRMAMENT", str(tmp_path / "fresh.exr"))
    inside = fresh.mean(-1) > 0.0
    rel = float(np.abs(kept[inside] - fresh[inside]).mean() / fresh[inside].mean())
    # the turn matters: the wagon as it stood is lit otherwise
    moved = float(np.abs(rest[inside] - fresh[inside]).mean() / fresh[inside].mean())
    print(f"moving grid turned 180 degrees: kept bake vs fresh bake, mean relative difference {rel:.4f} "
          f"(the wagon at rest vs turned: {moved:.4f})")
    assert inside.mean() > 0.5
    assert rel <= 0.05 and moved > 3.0 * rel


@pytest.mark.parametrize("frame", [66, 121])
def test_the_demo_scene_with_its_grid_at_dawn_and_noon(tmp_path, frame):
    """`make demo`'s scene (tools/demo_scene.py: ground, cube, sphere, monkey; the clouds off, which
    have their own tests) with the demo's probe grid, at dawn (frame 66, 06:30) and noon (121): the
    indirect-lit surfaces (the sky's pixels left out) and the whole frame."""
    import os
    import sys
    sys.path.insert(0, os.path.join(harness.ROOT, "tools"))
    import demo_scene
    scene = demo_scene.build(bpy, resolution=(96, 54))
    scene.firmament.use_clouds = False
    scene.firmament.use_far_fog = False     # the GI is measured here, not the far fog (test_engine_far_fog.py)
    scene.frame_set(frame)
    es._base_render_settings(scene)
    surfaces = gs.surface_mask(scene, tmp_path)
    ref, before, after, mask = _compare(scene, tmp_path, ((0.0, 0.5, 1.0), (4.5, 3.0, 0.7), (12, 8, 2)), 32, 128)
    mask = mask & surfaces
    db0, rel0 = gs.scores(before, ref, mask)
    db1, rel1 = gs.scores(after, ref, mask)
    print(f"demo frame {frame}: sky only {db0:.2f} dB, indirect-lit mean rel err {rel0:.3f}; "
          f"probes {db1:.2f} dB, {rel1:.3f} ({mask.mean() * 100:.0f} % of pixels indirect-lit surfaces, "
          f"{surfaces.mean() * 100:.0f} % surfaces); mean there: Cycles {ref[mask].mean():.5f}, "
          f"sky only {before[mask].mean():.5f}, probes {after[mask].mean():.5f}")
    assert 0.02 < mask.mean() < surfaces.mean()
    assert db1 >= 28.0
    assert rel1 <= 0.10 * 1.2
