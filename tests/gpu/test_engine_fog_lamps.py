"""Local lamps in the engine's froxel fog (issue 15 item 1: "the local lights of the cluster lists with
their shadow tiles") against Cycles, the outside oracle: a point lamp and a spot lamp in homogeneous
fog in front of a black backdrop 60 m away.

The engine's frame needs the rig (its fog comes from the weather), so its lamp-only image is the
difference of two renders of the same frame, the lamp shown and hidden: the sun's and the sky's
in-scatter cancel. Cycles renders the lamp alone: everything else hidden, a black world, the fog as a
250 m box of Volume Scatter (sigma_s, the fog's g) plus Volume Absorption (sigma_a) around the
camera, single scattering (`volume_bounces = 0`). PSNR on linear values against the Cycles image's
peak; means within 5 % (the acceptance).

Measured: point 36.1 dB, mean x0.998; spot 37.5 dB, x1.003 (x0.997, x0.989 while the "black" world
was Blender 5's grey default: engine_scenes.black_world). With the lamps' light taken at the
froxel's centre only (no 2 x 2 x 2 points per froxel) the spot's mean was x0.76: its cone crosses
froxels whose centre lies outside it. A lamp at the frame's very corner (the apex on the edge, where
the fog lookup clamps to the outer froxels' centres) measured 24 dB, x1.15: not covered here."""
import math

import bpy
import numpy as np
import pytest

import engine_scenes as es
import test_engine_fog as tef
from bl_ext.user_default.firmament.core import fog

SIGMA, G = 0.04, 0.3


def _fog_box(scene, centre, size=250.0, sigma=SIGMA, g=G):
    """A box of Volume Scatter (sigma FOG_ALBEDO, anisotropy g) + Volume Absorption (the rest of sigma)."""
    mat = bpy.data.materials.new("fog box")
    nodes, links = mat.node_tree.nodes, mat.node_tree.links
    nodes.clear()
    scatter = nodes.new("ShaderNodeVolumeScatter")
    scatter.inputs["Color"].default_value = (1.0, 1.0, 1.0, 1.0)
    scatter.inputs["Density"].default_value = sigma * fog.FOG_ALBEDO
    scatter.inputs["Anisotropy"].default_value = g
    absorb = nodes.new("ShaderNodeVolumeAbsorption")
    absorb.inputs["Color"].default_value = (0.0, 0.0, 0.0, 1.0)
    absorb.inputs["Density"].default_value = sigma * (1.0 - fog.FOG_ALBEDO)
    add = nodes.new("ShaderNodeAddShader")
    links.new(scatter.outputs[0], add.inputs[0])
    links.new(absorb.outputs[0], add.inputs[1])
    out = nodes.new("ShaderNodeOutputMaterial")
    links.new(add.outputs[0], out.inputs["Volume"])
    bpy.ops.mesh.primitive_cube_add(size=1.0, location=tuple(centre))
    box = bpy.context.active_object
    box.scale = (size, size, size) if isinstance(size, (int, float)) else tuple(size)
    box.data.materials.append(mat)
    return box


def _cycles_lamp_only(scene, lamp, tmp_path, name):
    keep = {lamp.name, scene.camera.name, "backdrop"}
    hidden = [o for o in scene.objects if o.name not in keep and not o.hide_render and
              not (o.type == 'MESH' and o.data.materials and o.data.materials[0].name == "backdrop")]
    for o in hidden:
        o.hide_render = True
    world, scene.world = scene.world, es.black_world()
    box = _fog_box(scene, scene.camera.location)
    c = scene.cycles
    c.samples, c.max_bounces, c.volume_bounces, c.transparent_max_bounces = 512, 0, 0, 0
    c.use_adaptive_sampling = False
    try:
        return es.render(scene, "CYCLES", str(tmp_path / f"{name}_cycles.exr"))
    finally:
        bpy.data.objects.remove(box)
        scene.world = world
        for o in hidden:
            o.hide_render = False


@pytest.mark.parametrize("kind", ["POINT", "SPOT"])
def test_a_lamp_in_fog_matches_cycles(tmp_path, kind):
    scene, sun, backdrop, cam, _ = tef._scene(SIGMA, G)
    backdrop.node_tree.nodes["Emission"].inputs["Strength"].default_value = 0.0
    m = np.array(cam.matrix_world.to_3x3())
    right, up, forward = m[:, 0], m[:, 1], -m[:, 2]
    eye = np.array(cam.location)
    if kind == "POINT":
        pos = eye + 12.0 * forward + 2.5 * right + 0.8 * up
        lamp = es.light(scene, "POINT", tuple(pos), energy=400.0, shadow_soft_size=0.1)
    else:
        # in view on the left, aimed across the view and away: a beam through the fog
        pos = eye + 10.0 * forward - 2.5 * right + 1.2 * up
        aim = (forward * 1.0 + right * 1.0 - up * 0.25)
        aim /= np.linalg.norm(aim)
        lamp = es.light(scene, "SPOT", tuple(pos), energy=2000.0, shadow_soft_size=0.1,
                        spot_size=math.radians(35.0), spot_blend=0.3)
        lamp.rotation_euler = __import__("mathutils").Vector(tuple(-aim)).to_track_quat('Z', 'Y').to_euler()
    with_lamp = es.render(scene, "FIRMAMENT", str(tmp_path / "with.exr"))
    lamp.hide_render = True
    without = es.render(scene, "FIRMAMENT", str(tmp_path / "without.exr"))
    lamp.hide_render = False
    ours = with_lamp - without
    ref = _cycles_lamp_only(scene, lamp, tmp_path, kind.lower())
    p = 10 * np.log10(ref.max() ** 2 / np.mean((ours - ref) ** 2))
    ratio = ours.mean() / ref.mean()
    es.comparison_png(str(tmp_path / f"{kind.lower()}.png"), [ours, ref], exposure=0.0)
    print(f"{kind} lamp in fog sigma {SIGMA} g {G}: {p:.1f} dB, mean engine/Cycles {ratio:.3f} "
          f"(Cycles peak {ref.max():.3f}, mean {ref.mean():.4f})")
    assert ref.mean() > 1e-3                       # the lamp lights the fog visibly
    assert p >= 30.0, p                            # measured 36.1 (point), 37.5 (spot)
    assert abs(ratio - 1.0) <= 0.05, ratio
