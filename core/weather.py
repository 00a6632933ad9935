"""The weather model: parameter curves over the time of day, weathers, weather tracks and the clock.

Following the "Weather System" section of "Rendering Techniques of Final Fantasy XV"
(SIGGRAPH 2016), a Weather is a set of parameter curves keyed by the hour of the day
(its weather file is a table of parameters x hours), and a WeatherTrack changes weather
over the animation by cross-fading from one weather to the next. Curves are cyclic over
24 h and interpolate STEP, LINEAR or SMOOTH; SMOOTH is a cyclic monotone cubic Hermite
spline whose tangents are the weighted harmonic means of the neighbouring secants
(Fritsch & Carlson 1980; Fritsch & Butland 1984, the PCHIP rule), so it is C1 and never
overshoots its keys. Blends lerp FLOAT parameters, lerp ANGLE parameters along the
shorter arc, lerp and round INT parameters and switch BOOL parameters half-way; the
transition weight is a smoothstep. TimeOfDay maps frames to the local clock and to UTC
for the astronomy code. Everything here is plain Python: evaluate() runs in Blender's
frame-change handler, and for a handful of scalars per parameter plain floats are
faster than numpy.
"""
import datetime
import difflib
import math
import numbers
import operator
from bisect import bisect_right
from collections.abc import Mapping
from dataclasses import dataclass, field

from .weather_params import PARAMS, PARAM_BY_KEY

INTERPOLATIONS = ('STEP', 'LINEAR', 'SMOOTH')
TIME_MODES = ('RATE', 'KEYED')

# Keys closer than this (hours, cyclically) would make a segment's slope overflow.
MIN_HOUR_STEP = 1e-6

_KIND_CODE = {'FLOAT': 0, 'ANGLE': 1, 'INT': 2, 'BOOL': 3}
_DEFAULTS = {p.key: p.default for p in PARAMS}
_BLEND_PLAN = tuple((p.key, _KIND_CODE[p.kind], p.minimum, p.maximum) for p in PARAMS)


def _wrap360(x):
    x %= 360.0
    return 0.0 if x >= 360.0 else x      # a tiny negative x gives 360.0 in floating point


def _round(x):
    return float(math.floor(x + 0.5))    # half up, unlike round()'s half to even


# ----------------------------------------------------------------------------- splines

def _build_spline(hours, values, interpolation, angular=False):
    """Precompute a cyclic spline as (hours, segments) for _eval_spline.

    segments[j] belongs to bisect_right(hours, x) == j: segments[0] is the midnight
    segment shifted a day back (for x before the first key), segments[1..n] start at
    the keys. Each is (start, 1/length, v0, a1, a2, a3, lo, hi) with the value
    v0 + t*(a1 + t*(a2 + t*a3)) at t = (x - start)/length, clamped to [lo, hi].
    angular: differences are taken along the shorter arc of the 360 degree circle.
    """
    n = len(hours)
    h_end = hours[1:] + (hours[0] + 24.0,)
    v_end = values[1:] + values[:1]
    dh = [h_end[i] - hours[i] for i in range(n)]
    if angular:
        dv = [(v_end[i] - values[i] + 180.0) % 360.0 - 180.0 for i in range(n)]
        v_end = [values[i] + dv[i] for i in range(n)]
    else:
        dv = [v_end[i] - values[i] for i in range(n)]
    m = [0.0] * n
    if interpolation == 'SMOOTH':
        slope = [dv[i] / dh[i] for i in range(n)]
        for i in range(n):                 # i - 1 == -1 is the midnight segment: cyclic
            sl, sr, hl, hr = slope[i - 1], slope[i], dh[i - 1], dh[i]
            if sl * sr > 0.0:              # a local extremum or flat side keeps tangent 0
                w1, w2 = 2.0 * hr + hl, hr + 2.0 * hl
                m[i] = (w1 + w2) / (w1 / sl + w2 / sr)
    segments = []
    for i in range(n):
        if interpolation == 'STEP':
            a1 = a2 = a3 = 0.0
        elif interpolation == 'LINEAR':
            a1, a2, a3 = dv[i], 0.0, 0.0
        else:
            a1, b1 = dh[i] * m[i], dh[i] * m[(i + 1) % n]
            a2, a3 = 3.0 * dv[i] - 2.0 * a1 - b1, a1 + b1 - 2.0 * dv[i]
        lo, hi = min(values[i], v_end[i]), max(values[i], v_end[i])
        segments.append((hours[i], 1.0 / dh[i], values[i], a1, a2, a3, lo, hi))
    last = segments[-1]
    segments.insert(0, (last[0] - 24.0,) + last[1:])
    return hours, tuple(segments)


def _eval_spline(hours, segments, x):
    start, inv, v, a1, a2, a3, lo, hi = segments[bisect_right(hours, x)]
    t = (x - start) * inv
    v += t * (a1 + t * (a2 + t * a3))
    return lo if v < lo else hi if v > hi else v


def _hour_of_day(hour):
    if not math.isfinite(hour):
        raise ValueError(f"hour must be finite, got {hour!r}")
    x = hour % 24.0
    return 0.0 if x >= 24.0 else x


# ----------------------------------------------------------------------------- Curve

@dataclass(frozen=True, eq=True)
class Curve:
    """A parameter over the time of day: keys at hours in [0, 24), cyclic (hour 24 is hour 0).

    STEP holds the last key at or before the hour, LINEAR interpolates linearly, SMOOTH
    is a C1 monotone cubic that never leaves the range of the two neighbouring keys;
    all three wrap from the last key to the first through midnight. One key means a
    constant. Hours must increase by at least MIN_HOUR_STEP, across midnight too.
    """
    hours: tuple
    values: tuple
    interpolation: str = 'LINEAR'
    _spline: tuple = field(init=False, repr=False, compare=False)

    def __post_init__(self):
        hours = tuple(float(h) + 0.0 for h in self.hours)       # + 0.0 turns -0.0 into 0.0
        values = tuple(float(v) for v in self.values)
        if not hours or len(hours) != len(values):
            raise ValueError(f"a curve needs as many values as hours, and at least one; "
                             f"got {len(hours)} hours and {len(values)} values")
        if self.interpolation not in INTERPOLATIONS:
            raise ValueError(f"unknown interpolation {self.interpolation!r}; expected one of {INTERPOLATIONS}")
        for h in hours:
            if not 0.0 <= h < 24.0:
                raise ValueError(f"curve hour {h!r} is outside [0, 24)")
        for v in values:
            if not math.isfinite(v):
                raise ValueError(f"curve value {v!r} is not finite")
        for a, b in zip(hours, hours[1:] + (hours[0] + 24.0,)):
            if len(hours) > 1 and not b - a >= MIN_HOUR_STEP:
                raise ValueError(f"curve hours must increase by at least {MIN_HOUR_STEP} h "
                                 f"(cyclically); got {a!r} then {b % 24.0!r}")
        object.__setattr__(self, 'hours', hours)
        object.__setattr__(self, 'values', values)
        spline = None if len(hours) == 1 else _build_spline(hours, values, self.interpolation)
        object.__setattr__(self, '_spline', spline)

    def evaluate(self, hour: float) -> float:
        """The curve's value at `hour` (any finite float; taken modulo 24)."""
        x = _hour_of_day(hour)
        if self._spline is None:
            return self.values[0]
        return _eval_spline(*self._spline, x)


# ----------------------------------------------------------------------------- Weather

class CurveMap(Mapping):
    """A read-only, hashable mapping of parameter key -> Curve, iterated in PARAMS order."""
    __slots__ = ('_items',)

    def __init__(self, curves=()):
        items = dict(curves)
        order = {p.key: i for i, p in enumerate(PARAMS)}
        self._items = dict(sorted(items.items(), key=lambda kv: (order.get(kv[0], len(order)), str(kv[0]))))

    def __getitem__(self, key):
        return self._items[key]

    def __iter__(self):
        return iter(self._items)

    def __len__(self):
        return len(self._items)

    def __hash__(self):
        return hash(frozenset(self._items.items()))

    def __repr__(self):
        return f"CurveMap({self._items!r})"


def _check_curve(key, curve):
    if key not in PARAM_BY_KEY:
        close = difflib.get_close_matches(str(key), PARAM_BY_KEY, n=1)
        hint = f" (did you mean {close[0]!r}?)" if close else ""
        raise ValueError(f"unknown weather parameter {key!r}{hint}")
    if not isinstance(curve, Curve):
        raise ValueError(f"{key}: expected a Curve, got {type(curve).__name__}")
    spec = PARAM_BY_KEY[key]
    for v in curve.values:
        if not spec.minimum <= v <= spec.maximum:
            raise ValueError(f"{key}: value {v!r} is outside [{spec.minimum!r}, {spec.maximum!r}]")
        if spec.kind == 'INT' and not v.is_integer():
            raise ValueError(f"{key}: INT parameter has non-integer value {v!r}")
        if spec.kind == 'BOOL' and v not in (0.0, 1.0):
            raise ValueError(f"{key}: BOOL parameter has value {v!r}; expected 0 or 1")


def _check_text(what, text, allow_empty):
    if not isinstance(text, str):
        raise ValueError(f"weather {what} must be a str, got {type(text).__name__}")
    if not text and not allow_empty:
        raise ValueError(f"weather {what} must not be empty")
    for ch in text:
        if ch < ' ' or '\x7f' <= ch <= '\x9f' or '\ud800' <= ch <= '\udfff':
            raise ValueError(f"weather {what} contains the control character U+{ord(ch):04X}")


@dataclass(frozen=True, eq=True)
class Weather:
    """A named set of parameter curves; parameters without a curve keep their ParamSpec default.

    FLOAT curves interpolate as keyed, ANGLE curves along the shorter arc (result in
    [0, 360)), INT curves interpolate as keyed and round half up, BOOL curves are
    always STEP whatever their interpolation says. Values must lie in their
    ParamSpec's range (INT whole, BOOL 0 or 1). All results are floats.
    """
    name: str
    curves: Mapping
    description: str = ''
    _const: dict = field(init=False, repr=False, compare=False)
    _varying: tuple = field(init=False, repr=False, compare=False)
    _by_key: dict = field(init=False, repr=False, compare=False)

    def __post_init__(self):
        _check_text('name', self.name, allow_empty=False)
        _check_text('description', self.description, allow_empty=True)
        curves = CurveMap(self.curves)
        for key, curve in curves.items():
            _check_curve(key, curve)
        object.__setattr__(self, 'curves', curves)

        const = dict(_DEFAULTS)
        varying, by_key = [], {}
        for key, curve in curves.items():
            kind = PARAM_BY_KEY[key].kind
            if len(curve.hours) == 1:
                v = curve.values[0]
                const[key] = _wrap360(v) if kind == 'ANGLE' else v
                continue
            if kind == 'ANGLE':
                spline = _build_spline(curve.hours, curve.values, curve.interpolation, angular=True)
            elif kind == 'BOOL' and curve.interpolation != 'STEP':
                spline = _build_spline(curve.hours, curve.values, 'STEP')
            else:
                spline = curve._spline
            entry = (key, spline[0], spline[1], _KIND_CODE[kind])
            varying.append(entry)
            by_key[key] = entry
        object.__setattr__(self, '_const', const)
        object.__setattr__(self, '_varying', tuple(varying))
        object.__setattr__(self, '_by_key', by_key)

    def value(self, key: str, hour: float) -> float:
        """One parameter's value at `hour` (taken modulo 24)."""
        x = _hour_of_day(hour)
        entry = self._by_key.get(key)
        if entry is None:
            if key not in PARAM_BY_KEY:
                raise KeyError(key)
            return self._const[key]
        _, hours, segments, code = entry
        v = _eval_spline(hours, segments, x)
        return _wrap360(v) if code == 1 else _round(v) if code == 2 else v

    def values(self, hour: float) -> dict:
        """Every parameter's value at `hour`, as a new dict in PARAMS order."""
        x = _hour_of_day(hour)
        out = self._const.copy()
        for key, hours, segments, code in self._varying:
            start, inv, v, a1, a2, a3, lo, hi = segments[bisect_right(hours, x)]
            t = (x - start) * inv
            v += t * (a1 + t * (a2 + t * a3))
            v = lo if v < lo else hi if v > hi else v
            if code == 1:
                v %= 360.0
                if v >= 360.0:
                    v = 0.0
            elif code == 2:
                v = float(math.floor(v + 0.5))
            out[key] = v
        return out


# ----------------------------------------------------------------------------- blending

def _blend(a, b, t):
    """Blend two complete value dicts in PARAMS order; 0 < t < 1."""
    out = {}
    for (key, code, lo, hi), x, y in zip(_BLEND_PLAN, a.values(), b.values()):
        if x == y:
            out[key] = x
        elif code == 0:
            v = x + (y - x) * t
            out[key] = lo if v < lo else hi if v > hi else v
        elif code == 1:
            v = (x + ((y - x + 180.0) % 360.0 - 180.0) * t) % 360.0
            out[key] = 0.0 if v >= 360.0 else v
        elif code == 2:
            out[key] = float(math.floor(x + (y - x) * t + 0.5))
        else:
            out[key] = y if t >= 0.5 else x
    return out


def blend_values(a: dict, b: dict, t: float) -> dict:
    """Blend two parameter dicts (each holding every parameter) by t in [0, 1].

    FLOAT lerps, ANGLE lerps along the shorter arc and wraps to [0, 360), INT lerps and
    rounds half up, BOOL switches to b at t >= 0.5. t = 0 returns a's values and t = 1
    b's values exactly; t is clamped to [0, 1]. The result is in PARAMS order.
    """
    if not math.isfinite(t):
        raise ValueError(f"blend factor must be finite, got {t!r}")
    try:
        a = {p.key: float(a[p.key]) for p in PARAMS}
        b = {p.key: float(b[p.key]) for p in PARAMS}
    except KeyError as e:
        raise ValueError(f"blend_values needs every weather parameter; {e.args[0]!r} is missing") from None
    if t <= 0.0:
        return a
    if t >= 1.0:
        return b
    return _blend(a, b, t)


# ----------------------------------------------------------------------------- tracks

@dataclass(frozen=True)
class WeatherKey:
    """From `frame` on, the weather blends in from the previous state over `transition` frames."""
    frame: float
    weather: Weather
    transition: float = 0.0

    def __post_init__(self):
        if not math.isfinite(self.frame):
            raise ValueError(f"weather key frame must be finite, got {self.frame!r}")
        if not isinstance(self.weather, Weather):
            raise ValueError(f"weather key needs a Weather, got {type(self.weather).__name__}")
        if not (math.isfinite(self.transition) and self.transition >= 0.0):
            raise ValueError(f"weather key transition must be a finite number of frames >= 0, "
                             f"got {self.transition!r}")


class WeatherTrack:
    """Weather keys sorted by frame (stable, so keys on the same frame keep their order)."""
    __slots__ = ('keys', '_frames', '_transitions', '_weathers')

    def __init__(self, keys=()):
        keys = tuple(sorted(keys, key=lambda k: k.frame))
        for k in keys:
            if not isinstance(k, WeatherKey):
                raise ValueError(f"a weather track holds WeatherKey objects, got {type(k).__name__}")
        self.keys = keys
        self._frames = [float(k.frame) for k in keys]
        self._transitions = [float(k.transition) for k in keys]
        self._weathers = [k.weather for k in keys]

    def __len__(self):
        return len(self.keys)

    def __repr__(self):
        return f"WeatherTrack({list(self.keys)!r})"


def evaluate(track: WeatherTrack, frame: float, hour: float) -> dict:
    """Every parameter's value at `frame` and time of day `hour`, in PARAMS order.

    With keys k = 0..last (last being the latest key with frame_k <= frame) the state is
    S_0 = W_0(hour) and S_k = blend(S_(k-1), W_k(hour), w_k) with the smoothstep weight
    w_k = smoothstep(clamp((frame - frame_k) / transition_k, 0, 1)); the result is
    S_last. Before the first key the first key's weather holds; an empty track gives
    the defaults. Blending the previous *state* keeps the result continuous when a key
    interrupts an unfinished transition. The chain starts at the latest fully arrived key.
    """
    if not math.isfinite(frame):
        raise ValueError(f"frame must be finite, got {frame!r}")
    frames = track._frames
    if not frames:
        _hour_of_day(hour)
        return dict(_DEFAULTS)
    last = bisect_right(frames, frame) - 1
    if last <= 0:
        return track._weathers[0].values(hour)
    transitions, weathers = track._transitions, track._weathers
    k = last
    while k > 0 and transitions[k] > 0.0 and frame < frames[k] + transitions[k]:
        k -= 1
    state = weathers[k].values(hour)
    for j in range(k + 1, last + 1):
        s = (frame - frames[j]) / transitions[j]
        if s >= 1.0:
            state = weathers[j].values(hour)
            continue
        w = s * s * (3.0 - 2.0 * s)
        if w > 0.0:
            state = _blend(state, weathers[j].values(hour), w)
    return state


# ----------------------------------------------------------------------------- clock

@dataclass(frozen=True)
class TimeOfDay:
    """The local clock over the animation, and the place and date it belongs to.

    hour_at(frame) counts local clock hours from local midnight of the date
    (year, month, day), the local date at frame_start (more precisely, the date the
    clock's hour 0 belongs to). RATE: start_hour at frame_start, advancing
    hours_per_second per second of animation at `fps`. KEYED: (frame, hour) keys,
    linear between and held outside; hours may exceed 24 to run into the next day. The
    local clock is UTC + utc_offset_hours, plus one hour when dst is set.
    """
    latitude_deg: float
    longitude_deg: float
    year: int
    month: int
    day: int
    utc_offset_hours: float = 0.0
    dst: bool = False
    mode: str = 'RATE'
    start_hour: float = 12.0
    hours_per_second: float = 0.0
    fps: float = 24.0
    frame_start: float = 1.0
    keys: tuple = ()
    _key_frames: tuple = field(init=False, repr=False, compare=False)

    def __post_init__(self):
        for name in ('latitude_deg', 'longitude_deg', 'utc_offset_hours', 'start_hour',
                     'hours_per_second', 'fps', 'frame_start'):
            value = getattr(self, name)
            if isinstance(value, bool) or not isinstance(value, numbers.Real) or not math.isfinite(value):
                raise ValueError(f"TimeOfDay.{name} must be a finite number, got {value!r}")
        if not -90.0 <= self.latitude_deg <= 90.0:
            raise ValueError(f"latitude must be in [-90, 90] degrees, got {self.latitude_deg!r}")
        if not -180.0 <= self.longitude_deg <= 180.0:
            raise ValueError(f"longitude must be in [-180, 180] degrees (east positive), got {self.longitude_deg!r}")
        if not -14.0 <= self.utc_offset_hours <= 14.0:
            raise ValueError(f"UTC offset must be in [-14, 14] hours, got {self.utc_offset_hours!r}")
        for name in ('year', 'month', 'day'):
            value = getattr(self, name)
            try:
                if isinstance(value, bool):
                    raise TypeError
                object.__setattr__(self, name, operator.index(value))
            except TypeError:
                raise ValueError(f"TimeOfDay.{name} must be an int, got {value!r}") from None
        try:
            datetime.date(self.year, self.month, self.day)
        except ValueError as e:
            raise ValueError(f"invalid date {self.year:04d}-{self.month:02d}-{self.day:02d}: {e}") from None
        if self.mode not in TIME_MODES:
            raise ValueError(f"unknown time-of-day mode {self.mode!r}; expected one of {TIME_MODES}")
        if self.fps <= 0.0:
            raise ValueError(f"fps must be positive, got {self.fps!r}")
        try:
            keys = tuple(sorted(((float(f), float(h)) for f, h in self.keys), key=lambda k: k[0]))
        except (TypeError, ValueError):
            raise ValueError(f"time-of-day keys must be (frame, hour) pairs of numbers, got {self.keys!r}") from None
        for f, h in keys:
            if not (math.isfinite(f) and math.isfinite(h)):
                raise ValueError(f"time-of-day key ({f!r}, {h!r}) is not finite")
        for (f0, _), (f1, _) in zip(keys, keys[1:]):
            if f0 == f1:
                raise ValueError(f"two time-of-day keys on frame {f0!r}")
        if self.mode == 'KEYED' and not keys:
            raise ValueError("KEYED time of day needs at least one (frame, hour) key")
        object.__setattr__(self, 'dst', bool(self.dst))
        object.__setattr__(self, 'keys', keys)
        object.__setattr__(self, '_key_frames', tuple(f for f, _ in keys))

    def hour_at(self, frame: float) -> float:
        """Local clock hours since local midnight of the start date (may exceed 24 or be negative)."""
        if self.mode == 'RATE':
            return self.start_hour + (frame - self.frame_start) / self.fps * self.hours_per_second
        keys = self.keys
        i = bisect_right(self._key_frames, frame)
        if i == 0:
            return keys[0][1]
        if i == len(keys):
            return keys[-1][1]
        (f0, h0), (f1, h1) = keys[i - 1], keys[i]
        return h0 + (h1 - h0) * (frame - f0) / (f1 - f0)

    def time_of_day_at(self, frame: float) -> float:
        """The local clock hour at `frame`, in [0, 24)."""
        return _hour_of_day(self.hour_at(frame))

    def utc_at(self, frame: float) -> datetime.datetime:
        """The UTC instant at `frame`, as a timezone-aware datetime."""
        hour = self.hour_at(frame)
        if not math.isfinite(hour):
            raise ValueError(f"frame {frame!r} gives a non-finite hour")
        utc_hours = hour - self.utc_offset_hours - (1.0 if self.dst else 0.0)
        midnight = datetime.datetime(self.year, self.month, self.day, tzinfo=datetime.timezone.utc)
        try:
            return midnight + datetime.timedelta(hours=utc_hours)
        except OverflowError:
            raise ValueError(f"frame {frame!r} is {hour!r} h from the start date: outside the calendar") from None
