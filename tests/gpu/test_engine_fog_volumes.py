"""Fog Volume objects (issue 15 item 3: "drawn by the engine's froxels and by Cycles and EEVEE as
ordinary volumes with the same density, colour and fade") against Cycles, the outside oracle, with
the add-on's own material: the box Add > Firmament Fog Volume makes, coloured, faded and rotated, in
front of a black backdrop 60 m away, lit by the sun from the side (tests/gpu/test_engine_fog.py's
frame, the weather's fog off).

The engine's sun-lit image is the difference of two renders, the sun shown and hidden (the sky's
ambient in-scatter cancels); Cycles renders the sun alone (everything else hidden, a black world),
single scattering (`volume_bounces = 0`), and EEVEE the same (2-pixel volume tiles, 64 slices).
PSNR on linear values against the Cycles image's peak; means within 5 % per channel.

Measured (4-pixel froxels): engine 45.3 dB, x1.004 in every channel; EEVEE 50.1 dB, x(0.997, 1.000,
0.988). The engine's light through the box is dimmed by the box itself (the chord's faded density,
8 midpoint points): without the fade counted it was x0.94. Found on the way: a new world in Blender
5.x is grey 0.05 whatever `use_nodes = False` says (engine_scenes.black_world); it had added its
in-scatter to the Cycles side of the lamp and shaft tests too (spot x0.989 -> 1.003, shafts x0.987
-> 1.009). Bad input: a box of zero scale and one of huge density render finite
frames, the panel and the sync saying why the first draws nothing; a mirrored box is the same box."""
import math

import bpy
import numpy as np

import engine_scenes as es
import test_engine_fog as tef
from bl_ext.user_default.firmament.addon import fog_volumes
from bl_ext.user_default.firmament.addon.engine import sync

COLOUR = (0.9, 0.6, 0.35)


def _volume(scene, cam, distance=14.0, scale=(4.0, 3.0, 2.0), density=0.08):
    m = np.array(cam.matrix_world.to_3x3())
    forward = -m[:, 2]
    centre = np.array(cam.location) + distance * forward + np.array([0.0, 0.0, 0.3])
    with bpy.context.temp_override(scene=scene, collection=scene.collection):
        obj = fog_volumes.new_volume(bpy.context, location=tuple(centre), scale=scale, density=density)
    p = obj.firmament_fog
    p.color, p.fade, p.anisotropy = COLOUR, 0.25, 0.3
    obj.rotation_euler = (0.0, 0.0, math.atan2(forward[1], forward[0]) + 0.5)
    return obj


def _sun_only(scene, sun, box, tmp_path, engine="CYCLES"):
    keep = {sun.name, scene.camera.name, box.name}
    hidden = [o for o in scene.objects if o.name not in keep and not o.hide_render and      # the black
              not (o.type == 'MESH' and o.data.materials and o.data.materials[0].name == "backdrop")]  # backdrop stays
    for o in hidden:
        o.hide_render = True
    world, scene.world = scene.world, es.black_world()
    c = scene.cycles
    c.samples, c.max_bounces, c.volume_bounces, c.transparent_max_bounces = 256, 0, 0, 0
    c.use_adaptive_sampling = False
    e = scene.eevee
    e.volumetric_start, e.volumetric_end = 0.5, 40.0
    e.volumetric_tile_size, e.volumetric_samples, e.volumetric_sample_distribution = '2', 64, 0.5
    e.use_volumetric_shadows, e.taa_render_samples = True, 16
    try:
        return es.render(scene, engine, str(tmp_path / f"{engine.lower()}.exr"))
    finally:
        scene.world = world
        for o in hidden:
            o.hide_render = False


def test_a_fog_volume_matches_cycles(tmp_path):
    scene, sun, backdrop, cam, _ = tef._scene(0.0, 0.0)
    backdrop.node_tree.nodes["Emission"].inputs["Strength"].default_value = 0.0
    scene.firmament_render.fog_froxel_px = 4
    box = _volume(scene, cam)
    assert box.data.materials[0].name == fog_volumes.MATERIAL
    with_sun = es.render(scene, "FIRMAMENT", str(tmp_path / "with.exr"))
    sun.hide_render = True
    without = es.render(scene, "FIRMAMENT", str(tmp_path / "without.exr"))
    sun.hide_render = False
    ours = with_sun - without
    ref = _sun_only(scene, sun, box, tmp_path)
    eevee = _sun_only(scene, sun, box, tmp_path, "BLENDER_EEVEE")
    p = 10 * np.log10(ref.max() ** 2 / np.mean((ours - ref) ** 2))
    ratio = ours.reshape(-1, 3).mean(0) / ref.reshape(-1, 3).mean(0)
    p_eevee = 10 * np.log10(ref.max() ** 2 / np.mean((eevee - ref) ** 2))
    ratio_eevee = eevee.reshape(-1, 3).mean(0) / ref.reshape(-1, 3).mean(0)
    es.comparison_png(str(tmp_path / "fog_volume.png"), [ours, ref, eevee], exposure=0.0)
    print(f"fog volume (density 0.08, colour {COLOUR}, fade 0.25, g 0.3) vs Cycles: engine {p:.1f} dB, "
          f"mean x{np.round(ratio, 3)}; EEVEE {p_eevee:.1f} dB, x{np.round(ratio_eevee, 3)} (Cycles peak {ref.max():.3f})")
    lit = ref.sum(-1) > 0.05 * ref.sum(-1).max()
    assert 0.05 < lit.mean() < 0.6                           # the box covers part of the frame, not all
    colour = ref[lit].mean(0) / ref[lit].mean(0).max()
    assert colour[2] < 0.6 * colour[0]                       # its colour scatters
    assert p >= 30.0, p
    assert np.all(np.abs(ratio - 1.0) <= 0.05), ratio
    assert p_eevee >= 35.0, p_eevee                          # EEVEE's froxels (2 px tiles, 64 samples)
    assert np.all(np.abs(ratio_eevee - 1.0) <= 0.05), ratio_eevee


def test_bad_fog_volumes_render_something_sensible(tmp_path):
    """Zero scale: no fog, a warning (sync) and a panel note; a negative scale: the same box as the
    positive one; a huge density: an opaque box, finite."""
    scene, sun, backdrop, cam, _ = tef._scene(0.0, 0.0)
    flat = _volume(scene, cam, scale=(4.0, 0.0, 2.0))
    empty = es.render(scene, "FIRMAMENT", str(tmp_path / "flat.exr"))
    assert np.all(np.isfinite(empty))
    data = sync.SceneSync().sync(bpy.context.evaluated_depsgraph_get())
    assert len(data.fog_volumes) == 0 and any("zero scale" in w for w in data.warnings)
    assert any("zero scale" in n for n in fog_volumes.notes(flat))
    bpy.data.objects.remove(flat)
    clear = es.render(scene, "FIRMAMENT", str(tmp_path / "clear.exr"))
    np.testing.assert_allclose(empty, clear, atol=1e-6)
    mirrored = _volume(scene, cam, scale=(-4.0, 3.0, 2.0))        # a negative scale: the same box
    flipped = es.render(scene, "FIRMAMENT", str(tmp_path / "mirrored.exr"))
    mirrored.scale.x = 4.0
    straight = es.render(scene, "FIRMAMENT", str(tmp_path / "straight.exr"))
    assert np.abs(straight - clear).max() > 0.01
    np.testing.assert_allclose(flipped, straight, atol=1e-5)
    bpy.data.objects.remove(mirrored)
    dense = _volume(scene, cam, density=1e9)
    assert dense.firmament_fog.density == fog_volumes.fog.MAX_VOLUME_DENSITY     # clamped by the property
    thick = es.render(scene, "FIRMAMENT", str(tmp_path / "thick.exr"))
    assert np.all(np.isfinite(thick)) and np.abs(thick - clear).max() > 0.01
