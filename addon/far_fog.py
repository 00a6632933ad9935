"""The talk's far fog for Cycles and EEVEE, and its light for every renderer (issue 15 item 2).

core.far_fog defines the fog: a density of height and camera distance between the start and end
distances, emitting TINT x the light around it in proportion to its extinction. Cycles and EEVEE draw
it as a volume: the rig's "Firmament Far Fog" cube, centred on the scene camera and reaching ZFAR
around it (moved by the frame handler with the camera), whose material computes core.far_fog.density
with math nodes (Camera Data's View Distance is t, Geometry's Position the height) into a Volume
Absorption (black: absorption = density) plus an Emission of strength = density and colour L_c. No
user material is touched; the cube casts no shadow (the lamps already carry the sky's light, and
the far fog's light is its own emission). The engine draws the same function per pixel in closed
form (passes/far_fog.py).

The fog is drawn (by every renderer) only while it can be seen (core.far_fog.visible: a level ray
at the camera's height sees at least 0.01 of optical depth, a 1 % change of the horizon): the Clear preset's
daytime fog (a 0.5 m layer 100 m below the ground) and its night haze (0.001 /km: 0.008 at the
horizon) cost Cycles no volume. Cycles ends camera rays at the camera's Clip End and EEVEE draws
volumes only to its Volumetric End (100 m by default): `render_notes` says when either cuts the fog
short (warning rows in the Fog Parameters panel). EEVEE draws volumes only up to its Volumetric End (100 m by
default): `eevee_note` says when that cuts the fog short (a warning in the World panel).
"""
import bpy
import numpy as np

from ..core import far_fog
from .nodes.builder import wired_material

NAME = "Firmament Far Fog"
WIRING_KEY = "firmament_far_fog_wiring"
WIRING_VERSION = 1
# the material's Value nodes, in the order `_values` writes them
VALUES = ("sigma0", "height_rate", "bottom", "distance_decay", "depth_rate", "znear", "zfar")


def state(ev, luts=None, ambient=None):
    """(core.far_fog.FarFogParams, L_c RGB exposed) of an evaluation: the engine and the volume both
    take it from here. L_c = TINT x (the world's mean radiance over the sphere + the sun's and the
    moon's lamp irradiance / 4 pi); without the sky tables (ev.lighting None) the fog is off.
    `ambient`: the (sky above, ground below) of addon.clouds.ambient if already computed."""
    params = far_fog.FarFogParams.from_weather(ev.params)
    if ev.lighting is None or not params.on:
        return params, np.zeros(3)
    from . import clouds, evaluation
    if luts is None:
        luts, _ap = evaluation.sky_luts()
    above, below = ambient if ambient is not None else clouds.ambient(ev, luts)
    scale = ev.lighting.scale
    lights = [np.asarray(ev.sun_rgb, float) * ev.sun_irradiance * scale,
              np.asarray(ev.moon_rgb, float) * ev.moon_irradiance * scale]
    return params, far_fog.inscatter_colour(params, 0.5 * (np.asarray(above) + np.asarray(below)), lights)


def render_notes(scene, params):
    """Warnings (strings) when Cycles or EEVEE would cut the far fog short: Cycles ends every camera ray
    at the camera's Clip End (and then draws the sky with no fog at all: a ray that leaves the volume
    unhit is not integrated, measured), EEVEE draws volumes only to Render > Volumes > End."""
    if not params.on:
        return []
    notes = []
    cam = scene.camera
    if cam is not None and cam.type == 'CAMERA' and cam.data.clip_end < params.zfar:
        notes.append(f"the camera's Clip End ({cam.data.clip_end:.0f} m) is nearer than the far fog's end "
                     f"({params.zfar:.0f} m): Cycles and the engine draw the sky with no far fog; raise it")
    end = scene.eevee.volumetric_end
    if end < params.zfar:
        notes.append(f"EEVEE draws volumes to {end:.0f} m (Render > Volumes > End), the far fog reaches "
                     f"{params.zfar:.0f} m: raise the end for EEVEE to show all of it")
    return notes


def _math(nt, op, a=None, b=None, name=None):
    node = nt.nodes.new("ShaderNodeMath")
    node.operation = op
    for i, x in enumerate((a, b)):
        if x is None:
            continue
        if isinstance(x, (int, float)):
            node.inputs[i].default_value = float(x)
        else:
            nt.links.new(x, node.inputs[i])
    if name:
        node.name = node.label = name
    return node.outputs[0]


def _material():
    mat, nt = wired_material(NAME, WIRING_KEY, WIRING_VERSION)
    if nt is None:
        return mat
    v = {}
    for k in VALUES:
        node = nt.nodes.new("ShaderNodeValue")
        node.name = node.label = k
        v[k] = node.outputs[0]
    cam = nt.nodes.new("ShaderNodeCameraData")
    geo = nt.nodes.new("ShaderNodeNewGeometry")
    xyz = nt.nodes.new("ShaderNodeSeparateXYZ")
    nt.links.new(geo.outputs["Position"], xyz.inputs[0])
    t = cam.outputs["View Distance"]
    s = _math(nt, 'MAXIMUM', _math(nt, 'SUBTRACT', t, v["znear"]), 0.0)
    # inside [znear, zfar]: (t >= znear) (t <= zfar)
    inside = _math(nt, 'MULTIPLY', _math(nt, 'GREATER_THAN', _math(nt, 'SUBTRACT', t, v["znear"]), -1e-6),
                   _math(nt, 'LESS_THAN', t, v["zfar"]))
    ramp_in = _math(nt, 'SUBTRACT', 1.0, _math(nt, 'EXPONENT', _math(nt, 'MULTIPLY', s, _math(nt, 'MULTIPLY', v["distance_decay"], -1.0))))
    ramp_out = _math(nt, 'EXPONENT', _math(nt, 'MULTIPLY', s, _math(nt, 'MULTIPLY', v["depth_rate"], -1.0)))
    h = _math(nt, 'MAXIMUM', _math(nt, 'SUBTRACT', xyz.outputs["Z"], v["bottom"]), 0.0)
    height = _math(nt, 'EXPONENT', _math(nt, 'MULTIPLY', h, _math(nt, 'MULTIPLY', v["height_rate"], -1.0)))
    sigma = _math(nt, 'MULTIPLY', _math(nt, 'MULTIPLY', _math(nt, 'MULTIPLY', v["sigma0"], height),
                                         _math(nt, 'MULTIPLY', ramp_in, ramp_out)), inside, name="density")
    absorb = nt.nodes.new("ShaderNodeVolumeAbsorption")
    absorb.inputs["Color"].default_value = (0.0, 0.0, 0.0, 1.0)
    nt.links.new(sigma, absorb.inputs["Density"])
    emit = nt.nodes.new("ShaderNodeEmission")
    emit.name = "Far Fog Light"
    nt.links.new(sigma, emit.inputs["Strength"])
    add = nt.nodes.new("ShaderNodeAddShader")
    nt.links.new(absorb.outputs[0], add.inputs[0])
    nt.links.new(emit.outputs[0], add.inputs[1])
    out = nt.nodes.new("ShaderNodeOutputMaterial")
    nt.links.new(add.outputs[0], out.inputs["Volume"])
    mat[WIRING_KEY] = WIRING_VERSION
    return mat


def ensure_object(scene, collection):
    props = scene.firmament
    obj = props.far_fog_object
    if obj is not None and obj.name in bpy.data.objects:
        return obj
    from .rig import new_box_object
    obj = new_box_object(NAME, 2.0, _material(), collection)      # -1..1: the scale is the half size
    obj.visible_shadow = False
    props.far_fog_object = obj
    return obj


def remove_object(scene):
    from .rig import remove_mesh_object
    remove_mesh_object(scene.firmament.far_fog_object)
    scene.firmament.far_fog_object = None


def camera_position(scene):
    cam = scene.camera
    if cam is None:
        return np.zeros(3)
    return np.array(cam.matrix_world.translation, float)


def apply(scene, ev, collection):
    """Bring the far-fog volume to `ev` (called by the rig's apply on every frame change and edit):
    created while the fog can be seen from the scene camera, removed when it cannot."""
    params, colour = state(ev)
    cam = camera_position(scene)
    if not getattr(scene.firmament, "use_far_fog", True) or not far_fog.visible(params, cam[2]):
        if scene.firmament.far_fog_object is not None:
            remove_object(scene)
        return
    from .rig import _set
    obj = ensure_object(scene, collection)
    if obj.data is None or not obj.data.materials or obj.data.materials[0] is None:
        return
    half = params.zfar * 1.01
    _set(obj, "location", tuple(cam))
    _set(obj, "scale", (half, half, half))
    nt = obj.data.materials[0].node_tree
    values = {"sigma0": params.sigma0, "height_rate": params.height_rate, "bottom": params.bottom(cam[2]),
              "distance_decay": params.distance_decay, "depth_rate": params.depth_rate, "znear": params.znear,
              "zfar": params.zfar}
    for k, x in values.items():
        node = nt.nodes.get(k)
        if node is not None:
            _set(node.outputs[0], "default_value", float(x))
    light = nt.nodes.get("Far Fog Light")
    if light is not None:
        _set(light.inputs["Color"], "default_value", (*(float(c) for c in colour), 1.0))
