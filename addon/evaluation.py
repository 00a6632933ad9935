"""From `scene.firmament` to one evaluated state: properties -> core objects -> core evaluation.

This is the only place that turns Blender properties into core objects (TimeOfDay, Weather,
WeatherTrack) and calls core.weather.evaluate and core.astronomy. Parsed weathers and the
built track are cached by content, so the frame-change handler does only the per-frame maths.
The result is a plain `Evaluation` (no bpy types) that addon.rig applies to the scene.
"""
from dataclasses import dataclass, field
import hashlib

import math
import os

import numpy as np

from ..core import aerial, astronomy, celestial, sky, sky_lut, sunlight
from ..core.weather import TimeOfDay, WeatherKey, WeatherTrack, evaluate
from ..core.weather_file import WeatherFileError, parse_weather
from ..core.weather_params import PARAMS
from .props import param_to_core


@dataclass
class Evaluation:
    frame: float
    hour: float                     # local clock time of day, 0..24
    utc: object                     # datetime (UTC)
    sun_azimuth: float              # degrees clockwise from north
    sun_elevation: float            # apparent degrees
    moon_azimuth: float
    moon_elevation: float
    moon_fraction: float
    sun_rgb: tuple
    sun_irradiance: float           # W/m2, before exposure compensation
    moon_rgb: tuple
    moon_irradiance: float
    params: dict                    # PARAMS key -> value (core units), overrides applied
    weather_label: str = ""
    warnings: list = field(default_factory=list)
    lighting: object = None         # core.sky.Lighting, or None when the sky tables could not load
    ev: float = 0.0                 # exposure value in use
    extinction_rgb: tuple = (0.0, 0.0, 0.0)   # ground-level extinction of the air (1/m), aerial perspective


DATA_DIR = os.path.join(os.path.dirname(os.path.dirname(os.path.abspath(__file__))), "data")
_luts = {}


def sky_luts():
    """The fitted sky tables from the extension's data/ (loaded once); raises ValueError naming the file."""
    hit = _luts.get(DATA_DIR)
    if hit is None:
        try:
            hit = (sky_lut.load_luts(DATA_DIR), aerial.load_ap_table(DATA_DIR))
        except ValueError as exc:
            hit = exc
        _luts[DATA_DIR] = hit
    if isinstance(hit, ValueError):
        raise hit
    return hit


def star_matrix(latitude_deg, longitude_deg, utc, north_offset_rad):
    """Scene directions -> equatorial (J2000, precessed to the date): the sky turns with sidereal time.

    The scene frame is the compass frame turned by north_offset (azimuth A appears at A - offset),
    so a scene direction is first turned back by Rz(-offset)."""
    lst = astronomy.local_sidereal_time_deg(longitude_deg, utc)
    years = (utc.year + (utc.timetuple().tm_yday - 1) / 365.25) - 2000.0
    c, s = math.cos(-north_offset_rad), math.sin(-north_offset_rad)
    rz = np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])
    return celestial.equatorial_frame(latitude_deg, lst, precession_years=years) @ rz


def _direction(azimuth_deg, elevation_deg, north_offset_rad):
    az = math.radians(azimuth_deg) - north_offset_rad
    el = math.radians(elevation_deg)
    return np.array([math.sin(az) * math.cos(el), math.cos(az) * math.cos(el), math.sin(el)])


_OVERRIDES = tuple((spec.key, "use_" + spec.prop, spec.prop, spec) for spec in PARAMS)
_weather_cache = {}   # (name, sha1 of source) -> Weather or WeatherFileError
_track_cache = {}     # scene pointer -> (signature, WeatherTrack, labels, warnings)


def parsed_weather(item):
    """The core Weather of a library item, parsed once per distinct text."""
    digest = hashlib.sha1(item.source.encode("utf-8", "surrogatepass")).digest()
    key = (item.name, digest)
    hit = _weather_cache.get(key)
    if hit is None:
        try:
            hit = parse_weather(item.source, path=f"<weather '{item.name}'>")
        except WeatherFileError as exc:
            hit = exc
        if len(_weather_cache) > 256:
            _weather_cache.clear()
        _weather_cache[key] = hit
    return hit


def clear_caches():
    _weather_cache.clear()
    _track_cache.clear()
    _tod_cache.clear()
    _wind_cache.clear()
    _current.clear()


_tod_cache = {}


def time_of_day(props, frame_start, fps):
    """The core TimeOfDay for the scene (KEYED mode: the property's animated value at this frame).

    Cached by its arguments: in Start + Rate mode it is the same object every frame."""
    rate = props.hours_per_second if props.time_mode == 'RATE' else 0.0
    args = (props.latitude, props.longitude, props.year, props.month, props.day, props.utc_offset,
            props.use_dst, props.time_of_day, rate, fps, frame_start)
    tod = _tod_cache.get(args)
    if tod is None:
        if len(_tod_cache) > 64:
            _tod_cache.clear()
        tod = _tod_cache[args] = TimeOfDay(
            latitude_deg=args[0], longitude_deg=args[1], year=args[2], month=args[3], day=args[4],
            utc_offset_hours=args[5], dst=args[6], mode='RATE', start_hour=args[7],
            hours_per_second=rate, fps=fps, frame_start=frame_start)
    return tod


def weather_track(props):
    """The core WeatherTrack of the scene's keys (cached by content), with warnings for broken keys."""
    library = {w.name: w for w in props.weathers}
    sig_parts = []
    for k in props.weather_keys:
        item = library.get(k.weather)
        sig_parts.append((k.frame, k.weather, k.transition, item.source if item is not None else None))
    signature = tuple(sig_parts)
    cache_key = props.as_pointer()
    hit = _track_cache.get(cache_key)
    if hit is not None and hit[0] == signature:
        return hit[1], hit[2]
    keys, warnings = [], []
    for frame, name, transition, source in signature:
        if source is None:
            warnings.append(f"Weather key at frame {frame}: no weather named '{name}' in the library")
            continue
        weather = parsed_weather(library[name])
        if isinstance(weather, WeatherFileError):
            warnings.append(f"Weather '{name}' is not valid: {weather}")
            continue
        keys.append(WeatherKey(frame=float(frame), weather=weather, transition=float(transition)))
    track = WeatherTrack(keys)
    _track_cache[cache_key] = (signature, track, warnings)
    return track, warnings


def weather_label(track, frame):
    """'Clear', or 'Clear -> Storm 40%' while a transition runs."""
    current = None
    for i, key in enumerate(track.keys):
        if key.frame <= frame:
            current = i
    if current is None:
        return track.keys[0].weather.name if track.keys else "(defaults)"
    key = track.keys[current]
    if current > 0 and key.transition > 0 and frame < key.frame + key.transition:
        t = (frame - key.frame) / key.transition
        return f"{track.keys[current - 1].weather.name} -> {key.weather.name} {100 * t:.0f}%"
    return key.weather.name


def _clock(scene, frame):
    """(props, frame, fps, TimeOfDay) of `scene` at `frame` (default: the current frame)."""
    props = scene.firmament
    if frame is None:
        frame = scene.frame_current + scene.frame_subframe
    render = scene.render
    fps = render.fps / render.fps_base
    return props, frame, fps, time_of_day(props, scene.frame_start, fps)


def evaluate_scene(scene, frame=None):
    """Evaluate time of day, astronomy and weather for `scene` at `frame` (default: current frame)."""
    props, frame, fps, tod = _clock(scene, frame)
    hour = tod.time_of_day_at(frame)
    utc = tod.utc_at(frame)

    track, warnings = weather_track(props)
    params = _params_at(props, track, frame, hour)

    lat, lon = props.latitude, props.longitude
    sun_az, sun_el = astronomy.sun_position(lat, lon, utc)
    moon_az, moon_el = astronomy.moon_position(lat, lon, utc)
    fraction = astronomy.moon_illuminated_fraction(utc)
    g, overcast = params["SKY_HAZINESS"], params["OVERCAST_AMOUNT"]
    lighting = None
    ev = 0.0
    extinction = (0.0, 0.0, 0.0)
    try:
        luts, ap_table = sky_luts()
        extinction = _extinction(ap_table, g)
    except ValueError as exc:
        warnings = warnings + [f"Sky tables unavailable, using the simple sky model: {exc}"]
        luts = None
    if luts is not None:
        props_exposure = getattr(props, "use_manual_exposure", False)
        lighting = sky.frame_lighting(
            _direction(sun_az, sun_el, props.north_offset), _direction(moon_az, moon_el, props.north_offset),
            fraction, g, overcast, luts, compensation_ev=params["EXPOSURE_COMPENSATION"],
            ev_override=props.exposure_ev if props_exposure else None,
            equatorial_matrix=star_matrix(lat, lon, utc, props.north_offset),
            night_brightness_ev=getattr(props, "night_brightness", 0.0),
            ground_albedo=tuple(getattr(props, "ground_albedo", (0.3, 0.3, 0.3))))
        ev = lighting.ev
        sun_rgb, sun_irr = _rgb_strength(lighting.sun_irradiance_rgb)
        moon_rgb, moon_irr = _rgb_strength(lighting.moon_irradiance_rgb)
    else:
        haze = sunlight.haziness_from_mie_g(g)
        sun_rgb, sun_irr = sunlight.sun_lamp(sun_el, haze, overcast)
        moon_rgb, moon_irr = sunlight.moon_lamp(moon_el, fraction, haze, overcast)
    return Evaluation(frame=frame, hour=hour, utc=utc, sun_azimuth=sun_az, sun_elevation=sun_el,
                      moon_azimuth=moon_az, moon_elevation=moon_el, moon_fraction=fraction,
                      sun_rgb=tuple(sun_rgb), sun_irradiance=sun_irr, moon_rgb=tuple(moon_rgb),
                      moon_irradiance=moon_irr, params=params,
                      weather_label=weather_label(track, frame), warnings=warnings,
                      lighting=lighting, ev=ev, extinction_rgb=extinction)


def _params_at(props, track, frame, hour):
    """The weather parameters at a frame: the track's blend, then the artist's overrides."""
    params = evaluate(track, frame, hour)
    ov = props.overrides
    for key, use, prop, spec in _OVERRIDES:
        if getattr(ov, use):
            params[key] = param_to_core(spec, getattr(ov, prop))
    return params


# ---------------------------------------------------------------------------------------------
# The frame handler's evaluation, for the render engine: one evaluation per frame and edit
# ---------------------------------------------------------------------------------------------

_current = {}        # scene pointer -> (frame, Evaluation) written by the frame / depsgraph handlers


def remember(scene, ev):
    """Keep the handler's evaluation of `scene` (addon.handlers.update_scene calls this after every
    evaluation, on frame changes and on edits), so the engine's sync reuses it."""
    _current[scene.as_pointer()] = (ev.frame, ev)


def current(scene):
    """The Evaluation of `scene` at its current frame: the handler's when it was made for this
    frame, else a new one (remembered)."""
    frame = scene.frame_current + scene.frame_subframe
    hit = _current.get(scene.as_pointer())
    if hit is not None and hit[0] == frame:
        return hit[1]
    ev = evaluate_scene(scene, frame)
    remember(scene, ev)
    return ev


_wind_cache = {}     # (signature) -> core.wind.WindIntegral of both winds
WIND_KEYS = {"clouds": ("CLOUD_WIND_SPEED", "CLOUD_WIND_DIRECTION"), "ground": ("WIND_SPEED", "WIND_DIRECTION")}


def cloud_params(scene, params, wind_offset=None):
    """The frame's core.clouds.CloudParams from its weather parameters (core units), the cloud
    wind's offset ({"clouds": (east, north)}, wind_offsets) and the scene's seed; None when the
    scene's clouds are off or the weather has none (coverage or density 0)."""
    from ..core.clouds import CloudParams
    props = scene.firmament
    if not getattr(props, "use_clouds", True):
        return None
    wind = (wind_offset or {}).get("clouds", (0.0, 0.0))
    clouds = CloudParams.from_weather(params, wind_offset=wind, seed=int(getattr(props, "cloud_seed", 0)))
    if clouds.coverage <= 0.0 or clouds.density <= 0.0 or clouds.altitude_min == clouds.altitude_max:
        return None
    return clouds


def wind_offsets(scene, frame=None):
    """{"clouds": (east, north), "ground": (east, north)}: metres the cloud-level and the ground
    wind moved the air since the scene's first frame (core.wind: the integral of the weather's
    wind over the timeline, so a frame's value does not depend on what was drawn before)."""
    from ..core.wind import WindIntegral, wind_velocity
    props, frame, fps, tod = _clock(scene, frame)
    track, _warnings = weather_track(props)
    overrides = tuple((use, getattr(props.overrides, use), getattr(props.overrides, prop))
                      for _key, use, prop, _spec in _OVERRIDES if getattr(props.overrides, use))
    # Start + Rate: the clock is a function of the frame (tod is cached by its arguments). Keyed: the
    # hour is an animated property; the weather's hour dependence is taken at this frame's clock
    # (re-integrating every frame would make an animation quadratic)
    clock = id(tod) if props.time_mode == 'RATE' else "keyed"
    signature = (scene.as_pointer(), id(track), clock, scene.frame_start, fps, overrides)
    integral = _wind_cache.get(signature)
    if integral is None:
        if len(_wind_cache) > 16:
            _wind_cache.clear()

        def velocities(f):          # both winds from one weather evaluation of the frame
            p = _params_at(props, track, f, tod.time_of_day_at(f))
            return np.concatenate([wind_velocity(p[speed], p[direction]) for speed, direction in WIND_KEYS.values()])
        integral = _wind_cache[signature] = WindIntegral(velocities, scene.frame_start, fps, dim=2 * len(WIND_KEYS))
    offset = integral.offset(frame)
    return {kind: (float(offset[2 * k]), float(offset[2 * k + 1])) for k, kind in enumerate(WIND_KEYS)}


_extinction_memo = {}


def _extinction(ap_table, haziness):
    """aerial.extinction_for_haziness as a tuple, memoised: the haziness rarely changes between frames."""
    key = (id(ap_table), float(haziness))
    hit = _extinction_memo.get(key)
    if hit is None:
        if len(_extinction_memo) > 256:
            _extinction_memo.clear()
        hit = _extinction_memo[key] = tuple(float(x) for x in aerial.extinction_for_haziness(ap_table, haziness))
    return hit


def _rgb_strength(irradiance_rgb):
    """A lamp colour (max channel 1) and strength (W/m2) carrying an RGB irradiance."""
    e = [max(float(x), 0.0) for x in irradiance_rgb]
    peak = max(e)
    if peak <= 0.0:
        return (1.0, 1.0, 1.0), 0.0
    return tuple(x / peak for x in e), peak
