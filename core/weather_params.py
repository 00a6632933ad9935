"""The weather parameters: one ParamSpec per value a weather animates over the day.

This is the schema shared by the weather model (core/weather.py), the weather files
(core/weather_file.py) and the Blender UI. It follows the "Weather System" section of
"Rendering Techniques of Final Fantasy XV" (SIGGRAPH 2016): a weather is a set of named
parameters (sky, clouds, fog, rain, wind, ...) keyed over the time of day, and the far-fog
(VOLLIGHT_FARFOG_*) and rain (RAIN_*) rows keep the names of the talk's weather-file
table, with ranges that hold its example values. SKY_HAZINESS is the talk's Mie phase
parameter g ("haziness" in [0, 1]); OVERCAST_AMOUNT blends towards its separate overcast
sky model. The talk gives the far-fog names and values but not its formulas; the
meanings written below are Firmament's reading of them. The order of PARAMS is fixed:
UI panels and weather files list parameters in this order.
"""
from dataclasses import dataclass

KINDS = ('FLOAT', 'INT', 'BOOL', 'ANGLE')
UNITS = ('NONE', 'FACTOR', 'LENGTH', 'VELOCITY', 'ANGLE', 'TIME', 'RATE', 'INV_LENGTH', 'EV', 'COLOR')
GROUPS = ('SKY', 'CLOUDS', 'FOG', 'RAIN', 'SURFACE', 'WIND', 'EXPOSURE')


@dataclass(frozen=True)
class ParamSpec:
    """One weather parameter. ANGLE values are degrees and wrap at 360; BOOL values are 0 or 1."""
    key: str
    kind: str
    default: float
    minimum: float
    maximum: float
    unit: str
    group: str
    label: str
    description: str

    @property
    def prop(self) -> str:
        """The Python identifier for this parameter, e.g. "sky_haziness"."""
        return self.key.lower()


def _p(key, kind, default, minimum, maximum, unit, group, label, description):
    return ParamSpec(key, kind, float(default), float(minimum), float(maximum), unit, group, label, description)


PARAMS = (
    # SKY. Haziness is g itself. g = 1 makes the phase function singular at the sun,
    # so the sky code clamps it a little below 1; 0.76 is the classic clear-air Mie g
    # (Bruneton & Neyret 2008), hazier air is larger.
    _p('SKY_HAZINESS', 'FLOAT', 0.76, 0.0, 1.0, 'FACTOR', 'SKY', "Haziness",
       "Mie phase asymmetry g of the sky: higher values give a brighter, wider glow around the sun"),
    _p('OVERCAST_AMOUNT', 'FLOAT', 0.0, 0.0, 1.0, 'FACTOR', 'SKY', "Overcast",
       "Blend from the clear-sky model to the overcast-sky model"),

    # CLOUDS. Altitudes are above sea level; the cloud code orders MIN and MAX itself
    # in case keyframes make them cross. Winds aloft reach about 100 m/s in jet streams.
    _p('CLOUD_COVERAGE', 'FLOAT', 0.3, 0.0, 1.0, 'FACTOR', 'CLOUDS', "Coverage",
       "Fraction of the sky covered by clouds"),
    _p('CLOUD_DENSITY', 'FLOAT', 0.5, 0.0, 1.0, 'FACTOR', 'CLOUDS', "Density",
       "Optical density of the clouds"),
    _p('CLOUD_ALTITUDE_MIN', 'FLOAT', 1500.0, 0.0, 20000.0, 'LENGTH', 'CLOUDS', "Altitude Min",
       "Height of the cloud layer's base"),
    _p('CLOUD_ALTITUDE_MAX', 'FLOAT', 4000.0, 0.0, 20000.0, 'LENGTH', 'CLOUDS', "Altitude Max",
       "Height of the cloud layer's top"),
    _p('CLOUD_WIND_SPEED', 'FLOAT', 10.0, 0.0, 100.0, 'VELOCITY', 'CLOUDS', "Wind Speed",
       "Speed at which the clouds drift"),
    _p('CLOUD_WIND_DIRECTION', 'ANGLE', 270.0, 0.0, 360.0, 'ANGLE', 'CLOUDS', "Wind Direction",
       "Compass direction the cloud wind blows from (0 = north, 90 = east)"),

    # FOG: the talk's far fog, for distances beyond the froxel volume. Defaults are the
    # first (night) column of the talk's table. Density at height h above BOTTOM_HEIGHT
    # falls as exp(-HEIGHT_DECAY * h / THICKNESS); fog starts at ZNEAR, accumulates with
    # distance at DISTANCE_DECAY per metre and saturates at ZFAR, DEPTH_DECAY shaping
    # that ramp. EXTINCTION is a dimensionless scale (the talk keys 0.001 by night and 5
    # by day, so it cannot be a physical 1/m coefficient).
    _p('VOLLIGHT_FARFOG_THICKNESS', 'FLOAT', 2000.0, 0.0, 10000.0, 'LENGTH', 'FOG', "Thickness",
       "Vertical thickness of the far-fog layer above its bottom height"),
    _p('VOLLIGHT_FARFOG_ZNEAR', 'FLOAT', 200.0, 0.0, 100000.0, 'LENGTH', 'FOG', "Start Distance",
       "Distance from the camera where the far fog starts"),
    _p('VOLLIGHT_FARFOG_ZFAR', 'FLOAT', 8000.0, 0.0, 100000.0, 'LENGTH', 'FOG', "End Distance",
       "Distance from the camera where the far fog reaches full strength"),
    _p('VOLLIGHT_FARFOG_HEIGHT_DECAY', 'FLOAT', 0.3, 0.0, 10.0, 'NONE', 'FOG', "Height Decay",
       "Exponential falloff of fog density with height, per layer thickness"),
    _p('VOLLIGHT_FARFOG_DISTANCE_DECAY', 'FLOAT', 0.02, 0.0, 1.0, 'INV_LENGTH', 'FOG', "Distance Decay",
       "Rate at which the fog accumulates with distance past the start distance"),
    _p('VOLLIGHT_FARFOG_DEPTH_DECAY', 'FLOAT', 0.3, 0.0, 10.0, 'NONE', 'FOG', "Depth Decay",
       "Shape of the fog ramp between the start and end distances (0 = linear)"),
    _p('VOLLIGHT_FARFOG_EXTINCTION', 'FLOAT', 0.001, 0.0, 100.0, 'NONE', 'FOG', "Extinction",
       "Overall strength of the far fog's extinction"),
    _p('VOLLIGHT_FARFOG_TINT_R', 'FLOAT', 0.5, 0.0, 1.0, 'COLOR', 'FOG', "Tint Red",
       "Red component of the far-fog in-scatter tint"),
    _p('VOLLIGHT_FARFOG_TINT_G', 'FLOAT', 0.5, 0.0, 1.0, 'COLOR', 'FOG', "Tint Green",
       "Green component of the far-fog in-scatter tint"),
    _p('VOLLIGHT_FARFOG_TINT_B', 'FLOAT', 0.5, 0.0, 1.0, 'COLOR', 'FOG', "Tint Blue",
       "Blue component of the far-fog in-scatter tint"),
    _p('VOLLIGHT_FARFOG_BOTTOM_HEIGHT', 'FLOAT', -100.0, -1000.0, 10000.0, 'LENGTH', 'FOG', "Bottom Height",
       "Height of the bottom of the far-fog layer"),
    _p('VOLLIGHT_FARFOG_PLAYER_RELATIVE', 'BOOL', 0.0, 0.0, 1.0, 'NONE', 'FOG', "Camera Relative",
       "Measure the bottom height from the camera instead of from sea level"),

    # FOG (near): the froxel volume's height fog (core/fog.py), within its ~100 m range. Not in the
    # talk's table, which lists only the far fog; named in its VOLLIGHT_ style. Density 0 (the
    # default) draws no fog: files that do not key it keep the look they had.
    _p('VOLLIGHT_FOG_DENSITY', 'FLOAT', 0.0, 0.0, 1.0, 'INV_LENGTH', 'FOG', "Fog Density",
       "Extinction of the near fog at and below its base height, per metre (0.01: about 300 m of visibility)"),
    _p('VOLLIGHT_FOG_HEIGHT_FALLOFF', 'FLOAT', 0.05, 0.0, 1.0, 'INV_LENGTH', 'FOG', "Fog Height Falloff",
       "How fast the near fog thins above its base height: its density falls by e per 1/falloff metres"),
    _p('VOLLIGHT_FOG_BASE_HEIGHT', 'FLOAT', 0.0, -1000.0, 10000.0, 'LENGTH', 'FOG', "Fog Base Height",
       "Height up to which the near fog has its full density"),
    _p('VOLLIGHT_FOG_ANISOTROPY', 'FLOAT', 0.6, -0.9, 0.9, 'NONE', 'FOG', "Fog Anisotropy",
       "Henyey-Greenstein g of the near fog: 0 scatters evenly, towards 1 the fog glows around the sun"),
    _p('VOLLIGHT_FOG_NOISE', 'FLOAT', 0.0, 0.0, 1.0, 'FACTOR', 'FOG', "Fog Noise",
       "How patchy the near fog is: its density varies by a 3D noise that drifts with the ground wind (0 = even)"),
    _p('VOLLIGHT_FOG_NOISE_SIZE', 'FLOAT', 30.0, 0.1, 100000.0, 'LENGTH', 'FOG', "Fog Noise Size",
       "Size of the near fog's noise pattern (one tile of the noise texture)"),

    # RAIN: the talk's camera-centred GPU rain. Defaults are the talk's values. Emit
    # speed is far above real terminal velocity (about 9 m/s) to read as streaks.
    _p('RAIN_PARTICLE_EMIT_RATE', 'INT', 0, 0, 1000000, 'RATE', 'RAIN', "Emit Rate",
       "Rain particles emitted per second (0 = no rain)"),
    _p('RAIN_DEPTH_MAP_RADIUS', 'FLOAT', 100.0, 1.0, 1000.0, 'LENGTH', 'RAIN', "Depth Map Radius",
       "Half-width of the top-down depth map that stops rain under roofs"),
    _p('RAIN_EMIT_RADIUS', 'FLOAT', 30.0, 0.0, 500.0, 'LENGTH', 'RAIN', "Emit Radius",
       "Radius around the camera in which rain is emitted"),
    _p('RAIN_EMIT_HEIGHT', 'FLOAT', 50.0, 0.0, 1000.0, 'LENGTH', 'RAIN', "Emit Height",
       "Height above the camera at which rain is emitted"),
    _p('RAIN_EMIT_SPEED', 'FLOAT', 40.0, 0.0, 200.0, 'VELOCITY', 'RAIN', "Emit Speed",
       "Falling speed of the rain drops"),
    _p('RAIN_EMIT_SPEEDRANDOM', 'FLOAT', 10.0, 0.0, 100.0, 'VELOCITY', 'RAIN', "Speed Random",
       "Random variation of the falling speed"),
    _p('RAIN_EMIT_SPREAD', 'FLOAT', 0.003, 0.0, 1.0, 'FACTOR', 'RAIN', "Spread",
       "Random sideways spread of the drop direction, as a fraction of the falling speed"),
    _p('RAIN_LIFE_SPAN', 'FLOAT', 3.0, 0.0, 60.0, 'TIME', 'RAIN', "Life Span",
       "Lifetime of a rain particle"),

    # SURFACE: inputs of the wet-material model (Lagarde 2012 as cited by the talk).
    _p('WETNESS', 'FLOAT', 0.0, 0.0, 1.0, 'FACTOR', 'SURFACE', "Wetness",
       "How wet surfaces are: darker diffuse, lower roughness"),
    _p('PUDDLES', 'FLOAT', 0.0, 0.0, 1.0, 'FACTOR', 'SURFACE', "Puddles",
       "How much standing water collects in the hollows of surfaces"),

    # WIND near the ground. Gust is a speed in m/s added on top of WIND_SPEED at gust
    # peaks (not a gust factor), so calm air with gusts stays expressible.
    _p('WIND_SPEED', 'FLOAT', 3.0, 0.0, 100.0, 'VELOCITY', 'WIND', "Speed",
       "Mean wind speed near the ground"),
    _p('WIND_DIRECTION', 'ANGLE', 270.0, 0.0, 360.0, 'ANGLE', 'WIND', "Direction",
       "Compass direction the wind blows from (0 = north, 90 = east)"),
    _p('WIND_GUST', 'FLOAT', 1.0, 0.0, 100.0, 'VELOCITY', 'WIND', "Gust",
       "Extra speed added on top of the mean wind at gust peaks"),

    # EXPOSURE: an artist offset on top of the physically based exposure.
    _p('EXPOSURE_COMPENSATION', 'FLOAT', 0.0, -10.0, 10.0, 'EV', 'EXPOSURE', "Exposure Compensation",
       "Exposure offset in stops applied to all lights and the sky"),
)

PARAM_BY_KEY = {p.key: p for p in PARAMS}
