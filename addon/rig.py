"""The Firmament rig: a sun lamp, a moon lamp and a world, created once and driven every frame.

`ensure_rig` adds what is missing without touching anything the user already has (their
lights, cameras and world stay as they are; the scene's previous world is remembered and
restored by `remove_rig`). `apply` writes an addon.evaluation.Evaluation into the rig:
lamp orientation from azimuth/elevation, strength and colour from core.sunlight, and the
world's sky nodes. Until the sky issue lands, the world is Blender's Multiple Scattering Sky
Texture mixed with a CIE-overcast grey by the weather's overcast amount.

Orientation: +Y is north and +X east when north_offset is 0; a Blender sun lamp shines along
its local -Z, so the lamp's +Z points at the body: direction d = (sin az cos el, cos az cos el,
sin el), Euler XYZ = (90 deg - el, 0, 180 deg - az + north_offset).
"""
import math

import bpy

COLLECTION = "Firmament"
SUN_NAME = "Firmament Sun"
MOON_NAME = "Firmament Moon"
WORLD_NAME = "Firmament World"

# Lamp strength in Blender units per W/m2 of physical irradiance. Until the sky issue adds
# automatic exposure, full sun (~1000 W/m2) maps to ~5, Blender's customary sun strength.
UNITS_PER_W_M2 = 1.0 / 200.0
SUN_ANGULAR_DIAMETER = math.radians(0.533)
MOON_ANGULAR_DIAMETER = math.radians(0.518)


def body_euler(azimuth_deg, elevation_deg, north_offset_rad=0.0):
    """Euler XYZ (radians) that points a lamp's +Z at (azimuth, elevation)."""
    return (math.radians(90.0 - elevation_deg), 0.0, math.radians(180.0 - azimuth_deg) + north_offset_rad)


def body_direction(azimuth_deg, elevation_deg, north_offset_rad=0.0):
    """Unit vector from the scene towards (azimuth, elevation), scene axes."""
    az = math.radians(azimuth_deg) - north_offset_rad
    el = math.radians(elevation_deg)
    return (math.sin(az) * math.cos(el), math.cos(az) * math.cos(el), math.sin(el))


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
    world = bpy.data.worlds.new(WORLD_NAME)
    if world.node_tree is None:
        world.use_nodes = True
    nt = world.node_tree
    nt.nodes.clear()
    out = nt.nodes.new("ShaderNodeOutputWorld")
    out.location = (600, 0)
    sky = nt.nodes.new("ShaderNodeTexSky")
    sky.name = "Firmament Sky"
    sky.sky_type = 'MULTIPLE_SCATTERING'
    sky.sun_disc = False  # the sun lamp carries the sun's direct light
    sky.location = (-300, 100)
    clear_bg = nt.nodes.new("ShaderNodeBackground")
    clear_bg.name = "Firmament Clear"
    clear_bg.location = (0, 100)
    overcast_bg = nt.nodes.new("ShaderNodeBackground")
    overcast_bg.name = "Firmament Overcast"
    overcast_bg.location = (0, -100)
    mix = nt.nodes.new("ShaderNodeMixShader")
    mix.name = "Firmament Overcast Mix"
    mix.location = (300, 0)
    nt.links.new(sky.outputs["Color"], clear_bg.inputs["Color"])
    nt.links.new(clear_bg.outputs["Background"], mix.inputs[1])
    nt.links.new(overcast_bg.outputs["Background"], mix.inputs[2])
    nt.links.new(mix.outputs["Shader"], out.inputs["Surface"])
    return world


def find_rig(scene):
    props = scene.firmament
    return props.sun_object, props.moon_object, props.world


def ensure_rig(scene):
    """Add the missing parts of the rig to `scene`; return the names of what was created."""
    props = scene.firmament
    created = []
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
        props.world = _build_world()
        created.append(props.world.name)
    if scene.world != props.world:
        if scene.world is not None and scene.world != props.world:
            props.previous_world = scene.world
        scene.world = props.world
    return created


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
    """Write only when the value changes: avoids needless depsgraph updates."""
    old = getattr(owner, attr)
    try:
        same = all(abs(a - b) <= tol for a, b in zip(old, value))
    except TypeError:
        same = abs(old - value) <= tol
    if not same:
        setattr(owner, attr, value)


def _apply_lamp(obj, azimuth, elevation, north_offset, rgb, irradiance, scale):
    if obj is None:
        return
    _set(obj, "rotation_euler", body_euler(azimuth, elevation, north_offset))
    light = obj.data
    if light is None or light.type != 'SUN':
        return
    _set(light, "color", rgb)
    _set(light, "energy", irradiance * scale)


def apply(scene, ev):
    """Write an Evaluation into the rig (lamps and world) of `scene`."""
    props = scene.firmament
    scale = UNITS_PER_W_M2 * 2.0 ** ev.params["EXPOSURE_COMPENSATION"]
    _apply_lamp(props.sun_object, ev.sun_azimuth, ev.sun_elevation, props.north_offset,
                ev.sun_rgb, ev.sun_irradiance, scale)
    _apply_lamp(props.moon_object, ev.moon_azimuth, ev.moon_elevation, props.north_offset,
                ev.moon_rgb, ev.moon_irradiance, scale)
    world = props.world
    if world is not None and world.node_tree is not None:
        _apply_world(world.node_tree, ev, props.north_offset, scale)


def _apply_world(nt, ev, north_offset, scale):
    nodes = nt.nodes
    sky = nodes.get("Firmament Sky")
    clear_bg = nodes.get("Firmament Clear")
    overcast_bg = nodes.get("Firmament Overcast")
    mix = nodes.get("Firmament Overcast Mix")
    p = ev.params
    overcast = max(p["OVERCAST_AMOUNT"], 0.85 * p["CLOUD_COVERAGE"] * p["CLOUD_DENSITY"])
    if sky is not None:
        _set(sky, "sun_elevation", math.radians(ev.sun_elevation))
        # Blender's sky measures its sun rotation from +Y towards -X (counter-clockwise).
        _set(sky, "sun_rotation", (math.radians(-ev.sun_azimuth) + north_offset) % (2 * math.pi))
        _set(sky, "aerosol_density", 1.0 + 9.0 * p["SKY_HAZINESS"])
    if clear_bg is not None:
        # Blender's sky texture gives radiance in its own units; UNITS_PER_W_M2 keeps it
        # consistent with the lamps (both derive from 1 unit = 200 W/m2 at the sun).
        _set(clear_bg.inputs["Strength"], "default_value", scale * 200.0 * 0.05)
    if overcast_bg is not None:
        # CIE overcast sky: the zenith luminance follows the sun (Krisciunas-style sin law,
        # floored at twilight); the full model with (1 + 2 sin gamma)/3 is in the sky issue.
        zenith = max(math.sin(math.radians(max(ev.sun_elevation, -6.0)) + 0.105), 0.0)
        grey = 0.35 * zenith * scale * 200.0 * (1.0 - 0.5 * p["SKY_HAZINESS"])
        _set(overcast_bg.inputs["Color"], "default_value", (0.8, 0.82, 0.85, 1.0))
        _set(overcast_bg.inputs["Strength"], "default_value", grey)
    if mix is not None:
        _set(mix.inputs["Fac"], "default_value", min(max(overcast, 0.0), 1.0))
