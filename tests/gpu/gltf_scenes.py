"""Khronos glTF sample models (tests/assets/gltf, licences in its LICENSE.md) imported with
Blender's own glTF importer and set up for the engine-vs-Cycles comparison of issue 13: the model
framed by a camera looking at it, a sun, a grey world; Cycles direct light only (max_bounces 0: an
emissive surface reaches the camera but lights nothing, as glTF means it) with single-sided
materials culled for camera rays (glTF's rule: Cycles has no backface culling of its own, so the
reference's materials see a Backfacing x Is Camera Ray mix to Transparent): `cycles_reference`."""
import math
import os

import bpy
import mathutils
import numpy as np

import engine_scenes as es

ASSETS = os.path.join(os.path.dirname(os.path.dirname(os.path.abspath(__file__))), "assets", "gltf")

MODELS = {
    # name: (file, camera direction (from the model towards the camera), sun rotation)
    "AlphaBlendModeTest": ("AlphaBlendModeTest.glb", (0.0, -1.0, 0.35)),
    "EmissiveStrengthTest": ("EmissiveStrengthTest.glb", (0.0, -1.0, 0.2)),
    "MultiUVTest": ("MultiUVTest.glb", (0.25, -1.0, 0.3)),
    "NegativeScaleTest": ("NegativeScaleTest.glb", (0.0, -1.0, 0.25)),
    "NormalTangentMirrorTest": ("NormalTangentMirrorTest.glb", (0.0, -1.0, 0.2)),
    "TextureCoordinateTest": ("TextureCoordinateTest.glb", (0.0, -1.0, 0.1)),
    "TextureTransformTest": (os.path.join("TextureTransformTest", "TextureTransformTest.gltf"), (0.0, -1.0, 0.1)),
    "VertexColorTest": ("VertexColorTest.glb", (0.0, -1.0, 0.2)),
    "WaterBottle": (os.path.join("WaterBottle", "WaterBottle.gltf"), (0.6, -1.0, 0.3)),
}


def import_model(scene, name, width=192, height=108):
    """Import `name` into `scene` (empty), frame it, light it. Returns the imported mesh objects."""
    path, view = MODELS[name]
    es._base(scene, width, height)
    world = scene.world
    world.node_tree.nodes["Background"].inputs["Color"].default_value = (0.18, 0.18, 0.18, 1.0)
    world.node_tree.nodes["Background"].inputs["Strength"].default_value = 0.5
    before = set(bpy.data.objects)
    bpy.ops.import_scene.gltf(filepath=os.path.join(ASSETS, path))
    new = [o for o in bpy.data.objects if o not in before]
    for o in new:
        if o.type in ("CAMERA", "LIGHT"):
            bpy.data.objects.remove(o)
    meshes = [o for o in bpy.data.objects if o.type == "MESH" and o.name in scene.objects]
    bpy.context.view_layer.update()
    pts = np.array([o.matrix_world @ mathutils.Vector(c) for o in meshes for c in o.bound_box])
    lo, hi = pts.min(0), pts.max(0)
    centre = (lo + hi) / 2
    radius = float(np.linalg.norm(hi - lo)) / 2
    d = np.asarray(view, float)
    d /= np.linalg.norm(d)
    # glTF is Y-up: the importer turns it Z-up, so "up" here is +Z
    lens = 50.0
    fov = 2 * math.atan(36.0 / 2 / lens) * min(1.0, height / width)
    dist = radius / math.sin(fov / 2) * 1.02
    cam = es.camera(scene, tuple(centre + d * dist), (0, 0, 0), lens=lens)
    cam.rotation_euler = mathutils.Vector(tuple(-d)).to_track_quat("-Z", "Y").to_euler()
    cam.data.clip_start = dist * 0.01
    cam.data.clip_end = dist * 10
    es.light(scene, "SUN", rotation=(math.radians(40), math.radians(10), math.radians(-35)), energy=3.0, angle=0.0)
    return meshes


def cycles_reference(scene):
    """glTF's rules in Cycles: emission reaches the camera only (the emissive meshes are not sampled
    as lights: with max_bounces 0 nothing else carries their light), single-sided materials culled
    for camera rays."""
    for mat in bpy.data.materials:
        mat.cycles.emission_sampling = "NONE"
        if mat.node_tree is None:
            continue
        # even unsampled, an emitter is found by the BSDF rays of direct lighting: camera rays only
        tree = mat.node_tree
        for node in list(tree.nodes):
            sock = (node.inputs.get("Emission Strength") if node.bl_idname == "ShaderNodeBsdfPrincipled"
                    else node.inputs.get("Strength") if node.bl_idname == "ShaderNodeEmission" else None)
            if sock is None:
                continue
            lp = tree.nodes.new("ShaderNodeLightPath")
            mul = tree.nodes.new("ShaderNodeMath")
            mul.operation = "MULTIPLY"
            if sock.is_linked:
                tree.links.new(sock.links[0].from_socket, mul.inputs[0])
            else:
                mul.inputs[0].default_value = sock.default_value
            tree.links.new(lp.outputs["Is Camera Ray"], mul.inputs[1])
            tree.links.new(mul.outputs[0], sock)
    cull_backfaces_for_camera(scene)


def cull_backfaces_for_camera(scene):
    """glTF single-sided materials (the importer sets use_backface_culling) culled for camera rays in
    Cycles: Mix(Backfacing x Is Camera Ray) between the surface and Transparent."""
    done = set()
    for o in scene.objects:
        for slot in getattr(o, "material_slots", ()):
            mat = slot.material
            if mat is None or mat.name in done or not mat.use_backface_culling or mat.node_tree is None:
                continue
            done.add(mat.name)
            tree = mat.node_tree
            out = next((n for n in tree.nodes if n.bl_idname == "ShaderNodeOutputMaterial" and n.is_active_output),
                       None)
            if out is None or not out.inputs["Surface"].is_linked:
                continue
            src = out.inputs["Surface"].links[0].from_socket
            geo = tree.nodes.new("ShaderNodeNewGeometry")
            lp = tree.nodes.new("ShaderNodeLightPath")
            mul = tree.nodes.new("ShaderNodeMath")
            mul.operation = "MULTIPLY"
            tree.links.new(geo.outputs["Backfacing"], mul.inputs[0])
            tree.links.new(lp.outputs["Is Camera Ray"], mul.inputs[1])
            mix = tree.nodes.new("ShaderNodeMixShader")
            tr = tree.nodes.new("ShaderNodeBsdfTransparent")
            tree.links.new(mul.outputs[0], mix.inputs[0])
            tree.links.new(src, mix.inputs[1])
            tree.links.new(tr.outputs[0], mix.inputs[2])
            tree.links.new(mix.outputs[0], out.inputs["Surface"])
