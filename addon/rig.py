"""The Firmament rig: a sun lamp, a moon lamp and a world, created once and driven every frame.

`ensure_rig` adds what is missing without touching anything the user already has (their
lights, cameras and world stay as they are; the scene's previous world is remembered and
restored by `remove_rig`). `apply` writes an addon.evaluation.Evaluation into the rig:
lamp orientation from azimuth/elevation, strength and colour from the fitted sky tables
(core.sky.frame_lighting), and the "Firmament Sky" world group's per-frame inputs.

Orientation: +Y is north and +X east when north_offset is 0; a Blender sun lamp shines along
its local -Z, so the lamp's +Z points at the body: direction d = (sin az cos el, cos az cos el,
sin el), Euler XYZ = (90 deg - el, 0, 180 deg - az + north_offset).
"""
import math

import bpy

from ..core import aerial
from . import far_fog
from .nodes import sky_group
from .nodes.builder import wired_material

COLLECTION = "Firmament"
SUN_NAME = "Firmament Sun"
MOON_NAME = "Firmament Moon"
WORLD_NAME = "Firmament World"

# Without the sky tables the lamps fall back to core.sunlight, with full sun (~1000 W/m2) at ~5.
FALLBACK_UNITS_PER_W_M2 = 1.0 / 200.0
SUN_ANGULAR_DIAMETER = math.radians(0.533)
MOON_ANGULAR_DIAMETER = math.radians(0.518)


def body_euler(azimuth_deg, elevation_deg, north_offset_rad=0.0):
    """Euler XYZ (radians) that points a lamp's +Z at (azimuth, elevation)."""
    return (math.radians(90.0 - elevation_deg), 0.0, math.radians(180.0 - azimuth_deg) + north_offset_rad)


def _rig_collection(scene):
    coll = bpy.data.collections.get(COLLECTION)
    if coll is None:
        coll = bpy.data.collections.new(COLLECTION)
    if coll.name not in scene.collection.children:
        scene.collection.children.link(coll)
    return coll


def _lamp(coll, name, angle):
    light = bpy.data.lights.new(name, type='SUN')
    light.angle = angle
    obj = bpy.data.objects.new(name, light)
    coll.objects.link(obj)
    return obj


def _build_world():
    world, _node = sky_group.sky_world(WORLD_NAME)
    return world


def ensure_rig(scene):
    """Add the missing parts of the rig to `scene`; return the names of what was created.

    The world is built first: if the sky tables are missing or unreadable it raises
    (FileNotFoundError/ValueError naming the file) before anything has been added."""
    props = scene.firmament
    created = []
    world = props.world
    if world is None:
        world = _build_world()
    coll = None
    if props.sun_object is None or props.sun_object.name not in bpy.data.objects:
        coll = coll or _rig_collection(scene)
        props.sun_object = _lamp(coll, SUN_NAME, SUN_ANGULAR_DIAMETER)
        created.append(props.sun_object.name)
    if props.moon_object is None or props.moon_object.name not in bpy.data.objects:
        coll = coll or _rig_collection(scene)
        props.moon_object = _lamp(coll, MOON_NAME, MOON_ANGULAR_DIAMETER)
        created.append(props.moon_object.name)
    if props.world is None:
        props.world = world
        created.append(world.name)
    if scene.world != props.world:
        if scene.world is not None and scene.world != props.world:
            props.previous_world = scene.world
        scene.world = props.world
    return created


AIR_NAME = "Firmament Aerial Perspective"


AIR_WIRING_KEY = "firmament_air_wiring"    # material custom property: the version of its node tree
AIR_WIRING_VERSION = 2                      # 2: molecules (Rayleigh phase) and aerosols (HG) apart


def _air_material():
    mat, nt = wired_material(AIR_NAME, AIR_WIRING_KEY, AIR_WIRING_VERSION)   # an older file's: rewired
    if nt is None:
        return mat
    out = nt.nodes.new("ShaderNodeOutputMaterial")
    rayleigh = nt.nodes.new("ShaderNodeVolumeScatter")
    rayleigh.name = "Air Scatter"
    rayleigh.phase = 'RAYLEIGH'
    mie = nt.nodes.new("ShaderNodeVolumeScatter")
    mie.name = "Air Aerosol Scatter"
    absorb = nt.nodes.new("ShaderNodeVolumeAbsorption")
    absorb.name = "Air Absorption"
    add = nt.nodes.new("ShaderNodeAddShader")
    add2 = nt.nodes.new("ShaderNodeAddShader")
    nt.links.new(rayleigh.outputs[0], add.inputs[0])
    nt.links.new(mie.outputs[0], add.inputs[1])
    nt.links.new(add.outputs[0], add2.inputs[0])
    nt.links.new(absorb.outputs[0], add2.inputs[1])
    nt.links.new(add2.outputs[0], out.inputs["Volume"])
    mat[AIR_WIRING_KEY] = AIR_WIRING_VERSION
    return mat


def _coloured(coefficients):
    """(colour with max 1, density) of an RGB coefficient, as Blender's volume nodes take it."""
    peak = max(max(float(x) for x in coefficients), 1e-12)
    return (*(max(float(x), 0.0) / peak for x in coefficients), 1.0), peak


def ensure_air(scene):
    """The aerial-perspective box: a cube of air with the fitted atmosphere's extinction (no user
    material is touched; the box is drawn as bounds and hidden from the outliner's way)."""
    props = scene.firmament
    obj = props.aerial_object
    if obj is not None and obj.name in bpy.data.objects:
        return obj
    obj = props.aerial_object = new_box_object(AIR_NAME, 1.0, _air_material(), _rig_collection(scene))
    return obj


def new_box_object(name, size, material, collection, selectable=False):
    """A volume box (the rig's air and far fog, the user's fog volumes): a cube of edge `size` with
    `material`, drawn as bounds, in `collection`; the rig's are not selectable."""
    import bmesh
    mesh = bpy.data.meshes.new(name)
    bm = bmesh.new()
    bmesh.ops.create_cube(bm, size=size)
    bm.to_mesh(mesh)
    bm.free()
    mesh.materials.append(material)
    obj = bpy.data.objects.new(name, mesh)
    obj.display_type = 'BOUNDS'
    obj.hide_select = not selectable
    collection.objects.link(obj)
    return obj


def remove_mesh_object(obj):
    """Delete one of the rig's mesh objects (the box of air, the far fog) and its mesh if orphaned."""
    if obj is not None:
        mesh = obj.data
        bpy.data.objects.remove(obj)
        if mesh is not None and mesh.users == 0:
            bpy.data.meshes.remove(mesh)


def remove_air(scene):
    props = scene.firmament
    remove_mesh_object(props.aerial_object)
    props.aerial_object = None


def _apply_air(props, ev):
    obj = props.aerial_object
    if obj is None or obj.data is None or not obj.data.materials or obj.data.materials[0] is None:
        return
    size = props.aerial_size
    _set(obj, "scale", (size, size, size))
    # the air casts no shadow: the sun and moon lamps and the world's sky already carry the whole
    # atmosphere's transmittance, so shadow rays through the box would dim the sunlit ground (and
    # the light the air scatters) a second time. Measured on the noon demo: with shadows the far
    # ground came out x0.82 where the reference atmosphere says x1.09 (tests/gpu/test_engine_aerial.py)
    if obj.visible_shadow:
        obj.visible_shadow = False
    # the molecules scatter with Rayleigh's phase, the aerosols with the weather's haziness g
    # (core.aerial.air_volume_coefficients: the reference atmosphere's shares of the extinction)
    rayleigh, aerosol, absorption = aerial.air_volume_coefficients(ev.extinction_rgb)
    nt = obj.data.materials[0].node_tree
    for name, coefficients in (("Air Scatter", rayleigh), ("Air Aerosol Scatter", aerosol)):
        node = nt.nodes.get(name)
        if node is not None:
            colour, density = _coloured(coefficients)
            _set(node.inputs["Color"], "default_value", colour)
            _set(node.inputs["Density"], "default_value", density)
    mie = nt.nodes.get("Air Aerosol Scatter")
    if mie is not None:
        _set(mie.inputs["Anisotropy"], "default_value", float(ev.params["SKY_HAZINESS"]))
    absorb = nt.nodes.get("Air Absorption")
    if absorb is not None:
        colour, density = _coloured(absorption)
        _set(absorb.inputs["Color"], "default_value", (1.0 - colour[0], 1.0 - colour[1], 1.0 - colour[2], 1.0))
        _set(absorb.inputs["Density"], "default_value", density)


def remove_rig(scene):
    """Delete the rig's objects, lights and world; give the scene back its previous world."""
    props = scene.firmament
    for obj in (props.sun_object, props.moon_object):
        if obj is not None:
            light = obj.data
            bpy.data.objects.remove(obj)
            if light is not None and light.users == 0:
                bpy.data.lights.remove(light)
    props.sun_object = None
    props.moon_object = None
    remove_air(scene)
    far_fog.remove_object(scene)
    from . import cloud_shadow
    cloud_shadow.remove_shadow_plane()
    if props.world is not None:
        world = props.world
        if scene.world == world:
            scene.world = props.previous_world
        props.world = None
        if world.users == 0:
            bpy.data.worlds.remove(world)
    props.previous_world = None
    coll = bpy.data.collections.get(COLLECTION)
    if coll is not None and not coll.objects and not coll.children:
        bpy.data.collections.remove(coll)


def _set(owner, attr, value, tol=1e-7):
    """Write only when the value changes (by more than tol, relative above 1): avoids needless
    depsgraph updates."""
    old = getattr(owner, attr)
    try:
        same = all(abs(a - b) <= tol * max(1.0, abs(b)) for a, b in zip(old, value))
    except TypeError:
        same = abs(old - value) <= tol * max(1.0, abs(value))
    if not same:
        setattr(owner, attr, value)


def _apply_lamp(obj, azimuth, elevation, north_offset, rgb, strength):
    if obj is None:
        return
    _set(obj, "rotation_euler", body_euler(azimuth, elevation, north_offset))
    light = obj.data
    if light is None or light.type != 'SUN':
        return
    _set(light, "color", rgb)
    _set(light, "energy", strength)


def apply(scene, ev):
    """Write an Evaluation into the rig (lamps and world) of `scene`.

    With the sky tables (ev.lighting), lamps and sky are physical radiometric values (Y = cd/m2 / 683)
    times one exposure scale; without them (a broken data/ folder, reported in the panel), the
    lamps fall back to core.sunlight at a fixed 1/200 scale and the world is left as it is.
    """
    props = scene.firmament
    if ev.lighting is not None:
        scale = ev.lighting.scale
    else:
        scale = FALLBACK_UNITS_PER_W_M2 * 2.0 ** ev.params["EXPOSURE_COMPENSATION"]
    _apply_lamp(props.sun_object, ev.sun_azimuth, ev.sun_elevation, props.north_offset,
                ev.sun_rgb, ev.sun_irradiance * scale)
    _apply_lamp(props.moon_object, ev.moon_azimuth, ev.moon_elevation, props.north_offset,
                ev.moon_rgb, ev.moon_irradiance * scale)
    if props.use_aerial_perspective and props.sun_object is not None:
        if props.aerial_object is None:
            ensure_air(scene)
        _apply_air(props, ev)
    elif props.aerial_object is not None:
        remove_air(scene)
    if props.sun_object is not None:
        far_fog.apply(scene, ev, _rig_collection(scene))
    world = props.world
    if ev.lighting is not None and world is not None and world.node_tree is not None:
        if world.node_tree.nodes.get(sky_group.GROUP_NAME) is not None:
            sky_group.set_frame(world, ev.lighting.frame)
