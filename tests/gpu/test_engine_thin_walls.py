"""Thin geometry in shadow (issue 13, item 4): a flat hollow box with a 1 cm roof 4 cm above its
inside floor, the sun outside, is dark inside in Cycles (direct light only); the engine's
sun-shadow biases were a fixed fraction of the cascade's depth range (~0.1 m with its 200 m caster
margin), so light leaked under anything closer than that (the helicopter cabin of the city scene,
NegativeScaleTest's checks behind their single-sided planes). Now they are metres of the cascade's
texel. Seen through the box's opening, the inside must stay as dark as Cycles keeps it."""
import math

import bpy
import numpy as np

import engine_scenes as es
import harness


def _cabin(scene):
    """A flat hollow box (2 m x 2 m, 6 cm tall inside, walls and roof 1 cm thick) open towards the
    camera, on a ground, under a high sun from behind: its inside floor lies 4 cm below the roof."""
    es._base(scene, 96, 48)
    es.camera(scene, (0.0, -3.0, 0.14), (math.radians(88), 0, 0), ortho_scale=0.3)
    grey = es.principled("wall", (0.6, 0.6, 0.6), 0.8)
    bpy.ops.mesh.primitive_cube_add(size=1.0, location=(0, 0, 0.04))
    outer = bpy.context.active_object
    outer.scale = (2.0, 2.0, 0.08)
    bpy.ops.mesh.primitive_cube_add(size=1.0, location=(0, -0.05, 0.04))
    inner = bpy.context.active_object
    inner.scale = (1.98, 2.1, 0.06)                   # through the near wall: the opening
    mod = outer.modifiers.new("hollow", "BOOLEAN")
    mod.object, mod.operation = inner, "DIFFERENCE"
    inner.hide_render = True
    inner.hide_viewport = True
    outer.data.materials.append(grey)
    es.add_mesh(scene, "primitive_plane_add", es.principled("ground", (0.5, 0.5, 0.5), 0.9), size=30.0)
    es.light(scene, "SUN", rotation=(math.radians(30), 0, math.radians(180)), energy=4.0, angle=0.0)
    return scene


def test_thin_walls_keep_the_sun_out_like_cycles(tmp_path):
    scene = _cabin(harness.new_scene())
    ref = es.render(scene, "CYCLES", str(tmp_path / "cycles.exr"))
    got = es.render(scene, "FIRMAMENT", str(tmp_path / "firmament.exr"))
    h, w = ref.shape[:2]
    # the inside (floor and back wall under the roof), seen through the opening: image rows top-down,
    # the opening spans heights 1-7 cm of the 30 cm view centred at 4 cm
    win = (slice(int(h * 0.42), int(h * 0.58)), slice(int(w * 0.2), int(w * 0.8)))
    inside_ref = float(ref[win].mean())
    inside_got = float(got[win].mean())
    # the floor in the open: 4 W/m^2 at 30 degrees from the zenith on albedo 0.6 (Lambert, E cos / pi)
    lit = 4.0 * math.cos(math.radians(30)) / math.pi * 0.6
    print(f"inside: Cycles {inside_ref:.4f}, engine {inside_got:.4f}; the floor unshadowed {lit:.4f}")
    # Cycles keeps the inside dark (the window also takes in a sliver of the lit ground: 0.086)
    assert inside_ref < 0.2 * lit
    # the engine too: measured 0.087 (before: 0.387, the floor under the 4 cm gap sunlit)
    assert abs(inside_got - inside_ref) < 0.02 * lit, (inside_got, inside_ref)
    # and the sun is on: the ground around the box is lit in both
    assert float(got.max()) > 0.5 * lit and float(ref.max()) > 0.5 * lit
