"""Firmament's properties: `scene.firmament` and its sub-groups.

Everything a user sets (place, date, clock, the weather library and track, per-parameter
overrides) lives here and is saved in the .blend. The weather parameters' properties are
generated from core.weather_params.PARAMS, so the core table is the single source of their
names, ranges, units and descriptions. Edits call `on_edit`, which re-evaluates the scene
through addon.handlers (set by that module at registration, to keep the import ranks:
props never imports handlers).
"""
import math

import bpy
from bpy.props import (BoolProperty, CollectionProperty, EnumProperty, FloatProperty, FloatVectorProperty,
                       IntProperty, PointerProperty, StringProperty)
from bpy.types import PropertyGroup

from ..core.exposure import NIGHT_BRIGHTNESS_DEFAULT_EV
from ..core.weather_params import PARAMS

# Set by addon.handlers.register(): a callable(scene) that re-evaluates and drives the rig.
edit_callbacks = []


def on_edit(self, context):
    scene = self.id_data if isinstance(self.id_data, bpy.types.Scene) else context.scene
    for cb in edit_callbacks:
        cb(scene)


# --- weather parameters as Blender properties -------------------------------------------------

def param_to_core(spec, value):
    """Blender property value -> core value (angles: radians -> degrees)."""
    if spec.kind == 'ANGLE':
        return math.degrees(value) % 360.0
    return float(value)


def param_from_core(spec, value):
    """Core value -> Blender property value."""
    if spec.kind == 'ANGLE':
        return math.radians(value)
    if spec.kind == 'INT':
        return int(round(value))
    if spec.kind == 'BOOL':
        return bool(value >= 0.5)
    return float(value)


def _param_property(spec, update):
    """The bpy.props property for one weather parameter."""
    desc = spec.description
    if spec.kind == 'BOOL':
        return BoolProperty(name=spec.label, description=desc, default=bool(spec.default), update=update)
    if spec.kind == 'INT':
        return IntProperty(name=spec.label, description=desc, default=int(spec.default),
                           min=int(spec.minimum), max=int(spec.maximum), update=update)
    kwargs = dict(name=spec.label, description=desc, default=float(spec.default),
                  min=float(spec.minimum), max=float(spec.maximum), update=update)
    if spec.kind == 'ANGLE':
        kwargs.update(subtype='ANGLE', unit='ROTATION', default=math.radians(spec.default),
                      min=-4 * math.pi, max=4 * math.pi, soft_min=0.0, soft_max=2 * math.pi)
    elif spec.unit == 'LENGTH':
        kwargs.update(subtype='DISTANCE', unit='LENGTH')
    elif spec.unit == 'VELOCITY':
        kwargs.update(unit='VELOCITY')
    elif spec.unit == 'TIME':
        kwargs.update(subtype='TIME_ABSOLUTE', unit='TIME_ABSOLUTE')
    elif spec.unit in ('FACTOR', 'COLOR'):
        kwargs.update(subtype='FACTOR')
    return FloatProperty(precision=4, **kwargs)


def _make_group(class_name, doc, with_use, update):
    annotations = {}
    for spec in PARAMS:
        if with_use:
            annotations["use_" + spec.prop] = BoolProperty(
                name=f"Override {spec.label}", description=f"Use this value instead of the weather's",
                default=False, update=update)
        annotations[spec.prop] = _param_property(spec, update)
    return type(class_name, (PropertyGroup,), {"__annotations__": annotations, "__doc__": doc})


FirmamentOverrides = _make_group(
    "FirmamentOverrides", "Per-parameter user overrides (keyframable like any property)",
    with_use=True, update=on_edit)

FirmamentWeatherState = _make_group(
    "FirmamentWeatherState", "The weather parameters evaluated for the current frame (written by Firmament)",
    with_use=False, update=None)


# --- the weather library and track -------------------------------------------------------------

class FirmamentWeather(PropertyGroup):
    """One weather of the scene's library: the canonical text of its weather file."""
    # name: the built-in `name` property is the weather's name (keys refer to it)
    source: StringProperty(name="Weather File Text", description="Canonical weather file (TSV) of this weather",
                           update=on_edit)
    filepath: StringProperty(name="Loaded From", description="File this weather was last loaded from or saved to",
                             subtype='FILE_PATH')
    description: StringProperty(name="Description", description="What this weather looks like")


class FirmamentWeatherKey(PropertyGroup):
    """A key of the weather track: from `frame` on, blend to `weather` over `transition` frames."""
    weather: StringProperty(name="Weather", description="Name of a weather in the scene's library", update=on_edit)
    frame: IntProperty(name="Frame", description="Frame where the transition to this weather starts",
                       update=on_edit)
    transition: FloatProperty(name="Transition", description="Frames taken to blend in from the previous weather",
                              default=24.0, min=0.0, soft_max=1000.0, update=on_edit)
    marker_frame: IntProperty(name="Marker Frame", description="Frame where key and marker last agreed",
                              options={'HIDDEN'})
    uid: IntProperty(name="Key ID", description="Stable identifier linking the key to its timeline marker",
                     default=0, min=0)


class FirmamentState(PropertyGroup):
    """Read-only results of the last evaluation, shown in the panels (written by Firmament)."""
    hour: FloatProperty(name="Local Time", description="Local clock time evaluated for this frame", unit='NONE')
    utc: StringProperty(name="UTC", description="Date and time (UTC) evaluated for this frame")
    sun_azimuth: FloatProperty(name="Sun Azimuth", description="Degrees clockwise from north")
    sun_elevation: FloatProperty(name="Sun Elevation", description="Apparent elevation in degrees")
    moon_azimuth: FloatProperty(name="Moon Azimuth", description="Degrees clockwise from north")
    moon_elevation: FloatProperty(name="Moon Elevation", description="Apparent topocentric elevation in degrees")
    moon_fraction: FloatProperty(name="Moon Illuminated", description="Illuminated fraction of the moon's disk",
                                 subtype='FACTOR')
    sun_irradiance: FloatProperty(name="Sun Irradiance", description="Sun lamp strength in W/m2")
    moon_irradiance: FloatProperty(name="Moon Irradiance", description="Moon lamp strength in W/m2")
    exposure_ev: FloatProperty(name="Exposure", description="Exposure value (EV100) in use")
    weather_label: StringProperty(name="Weather", description="Active weather, or the blend in progress")
    warning: StringProperty(name="Warning", description="Last problem found while evaluating")
    weather: PointerProperty(type=FirmamentWeatherState)


class FirmamentSceneProps(PropertyGroup):
    """Firmament settings of a scene (scene.firmament)."""
    enabled: BoolProperty(name="Drive Rig", description="Drive the Firmament sun, moon and world from time of day and weather",
                          default=True, update=on_edit)
    # place
    latitude: FloatProperty(name="Latitude", description="Degrees north (negative: south)", default=48.8566,
                            min=-90.0, max=90.0, precision=4, update=on_edit)
    longitude: FloatProperty(name="Longitude", description="Degrees east (negative: west)", default=2.3522,
                             min=-180.0, max=180.0, precision=4, update=on_edit)
    north_offset: FloatProperty(name="North Offset", description="Rotation of north from the scene's +Y axis, counter-clockwise seen from above",
                                default=0.0, subtype='ANGLE', unit='ROTATION', update=on_edit)
    # date and clock
    year: IntProperty(name="Year", description="Calendar year", default=2016, min=1900, max=2100, update=on_edit)
    month: IntProperty(name="Month", description="Calendar month", default=9, min=1, max=12, update=on_edit)
    day: IntProperty(name="Day", description="Day of the month", default=30, min=1, max=31, update=on_edit)
    utc_offset: FloatProperty(name="UTC Offset", description="Time zone offset of the local clock from UTC in hours",
                              default=1.0, min=-14.0, max=14.0, step=50, update=on_edit)
    use_dst: BoolProperty(name="Daylight Saving", description="Clock is one hour ahead (summer time)", default=False,
                          update=on_edit)
    time_mode: EnumProperty(
        name="Time Mode", description="How the clock follows the timeline",
        items=[('RATE', "Start + Rate", "Start at Time of Day on the first frame and advance at a fixed rate", 0),
               ('KEYED', "Keyed", "Time of Day is keyframed: its animated value is used as is", 1)],
        default='RATE', update=on_edit)
    time_of_day: FloatProperty(name="Time of Day", description="Local clock hour (start hour in Start + Rate mode)",
                               default=12.0, min=-240.0, max=240.0, soft_min=0.0, soft_max=24.0, precision=3,
                               update=on_edit)
    hours_per_second: FloatProperty(name="Hours per Second", description="Clock hours that pass per second of animation",
                                    default=0.0, soft_min=-24.0, soft_max=24.0, precision=4, update=on_edit)
    # exposure (the talk: one value multiplied into every light and the sky)
    use_manual_exposure: BoolProperty(name="Manual Exposure", description="Use a fixed exposure value instead of the automatic one from sun, moon and weather",
                                      default=False, update=on_edit)
    exposure_ev: FloatProperty(name="Exposure Value", description="EV100 of the scene's key: 15 sunny, 12 overcast, 8 sunset, -3 full moon",
                               default=15.0, soft_min=-10.0, soft_max=20.0, update=on_edit)
    night_brightness: FloatProperty(name="Night Brightness", description="How far the eye adapts to the night, in EV: "
                                    "positive values show moonlit and moonless nights brighter, negative darker; "
                                    "no effect by day or in twilight, nor on a manual exposure",
                                    default=NIGHT_BRIGHTNESS_DEFAULT_EV, soft_min=-4.0, soft_max=6.0, precision=2,
                                    update=on_edit)
    # the sky's ground below the horizon (the talk's "user-defined ground" of the sky cube map)
    ground_albedo: FloatVectorProperty(name="Ground", description="Albedo of the ground the sky shows below the "
                                       "horizon, lit by the sun and the sky as a diffuse surface (in the world, "
                                       "its reflections and its diffuse light; 0.3 is the sky tables' own ground)",
                                       subtype='COLOR', size=3, default=(0.3, 0.3, 0.3), min=0.0, max=1.0,
                                       update=on_edit)
    # clouds (the talk's volumetric clouds, driven by the weather's CLOUD_* parameters)
    use_clouds: BoolProperty(name="Clouds", description="Draw the weather's volumetric clouds in the sky "
                             "(Cycles, EEVEE and the Firmament engine)", default=True, update=on_edit)
    use_far_fog: BoolProperty(name="Far Fog", description="Draw the weather's far fog (VOLLIGHT_FARFOG_*): a volume "
                              "around the camera in Cycles and EEVEE, a pass in the Firmament engine", default=True,
                              update=on_edit)
    cloud_seed: IntProperty(name="Cloud Seed", description="Another arrangement of the same weather's clouds",
                            default=0, min=0, max=1000000, update=on_edit)
    # aerial perspective (a volume around the scene, so the user's materials stay untouched)
    use_aerial_perspective: BoolProperty(name="Aerial Perspective", description="Add a box of air around the scene that scatters and absorbs like the fitted atmosphere (Cycles and EEVEE volumes)",
                                         default=False, update=on_edit)
    aerial_size: FloatProperty(name="Air Box Size", description="Edge length of the box of air, centred on the world origin",
                               default=4000.0, min=10.0, soft_max=50000.0, subtype='DISTANCE', unit='LENGTH', update=on_edit)
    aerial_object: PointerProperty(name="Air Box", type=bpy.types.Object, description="The aerial-perspective volume driven by Firmament")
    far_fog_object: PointerProperty(name="Far Fog", type=bpy.types.Object,
                                    description="The far-fog volume driven by Firmament (Cycles and EEVEE; around the scene camera)")
    # weather
    weathers: CollectionProperty(type=FirmamentWeather, name="Weathers")
    weather_index: IntProperty(name="Active Weather", default=0, min=0)
    weather_keys: CollectionProperty(type=FirmamentWeatherKey, name="Weather Track")
    key_index: IntProperty(name="Active Key", default=0, min=0)
    next_key_uid: IntProperty(name="Next Key ID", default=1, min=1)
    overrides: PointerProperty(type=FirmamentOverrides)
    state: PointerProperty(type=FirmamentState)
    # rig
    sun_object: PointerProperty(name="Sun", type=bpy.types.Object, description="Sun lamp driven by Firmament")
    moon_object: PointerProperty(name="Moon", type=bpy.types.Object, description="Moon lamp driven by Firmament")
    world: PointerProperty(name="World", type=bpy.types.World, description="World driven by Firmament")
    previous_world: PointerProperty(name="Previous World", type=bpy.types.World,
                                    description="The scene's world before the rig was added (restored on removal)")


class FirmamentAOSphere(PropertyGroup):
    """An analytic occluder attached to an object (the talk's "AO spheres" on foliage and heroes):
    it darkens the world's diffuse light around the object in the Firmament engine (core/ao.py)."""
    enabled: BoolProperty(name="AO Sphere", default=False,
                          description="Attach an analytic ambient-occlusion sphere to this object (Firmament engine)")
    radius: FloatProperty(name="Radius", default=0.5, min=0.0, soft_max=10.0, unit='LENGTH', subtype='DISTANCE',
                          description="Radius of the sphere in the object's space (scaled with the object)")
    strength: FloatProperty(name="Strength", default=1.0, min=0.0, max=1.0, subtype='FACTOR',
                            description="How much of the occlusion applies (1: an opaque sphere)")
    offset: FloatVectorProperty(name="Offset", default=(0.0, 0.0, 0.0), size=3, unit='LENGTH', subtype='TRANSLATION',
                                description="Centre of the sphere in the object's space")


classes = (
    FirmamentAOSphere,
    FirmamentOverrides,
    FirmamentWeatherState,
    FirmamentWeather,
    FirmamentWeatherKey,
    FirmamentState,
    FirmamentSceneProps,
)

_register, _unregister = bpy.utils.register_classes_factory(classes)


def register():
    _register()
    bpy.types.Scene.firmament = PointerProperty(type=FirmamentSceneProps)
    bpy.types.Object.firmament_ao = PointerProperty(type=FirmamentAOSphere)


def unregister():
    del bpy.types.Object.firmament_ao
    del bpy.types.Scene.firmament
    _unregister()
