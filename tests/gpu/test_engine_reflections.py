"""The engine's time-of-day reflection probes (issue 14, item 2) against Cycles with full global
illumination: a glossy metal floor in the closed room with a window (tests/gpu/gi_scenes.py), a
probe grid and a reflection probe baked by the project's own operators. Without the reflection
probe the floor reflects the sky occluded by the grid (a dim blur of the sky's colour); with it, the
room as the probe saw it, relit with the current sky (core.reflection_probe: A D_r + B + K_r M).
Screen-space reflections are off so the probe alone is measured. Then the hour changes: the kept
bake, relit, against a fresh bake at the new hour.

Scores: mean relative error over the floor's pixels (an object mask rendered by Cycles) and PSNR
over the frame (display-referred, es.psnr), printed, and held a margin under what was measured."""
import bpy
import numpy as np

import engine_scenes as es
import gi_scenes as gs
import harness


def _emission(name, value):
    m = bpy.data.materials.new(name)
    nt = m.node_tree
    nt.nodes.clear()
    em = nt.nodes.new("ShaderNodeEmission")
    em.inputs["Strength"].default_value = value
    out = nt.nodes.new("ShaderNodeOutputMaterial")
    nt.links.new(em.outputs[0], out.inputs["Surface"])
    return m


def _object_mask(scene, obj, tmp_path):
    """(H, W) bool: where `obj` is seen (a Cycles render with it white and everything else black)."""
    saved = [(o, list(o.data.materials)) for o in scene.objects if o.type == 'MESH']
    white, black = _emission("mask white", 1.0), _emission("mask black", 0.0)
    world_strength = None
    samples, bounces = scene.cycles.samples, scene.cycles.max_bounces
    try:
        for o, mats in saved:
            o.data.materials.clear()
            o.data.materials.append(white if o == obj else black)
        scene.cycles.samples, scene.cycles.max_bounces = 4, 0
        img = es.render(scene, "CYCLES", str(tmp_path / "mask.exr"))
    finally:
        for o, mats in saved:
            o.data.materials.clear()
            for m in mats:
                o.data.materials.append(m)
        scene.cycles.samples, scene.cycles.max_bounces = samples, bounces
        del world_strength
    return img.mean(-1) > 0.99


def _glossy_room(tmp_path, **room):
    scene = gs.room(harness.new_scene(), 64, 40, **room)
    floor = scene.objects["floor"]
    floor.data.materials.clear()
    floor.data.materials.append(es.principled("polished floor", (0.9, 0.9, 0.9), 0.2, metallic=1.0))
    grid = gs.add_grid(scene, (0, 0, 1.5), (2.02, 2.02, 1.52), (4, 4, 3), samples=32)
    # the grid's sun bounce through 9 coefficients rings for a sun off the window's directions (see
    # test_engine_gi): off, so the reflections are measured over the grid's sky light alone
    grid.firmament_probe.use_sun_bounce = False
    assert bpy.ops.firmament.reflection_probe_add('EXEC_DEFAULT', True) == {'FINISHED'}
    probe = bpy.context.view_layer.objects.active
    probe.location, probe.scale = (0.0, 0.0, 1.5), (2.0, 2.0, 1.5)
    probe.firmament_reflection.size, probe.firmament_reflection.samples = 16, 64
    probe.firmament_reflection.fade = 0.05
    bpy.context.view_layer.update()
    gs.bake(tmp_path)                                        # saves the file, bakes the grid
    assert bpy.ops.firmament.reflection_probe_bake() == {'FINISHED'}
    scene.firmament_render.use_ssr = False
    scene.firmament_render.samples = 4
    return scene, floor, probe


def test_a_reflection_probe_shows_the_room_in_a_glossy_floor(tmp_path):
    scene, floor, probe = _glossy_room(tmp_path)
    mask = _object_mask(scene, floor, tmp_path)
    gs.cycles_gi(scene, 256)
    ref = es.render(scene, "CYCLES", str(tmp_path / "cycles.exr"))
    with_probe = es.render(scene, "FIRMAMENT", str(tmp_path / "probe.exr"))
    probe.hide_render = True
    without = es.render(scene, "FIRMAMENT", str(tmp_path / "no_probe.exr"))
    probe.hide_render = False
    es.comparison_png(str(tmp_path / "reflections.png"), [ref, without, with_probe])
    db0, rel0 = gs.scores(without, ref, mask)
    db1, rel1 = gs.scores(with_probe, ref, mask)
    print(f"glossy floor in the room: grid only {db0:.2f} dB, floor mean rel err {rel0:.3f}; with the reflection "
          f"probe {db1:.2f} dB, {rel1:.3f}; floor mean: Cycles {ref[mask].mean():.5f}, grid only "
          f"{without[mask].mean():.5f}, probe {with_probe[mask].mean():.5f} ({mask.mean() * 100:.0f} % of pixels)")
    assert mask.mean() > 0.1
    # measured (256 spp): 24.4 -> 26.3 dB, floor error 1.14 -> 0.85
    assert db1 > db0 + 1.0 and rel1 < 0.85 * rel0


def _set_hour(scene, hour):
    scene.firmament.time_of_day = hour
    scene.frame_set(scene.frame_current)
    bpy.context.view_layer.update()


def test_a_reflection_probe_follows_the_time_of_day_without_a_rebake(tmp_path):
    """The glossy room turned to face north in December (no sun through its window all day: its
    light is the sky's, which the talk's relighting S_n D_r follows), its probe baked at 10:00 and
    drawn at 15:45 (a low sun, a dimmer and warmer sky): the kept bake relit with the afternoon's
    sky colour against a fresh bake at 15:45, and against what the morning's bake shows unchanged
    (the probe component of the morning picture, same grid light as now: the error relighting
    removes)."""
    scene, floor, probe = _glossy_room(tmp_path, north_window=True, month=12)
    scene.firmament.time_of_day = 10.0
    scene.frame_set(scene.frame_current)
    assert bpy.ops.firmament.reflection_probe_bake() == {'FINISHED'}
    mask = _object_mask(scene, floor, tmp_path)
    morning = es.render(scene, "FIRMAMENT", str(tmp_path / "morning.exr"))
    _set_hour(scene, 15.75)
    kept = es.render(scene, "FIRMAMENT", str(tmp_path / "kept.exr"))
    gs.cycles_gi(scene, 256)
    ref = es.render(scene, "CYCLES", str(tmp_path / "cycles.exr"))
    probe.firmament_reflection.uid = ""
    assert bpy.ops.firmament.reflection_probe_bake() == {'FINISHED'}
    fresh = es.render(scene, "FIRMAMENT", str(tmp_path / "fresh.exr"))
    es.comparison_png(str(tmp_path / "relit.png"), [ref, morning, kept, fresh])
    db_kept, rel_kept = gs.scores(kept, ref, mask)
    db_fresh, rel_fresh = gs.scores(fresh, ref, mask)
    drift = float(np.abs(kept[mask] - fresh[mask]).mean() / fresh[mask].mean())
    change = float(np.abs(morning[mask] - fresh[mask]).mean() / fresh[mask].mean())
    print(f"north room, probe baked at 10:00, drawn at 15:45: kept and relit {db_kept:.2f} dB, floor err {rel_kept:.3f}; "
          f"fresh bake {db_fresh:.2f} dB, {rel_fresh:.3f}; kept vs fresh {drift:.3f} (the morning's floor vs "
          f"the afternoon's {change:.3f}); floor mean: Cycles {ref[mask].mean():.5f}, kept {kept[mask].mean():.5f}, "
          f"fresh {fresh[mask].mean():.5f}, morning {morning[mask].mean():.5f}")
    assert change > 0.2
    assert drift < 0.5 * change
    assert rel_kept < rel_fresh + 0.05
