"""Issue 14 item 5: emissive surfaces light other surfaces through the baked local-light SH of a
probe grid around them (they are in the bake's local pass: every lamp but the rig's and every
emitter on, the world black), and are listed as lighting nothing otherwise (the engine draws an
emitter but has no area light for it). The scene: a closed grey room, no window, no world light,
an emissive panel under its ceiling; Cycles with full GI (512 spp) is the reference.

Measured here (64x40): without a grid the panel lights nothing (and the render says so); with a
5x5x4 local-light grid 22.2 dB, mean ratio 1.034, mean relative error 0.274 over the surfaces the
panel lights (Cycles' own noise at 512 spp is a part of that: two 128-spp renders of the room with
a window differ by 0.24)."""
import math

import bpy
import numpy as np

import engine_scenes as es
import gi_scenes as gs
import harness
from bl_ext.user_default.firmament.addon.engine import render_engine


def _room(scene):
    es._base(scene, 64, 40)
    mat = gs.grey()
    t = 0.2
    gs.slab(scene, "floor", (0, 0, -t / 2), (4 + 2 * t, 4 + 2 * t, t), mat)
    gs.slab(scene, "ceiling", (0, 0, 3 + t / 2), (4 + 2 * t, 4 + 2 * t, t), mat)
    gs.slab(scene, "north", (0, 2 + t / 2, 1.5), (4 + 2 * t, t, 3), mat)
    gs.slab(scene, "south", (0, -2 - t / 2, 1.5), (4 + 2 * t, t, 3), mat)
    gs.slab(scene, "east", (2 + t / 2, 0, 1.5), (t, 4, 3), mat)
    gs.slab(scene, "west", (-2 - t / 2, 0, 1.5), (t, 4, 3), mat)
    panel = es.emissive("panel", lambda tree, em: setattr(em.inputs["Strength"], "default_value", 6.0))
    gs.slab(scene, "panel", (0.6, 0.4, 2.9), (1.2, 0.8, 0.05), panel)
    es.camera(scene, (-1.7, -1.7, 1.4), (math.radians(82), 0, math.radians(-40)), lens=16.0)
    return scene


def _grid(scene, mode):
    # the box holds the room's surfaces (its faces just inside the walls: those probes are invalid and
    # take their neighbours' light); a surface outside every grid box gets the (black) world
    g = gs.add_grid(scene, (0, 0, 1.5), (2.02, 2.02, 1.52), (5, 5, 4), samples=64, mode=mode)
    return g


def test_an_emitter_lights_the_room_through_a_local_light_grid(tmp_path):
    scene = _room(harness.new_scene())
    scene.firmament_render.samples = 4
    surfaces = gs.surface_mask(scene, tmp_path)
    gs.cycles_gi(scene, 512)
    ref = es.render(scene, "CYCLES", str(tmp_path / "cycles.exr"))
    before = es.render(scene, "FIRMAMENT", str(tmp_path / "no_grid.exr"))
    report = render_engine.last_report[scene.name]
    assert any("panel" in w and "lights nothing" in w for w in report["warnings"]), report["warnings"]
    # what the emitter lights (its own face excluded: that is drawn, not lit)
    panel = bpy.data.objects["panel"]
    panel.hide_render = True
    mask = surfaces & (es.render(scene, "CYCLES", str(tmp_path / "cycles_no_panel.exr")).max(-1) < 1e-4)
    panel.hide_render = False
    bright = ref.max(-1) > 1.0                               # the panel's face and its edges
    near = np.zeros_like(bright)
    for dy in (-1, 0, 1):
        for dx in (-1, 0, 1):
            near |= np.roll(np.roll(bright, dy, 0), dx, 1)
    mask &= ~near
    _grid(scene, 'LOCAL')
    gs.bake(tmp_path)
    after = es.render(scene, "FIRMAMENT", str(tmp_path / "grid.exr"))
    report = render_engine.last_report[scene.name]
    assert not any("lights nothing" in w for w in report["warnings"]), report["warnings"]
    db0, rel0 = gs.scores(before, ref, mask)
    db1, rel1 = gs.scores(after, ref, mask)
    ratio = gs.mean_ratio(after, ref, mask)
    print(f"emissive panel: no grid {db0:.1f} dB rel {rel0:.3f}; local-light grid {db1:.1f} dB rel {rel1:.3f}, "
          f"mean ratio {ratio:.3f} over {mask.mean() * 100:.0f} % of the frame")
    es.comparison_png(str(tmp_path / "emissive.png"), [ref, after, before])
    assert before[mask].mean() < 0.02 * ref[mask].mean()       # without a grid the panel lights nothing
    assert abs(ratio - 1.0) < 0.08, ratio
    assert rel1 < 0.33 and db1 > db0 + 10.0, (rel1, db0, db1)
