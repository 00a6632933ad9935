"""Fog Volume objects (issue 15 item 3): boxes of fog the user places, drawn by the engine's froxels
and by Cycles and EEVEE as ordinary volumes with the same density, colour and fade.

A fog volume is a mesh cube of [-1, 1]^3 (Add > Firmament Fog Volume: drawn as its bounds, like an
Empty box) with ``object.firmament_fog.is_volume`` set; its density (1/m), scattering colour, fade and
anisotropy live in that property group. Every fog volume shares one material, "Firmament Fog Volume":
a Principled Volume (black Absorption Color: extinction = density, scattering = colour x density)
whose inputs are Attribute nodes of type Object reading the object's own properties by RNA path
(``firmament_fog.density``...), so Cycles and EEVEE read each object's values with no driver and no
per-object material, and the fade is math nodes on the Object texture coordinate:
density x clamp((1 - max |local|) / fade, 0, 1), core.fog.volume_media's. The engine does not draw
the cube as a surface: sync reads the objects (`engine_volume`, Geometry Nodes instances included)
into core.fog.FogVolume boxes for the froxel pass.
"""
import bpy
from bpy.props import BoolProperty, FloatProperty, FloatVectorProperty, PointerProperty

from ..core import fog
from .nodes.builder import wired_material

MATERIAL = "Firmament Fog Volume"
WIRING_KEY = "firmament_fog_volume_wiring"
WIRING_VERSION = 1
PROP = "firmament_fog"


class FirmamentFogVolume(bpy.types.PropertyGroup):
    is_volume: BoolProperty(name="Fog Volume", default=False, options=set())
    density: FloatProperty(name="Density", default=0.1, min=0.0, max=fog.MAX_VOLUME_DENSITY, soft_max=1.0,
                           precision=4, description="Extinction of the fog inside the box, per metre")
    color: FloatVectorProperty(name="Color", size=3, subtype='COLOR', min=0.0, max=1.0, default=(1.0, 1.0, 1.0),
                               description="Scattering colour (the share of the light each channel scatters; "
                                           "the rest is absorbed)")
    fade: FloatProperty(name="Fade", default=0.2, min=0.0, max=1.0, subtype='FACTOR',
                        description="The density falls to 0 over this share of the half extent at every face")
    anisotropy: FloatProperty(name="Anisotropy", default=0.3, min=-0.9, max=0.9, subtype='FACTOR',
                              description="Henyey-Greenstein g: > 0 scatters forward (bright towards the sun)")


def ensure_material():
    """The shared fog-volume material, wired (or rewired from an older version) in place."""
    mat, tree = wired_material(MATERIAL, WIRING_KEY, WIRING_VERSION)
    if tree is None:
        return mat
    nodes, links = tree.nodes, tree.links

    def attr(name, x, y):
        n = nodes.new("ShaderNodeAttribute")
        n.attribute_type = 'OBJECT'
        n.attribute_name = f"{PROP}.{name}"
        n.location = (x, y)
        return n

    def math(op, a, b, x, y, clamp=False):
        n = nodes.new("ShaderNodeMath")
        n.operation = op
        n.use_clamp = clamp
        n.location = (x, y)
        for i, v in enumerate((a, b)):
            if isinstance(v, (int, float)):
                n.inputs[i].default_value = v
            else:
                links.new(v, n.inputs[i])
        return n.outputs[0]

    coord = nodes.new("ShaderNodeTexCoord")
    coord.location = (-1200, 0)
    absolute = nodes.new("ShaderNodeVectorMath")
    absolute.operation = 'ABSOLUTE'
    absolute.location = (-1000, 0)
    links.new(coord.outputs["Object"], absolute.inputs[0])
    sep = nodes.new("ShaderNodeSeparateXYZ")
    sep.location = (-800, 0)
    links.new(absolute.outputs[0], sep.inputs[0])
    k = math('MAXIMUM', math('MAXIMUM', sep.outputs[0], sep.outputs[1], -600, 0), sep.outputs[2], -450, 0)
    fade = attr("fade", -600, -250)
    ramp = math('DIVIDE', math('SUBTRACT', 1.0, k, -300, 0), math('MAXIMUM', fade.outputs["Fac"], 1e-6, -300, -250),
                -150, 0, clamp=True)
    density = attr("density", -300, 250)
    volume = nodes.new("ShaderNodeVolumePrincipled")
    volume.location = (150, 0)
    links.new(math('MULTIPLY', density.outputs["Fac"], ramp, 0, 150), volume.inputs["Density"])
    links.new(attr("color", -150, -400).outputs["Color"], volume.inputs["Color"])
    links.new(attr("anisotropy", -150, -550).outputs["Fac"], volume.inputs["Anisotropy"])
    volume.inputs["Absorption Color"].default_value = (0.0, 0.0, 0.0, 1.0)
    out = nodes.new("ShaderNodeOutputMaterial")
    out.location = (450, 0)
    links.new(volume.outputs[0], out.inputs["Volume"])
    mat[WIRING_KEY] = WIRING_VERSION
    return mat


def new_volume(context, location=(0.0, 0.0, 0.0), scale=(5.0, 5.0, 2.0), density=0.1):
    """A fog volume object at `location` in the active collection (the Add menu's): a [-1, 1]^3 cube."""
    from .rig import new_box_object
    obj = new_box_object("Fog Volume", 2.0, ensure_material(), context.collection, selectable=True)
    obj.location = location
    obj.scale = scale
    p = getattr(obj, PROP)
    p.is_volume = True
    p.density = density
    return obj


def is_volume(obj):
    orig = getattr(obj, "original", None) or obj
    p = getattr(orig, PROP, None)
    return p is not None and p.is_volume


def engine_volume(obj, matrix_world):
    """core.fog.FogVolume of a (possibly evaluated or instanced) fog-volume object at `matrix_world`
    (its original's settings; the depsgraph has already left hidden ones out), None for any other."""
    if not is_volume(obj):
        return None
    p = getattr(getattr(obj, "original", None) or obj, PROP)
    return fog.FogVolume(matrix_world=tuple(tuple(row) for row in matrix_world), density=p.density,
                         colour=tuple(p.color), fade=p.fade, anisotropy=p.anisotropy)


def notes(obj):
    """Warnings for the panel: a box that draws nothing."""
    out = []
    p = getattr(obj, PROP)
    if any(abs(s) < 1e-6 for s in obj.scale):
        out.append("A zero scale: the box holds no fog (every renderer draws nothing)")
    elif p.density <= 0.0:
        out.append("Density 0: the box holds no fog")
    mats = [s.material for s in obj.material_slots if s.material is not None]
    if not any(m.name == MATERIAL for m in mats):
        out.append(f"Its material is not '{MATERIAL}': Cycles and EEVEE draw that material, the engine the "
                   "box's settings")
    return out


def register():
    bpy.utils.register_class(FirmamentFogVolume)
    setattr(bpy.types.Object, PROP, PointerProperty(type=FirmamentFogVolume))


def unregister():
    delattr(bpy.types.Object, PROP)
    bpy.utils.unregister_class(FirmamentFogVolume)
