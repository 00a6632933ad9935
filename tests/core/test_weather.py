"""Tests for core.weather_params and core.weather: curves, weathers, blending, tracks and the clock."""
import datetime
import math

import pytest
from hypothesis import assume, given, settings, strategies as st

from core import weather as W
from core.weather import Curve, TimeOfDay, Weather, WeatherKey, WeatherTrack, blend_values, evaluate
from core.weather_params import GROUPS, KINDS, PARAM_BY_KEY, PARAMS, UNITS
from strategies import grid_hour_lists, hour_lists, value_strategy

FLOAT_KEYS = [p.key for p in PARAMS if p.kind == 'FLOAT']
ALL_KEYS = [p.key for p in PARAMS]
UTC = datetime.timezone.utc


# ----------------------------------------------------------------------------- strategies

@st.composite
def curves_for(draw, spec, hours=hour_lists, interpolations=W.INTERPOLATIONS):
    hs = draw(hours)
    vs = draw(st.lists(value_strategy(spec), min_size=len(hs), max_size=len(hs)))
    return Curve(tuple(hs), tuple(vs), draw(st.sampled_from(interpolations)))


@st.composite
def weathers(draw, keys=ALL_KEYS, max_curves=8):
    chosen = draw(st.lists(st.sampled_from(keys), unique=True, max_size=max_curves))
    curves = {k: draw(curves_for(PARAM_BY_KEY[k])) for k in chosen}
    name = draw(st.text(st.characters(blacklist_categories=('Cc', 'Cs')), min_size=1, max_size=12))
    return Weather(name, curves)


@st.composite
def value_dicts(draw):
    """Complete parameter dicts as Weather.values makes them (angles in [0, 360))."""
    return {p.key: draw(st.floats(0.0, 360.0, exclude_max=True) if p.kind == 'ANGLE' else value_strategy(p))
            for p in PARAMS}


def cyclic_neighbours(curve, x):
    """The keys (hour, value) on either side of hour x in [0, 24), found by brute force."""
    pairs = list(zip(curve.hours, curve.values))
    before = [p for p in pairs if p[0] <= x]
    after = [p for p in pairs if p[0] > x]
    prev = before[-1] if before else pairs[-1]
    nxt = after[0] if after else pairs[0]
    return prev, nxt


# ----------------------------------------------------------------------------- parameters

def test_param_keys_unique_and_indexed():
    assert len(PARAM_BY_KEY) == len(PARAMS)
    assert all(PARAM_BY_KEY[p.key] is p for p in PARAMS)


@pytest.mark.parametrize('spec', PARAMS, ids=lambda p: p.key)
def test_param_spec_is_well_formed(spec):
    assert spec.key == spec.key.upper() and spec.key.isidentifier()
    assert spec.prop == spec.key.lower() and spec.prop.isidentifier()
    assert spec.kind in KINDS and spec.unit in UNITS and spec.group in GROUPS
    assert spec.minimum < spec.maximum
    assert spec.minimum <= spec.default <= spec.maximum
    assert spec.label and spec.description
    assert '\n' not in spec.description and not spec.description.endswith('.')
    if spec.kind in ('INT', 'BOOL'):
        assert spec.minimum.is_integer() and spec.maximum.is_integer() and spec.default.is_integer()
    if spec.kind == 'BOOL':
        assert (spec.minimum, spec.maximum) == (0.0, 1.0)
    if spec.kind == 'ANGLE':
        assert (spec.minimum, spec.maximum, spec.unit) == (0.0, 360.0, 'ANGLE')


def test_params_are_grouped_in_group_order():
    order = [GROUPS.index(p.group) for p in PARAMS]
    assert order == sorted(order)
    assert set(p.group for p in PARAMS) == set(GROUPS)


def test_required_params_exist():
    required = """SKY_HAZINESS OVERCAST_AMOUNT CLOUD_COVERAGE CLOUD_DENSITY CLOUD_ALTITUDE_MIN
    CLOUD_ALTITUDE_MAX CLOUD_WIND_SPEED CLOUD_WIND_DIRECTION VOLLIGHT_FARFOG_THICKNESS
    VOLLIGHT_FARFOG_ZNEAR VOLLIGHT_FARFOG_ZFAR VOLLIGHT_FARFOG_HEIGHT_DECAY
    VOLLIGHT_FARFOG_DISTANCE_DECAY VOLLIGHT_FARFOG_DEPTH_DECAY VOLLIGHT_FARFOG_EXTINCTION
    VOLLIGHT_FARFOG_TINT_R VOLLIGHT_FARFOG_TINT_G VOLLIGHT_FARFOG_TINT_B VOLLIGHT_FARFOG_BOTTOM_HEIGHT
    VOLLIGHT_FARFOG_PLAYER_RELATIVE VOLLIGHT_FOG_DENSITY VOLLIGHT_FOG_HEIGHT_FALLOFF VOLLIGHT_FOG_BASE_HEIGHT
    VOLLIGHT_FOG_ANISOTROPY VOLLIGHT_FOG_NOISE VOLLIGHT_FOG_NOISE_SIZE RAIN_PARTICLE_EMIT_RATE RAIN_DEPTH_MAP_RADIUS
    RAIN_EMIT_RADIUS
    RAIN_EMIT_HEIGHT RAIN_EMIT_SPEED RAIN_EMIT_SPEEDRANDOM RAIN_EMIT_SPREAD RAIN_LIFE_SPAN WETNESS
    PUDDLES WIND_SPEED WIND_DIRECTION WIND_GUST EXPOSURE_COMPENSATION""".split()
    assert [k for k in ALL_KEYS] == required
    assert PARAM_BY_KEY['RAIN_PARTICLE_EMIT_RATE'].kind == 'INT'
    assert PARAM_BY_KEY['VOLLIGHT_FARFOG_PLAYER_RELATIVE'].kind == 'BOOL'
    assert PARAM_BY_KEY['WIND_DIRECTION'].kind == PARAM_BY_KEY['CLOUD_WIND_DIRECTION'].kind == 'ANGLE'
    assert PARAM_BY_KEY['EXPOSURE_COMPENSATION'].minimum == -10 and PARAM_BY_KEY['EXPOSURE_COMPENSATION'].maximum == 10


# The example weather file of the FFXV talk (Weather System section).
TALK_VALUES = {
    'VOLLIGHT_FARFOG_THICKNESS': (2000, 0.5), 'VOLLIGHT_FARFOG_ZNEAR': (200,), 'VOLLIGHT_FARFOG_ZFAR': (8000,),
    'VOLLIGHT_FARFOG_HEIGHT_DECAY': (0.3,), 'VOLLIGHT_FARFOG_DISTANCE_DECAY': (0.02,),
    'VOLLIGHT_FARFOG_DEPTH_DECAY': (0.3,), 'VOLLIGHT_FARFOG_EXTINCTION': (0.001, 5),
    'VOLLIGHT_FARFOG_TINT_R': (0.5, 0.23), 'VOLLIGHT_FARFOG_TINT_G': (0.5,), 'VOLLIGHT_FARFOG_TINT_B': (0.5, 0.82),
    'VOLLIGHT_FARFOG_BOTTOM_HEIGHT': (-100,), 'VOLLIGHT_FARFOG_PLAYER_RELATIVE': (0,),
    'RAIN_PARTICLE_EMIT_RATE': (0,), 'RAIN_DEPTH_MAP_RADIUS': (100,), 'RAIN_EMIT_RADIUS': (30,),
    'RAIN_EMIT_HEIGHT': (50,), 'RAIN_EMIT_SPEED': (40,), 'RAIN_EMIT_SPEEDRANDOM': (10,),
    'RAIN_EMIT_SPREAD': (0.003,), 'RAIN_LIFE_SPAN': (3,),
}


@pytest.mark.parametrize('key', sorted(TALK_VALUES))
def test_talk_example_values_are_in_range(key):
    spec = PARAM_BY_KEY[key]
    for v in TALK_VALUES[key]:
        assert spec.minimum <= v <= spec.maximum


# ----------------------------------------------------------------------------- Curve

@pytest.mark.parametrize('hours, values, interpolation, match', [
    ((), (), 'LINEAR', 'at least one'),
    ((0, 6), (1,), 'LINEAR', 'as many values'),
    ((6, 3), (1, 2), 'LINEAR', 'increase'),
    ((3, 3), (1, 2), 'LINEAR', 'increase'),
    ((0, 24), (1, 2), 'LINEAR', r'outside \[0, 24\)'),
    ((-1,), (1,), 'LINEAR', r'outside \[0, 24\)'),
    ((0,), (math.nan,), 'LINEAR', 'not finite'),
    ((0,), (math.inf,), 'LINEAR', 'not finite'),
    ((0,), (1,), 'CUBIC', 'unknown interpolation'),
    ((0, 23.9999999999), (1, 2), 'LINEAR', 'cyclically'),
])
def test_curve_rejects_bad_input(hours, values, interpolation, match):
    with pytest.raises(ValueError, match=match):
        Curve(hours, values, interpolation)


def test_curve_normalises_to_float_tuples():
    c = Curve([0, 6], [1, 2])
    assert c.hours == (0.0, 6.0) and c.values == (1.0, 2.0) and c.interpolation == 'LINEAR'
    assert c == Curve((0.0, 6.0), (1.0, 2.0), 'LINEAR') and hash(c) == hash(Curve((0.0, 6.0), (1.0, 2.0)))
    assert c != Curve((0.0, 6.0), (1.0, 2.0), 'SMOOTH')


def test_constant_curve():
    c = Curve((7.0,), (0.25,), 'SMOOTH')
    assert all(c.evaluate(h) == 0.25 for h in (-30, 0, 6.9, 7, 12, 23.99, 1e6))


def test_step_holds_last_key_cyclically():
    c = Curve((6, 18), (1, 2), 'STEP')
    assert [c.evaluate(h) for h in (0, 5.999, 6, 12, 17.99, 18, 23.9, 24, 30)] == [2, 2, 1, 1, 1, 2, 2, 2, 1]


def test_linear_wraps_through_midnight():
    c = Curve((6, 18), (0, 1), 'LINEAR')
    assert c.evaluate(12) == 0.5
    assert c.evaluate(18) == 1 and c.evaluate(0) == 0.5 and c.evaluate(3) == 0.25 and c.evaluate(21) == 0.75
    assert c.evaluate(-6) == c.evaluate(18)


def test_smooth_is_pchip_like_on_example():
    c = Curve((0, 6, 12, 18), (0.0, 1.0, 1.0, 0.5), 'SMOOTH')
    # a flat pair of keys gives a flat segment, a local extremum a zero tangent
    assert all(c.evaluate(h) == 1.0 for h in (6, 7.5, 9, 11.9))
    assert all(0.0 <= c.evaluate(h) <= 1.0 for h in range(24))
    # zero tangents at both ends of 0 -> 6 make that segment a smoothstep
    assert c.evaluate(1.5) == pytest.approx(0.15625) and c.evaluate(3) == pytest.approx(0.5)
    # 1 -> 0.5 -> 0 is monotone, so the tangent at 18 is the PCHIP harmonic mean, not 0
    assert (c.evaluate(18.001) - c.evaluate(17.999)) / 0.002 == pytest.approx(-1 / 12, rel=1e-3)


def test_nonfinite_hour_rejected():
    with pytest.raises(ValueError, match='finite'):
        Curve((0, 12), (0, 1)).evaluate(math.nan)


@given(curves_for(PARAM_BY_KEY['VOLLIGHT_FARFOG_ZFAR']))
def test_curve_exact_at_keys(curve):
    for h, v in zip(curve.hours, curve.values):
        assert curve.evaluate(h) == v


@given(curves_for(PARAM_BY_KEY['SKY_HAZINESS']), st.integers(0, 24 * 64 - 1), st.integers(-3, 3))
def test_curve_is_cyclic(curve, i, k):
    h = i / 64.0                                      # dyadic, so h + 24 k is exact
    assert curve.evaluate(h) == curve.evaluate(h + 24.0 * k)


@given(curves_for(PARAM_BY_KEY['SKY_HAZINESS'], grid_hour_lists, ('LINEAR', 'SMOOTH')),
       st.floats(0.0, 24.0), st.integers(-2, 2))
def test_curve_cyclic_for_any_hour(curve, h, k):
    assert math.isclose(curve.evaluate(h), curve.evaluate(h + 24.0 * k), abs_tol=1e-9)


@given(curves_for(PARAM_BY_KEY['VOLLIGHT_FARFOG_ZFAR'], grid_hour_lists, ('LINEAR', 'SMOOTH')))
def test_curve_continuous_across_midnight_and_keys(curve):
    eps = 1e-9
    span = PARAM_BY_KEY['VOLLIGHT_FARFOG_ZFAR'].maximum
    for h in curve.hours + (0.0,):
        assert abs(curve.evaluate(h - eps) - curve.evaluate(h)) <= span * 1e-6
        assert abs(curve.evaluate(h + eps) - curve.evaluate(h)) <= span * 1e-6


@given(curves_for(PARAM_BY_KEY['SKY_HAZINESS'], grid_hour_lists, ('SMOOTH',)), st.data())
def test_smooth_never_overshoots_and_is_monotone_per_segment(curve, data):
    assume(len(curve.hours) > 1)
    n = len(curve.hours)
    i = data.draw(st.integers(0, n - 1))
    h0 = curve.hours[i]
    h1 = curve.hours[i + 1] if i + 1 < n else curve.hours[0] + 24.0
    v0, v1 = curve.values[i], curve.values[(i + 1) % n]
    samples = [curve.evaluate(h0 + (h1 - h0) * j / 64.0) for j in range(65)]
    assert all(min(v0, v1) <= s <= max(v0, v1) for s in samples)
    steps = [b - a for a, b in zip(samples, samples[1:])]
    tol = 1e-12
    assert all(d >= -tol for d in steps) or all(d <= tol for d in steps)


@given(curves_for(PARAM_BY_KEY['SKY_HAZINESS'], hour_lists, ('SMOOTH',)), st.floats(0.0, 24.0, exclude_max=True))
def test_smooth_stays_between_neighbouring_keys(curve, x):
    (_, a), (_, b) = cyclic_neighbours(curve, x)
    assert min(a, b) <= curve.evaluate(x) <= max(a, b)


@given(curves_for(PARAM_BY_KEY['SKY_HAZINESS'], grid_hour_lists, ('SMOOTH',)))
def test_smooth_is_c1(curve):
    e = 1e-6
    for h in curve.hours:
        left = (curve.evaluate(h) - curve.evaluate(h - e)) / e
        right = (curve.evaluate(h + e) - curve.evaluate(h)) / e
        assert abs(left - right) <= 1e-3 * (1.0 + abs(left) + abs(right))


@given(curves_for(PARAM_BY_KEY['SKY_HAZINESS'], hour_lists, ('LINEAR',)), st.floats(0.0, 24.0, exclude_max=True))
def test_linear_matches_reference(curve, x):
    (ha, a), (hb, b) = cyclic_neighbours(curve, x)
    if len(curve.hours) == 1:
        assert curve.evaluate(x) == a
        return
    span = (hb - ha) % 24.0 or 24.0
    t = ((x - ha) % 24.0) / span
    assert math.isclose(curve.evaluate(x), a + (b - a) * t, abs_tol=1e-9)


# ----------------------------------------------------------------------------- Weather

def test_weather_defaults_and_order():
    w = Weather('Empty', {})
    assert list(w.values(12)) == ALL_KEYS
    assert w.values(3) == {p.key: p.default for p in PARAMS}
    assert w.value('WETNESS', 5) == PARAM_BY_KEY['WETNESS'].default


def test_weather_is_hashable_and_compared_exactly():
    a = Weather('A', {'WETNESS': Curve((0, 12), (0.1, 0.5))}, 'x')
    b = Weather('A', {'WETNESS': Curve((0.0, 12.0), (0.1, 0.5), 'LINEAR')}, 'x')
    assert a == b and hash(a) == hash(b) and len({a, b}) == 1
    assert a != Weather('A', {'WETNESS': Curve((0, 12), (0.1, 0.5000000000000001))}, 'x')
    assert a != Weather('A', {'WETNESS': Curve((0, 12), (0.1, 0.5))}, 'y')
    with pytest.raises(TypeError):
        a.curves['PUDDLES'] = Curve((0,), (1,))


def test_weather_curves_in_params_order():
    w = Weather('A', {'WIND_SPEED': Curve((0,), (1,)), 'SKY_HAZINESS': Curve((0,), (0.5,))})
    assert list(w.curves) == ['SKY_HAZINESS', 'WIND_SPEED']


@pytest.mark.parametrize('name, curves, match', [
    ('A', {'SKY_HAZYNESS': Curve((0,), (0.5,))}, "did you mean 'SKY_HAZINESS'"),
    ('A', {'SKY_HAZINESS': Curve((0,), (1.5,))}, r'outside \[0.0, 1.0\]'),
    ('A', {'RAIN_PARTICLE_EMIT_RATE': Curve((0,), (2.5,))}, 'non-integer'),
    ('A', {'VOLLIGHT_FARFOG_PLAYER_RELATIVE': Curve((0,), (0.5,))}, 'expected 0 or 1'),
    ('A', {'WETNESS': 0.5}, 'expected a Curve'),
    ('', {}, 'must not be empty'),
    ('A\tB', {}, 'control character U\\+0009'),
])
def test_weather_rejects_bad_input(name, curves, match):
    with pytest.raises(ValueError, match=match):
        Weather(name, curves)


def test_angle_curve_takes_shorter_arc():
    w = Weather('A', {'WIND_DIRECTION': Curve((0, 12), (350, 10), 'LINEAR'),
                      'CLOUD_WIND_DIRECTION': Curve((0, 8, 16), (0, 120, 240), 'LINEAR')})
    assert w.value('WIND_DIRECTION', 6) == 0.0
    assert w.value('WIND_DIRECTION', 3) == 355.0 and w.value('WIND_DIRECTION', 9) == 5.0
    assert w.value('WIND_DIRECTION', 18) == 0.0                   # back through north, not south
    assert w.value('CLOUD_WIND_DIRECTION', 20) == 300.0           # keeps turning through midnight
    assert w.value('CLOUD_WIND_DIRECTION', 0) == 0.0


def test_int_rounds_and_bool_steps():
    w = Weather('A', {'RAIN_PARTICLE_EMIT_RATE': Curve((0, 12), (0, 1001), 'LINEAR'),
                      'VOLLIGHT_FARFOG_PLAYER_RELATIVE': Curve((6, 18), (1, 0), 'SMOOTH')})
    assert w.value('RAIN_PARTICLE_EMIT_RATE', 6) == 501.0        # 500.5 rounds half up
    assert w.value('RAIN_PARTICLE_EMIT_RATE', 3) == 250.0        # 250.25
    assert [w.value('VOLLIGHT_FARFOG_PLAYER_RELATIVE', h) for h in (5.9, 6, 17.9, 18)] == [0, 1, 1, 0]


@settings(max_examples=50, deadline=None)
@given(weathers(), st.floats(-100.0, 100.0))
def test_weather_values_in_range_and_agree_with_value(w, hour):
    values = w.values(hour)
    assert list(values) == ALL_KEYS
    for spec in PARAMS:
        v = values[spec.key]
        assert v == w.value(spec.key, hour)
        if spec.kind == 'ANGLE':
            assert 0.0 <= v < 360.0
        else:
            assert spec.minimum <= v <= spec.maximum
        if spec.kind in ('INT', 'BOOL'):
            assert v.is_integer()


@settings(max_examples=50, deadline=None)
@given(weathers())
def test_weather_exact_at_key_hours(w):
    for key, curve in w.curves.items():
        kind = PARAM_BY_KEY[key].kind
        for h, v in zip(curve.hours, curve.values):
            expected = v % 360.0 if kind == 'ANGLE' else v
            assert w.value(key, h) == expected


@settings(max_examples=50, deadline=None)
@given(weathers(keys=FLOAT_KEYS + ['WIND_DIRECTION'], max_curves=4))
def test_weather_continuous_across_midnight(w):
    for key, curve in w.curves.items():
        if curve.interpolation == 'STEP':
            continue
        span = PARAM_BY_KEY[key].maximum - PARAM_BY_KEY[key].minimum
        a, b = w.value(key, 24.0 - 1e-9), w.value(key, 0.0)
        if PARAM_BY_KEY[key].kind == 'ANGLE':
            a, b = 0.0, (a - b + 180.0) % 360.0 - 180.0
        assert abs(a - b) <= 1e-5 * span


# ----------------------------------------------------------------------------- blending

@settings(max_examples=50, deadline=None)
@given(value_dicts(), value_dicts())
def test_blend_endpoints_exact(a, b):
    assert blend_values(a, b, 0.0) == a
    assert blend_values(a, b, 1.0) == b
    assert blend_values(a, b, -3.0) == a and blend_values(a, b, 7.0) == b


@settings(max_examples=50, deadline=None)
@given(value_dicts(), value_dicts(), st.floats(0.0, 1.0))
def test_blend_in_range(a, b, t):
    out = blend_values(a, b, t)
    assert list(out) == ALL_KEYS
    for spec in PARAMS:
        v = out[spec.key]
        if spec.kind == 'ANGLE':
            assert 0.0 <= v < 360.0
        else:
            assert spec.minimum <= v <= spec.maximum
            if spec.kind == 'FLOAT':
                assert min(a[spec.key], b[spec.key]) <= v <= max(a[spec.key], b[spec.key])
        if spec.kind == 'BOOL':
            assert v == (b[spec.key] if t >= 0.5 else a[spec.key])


def test_blend_per_kind():
    a = Weather('A', {}).values(0)
    b = dict(a, SKY_HAZINESS=0.0, WIND_DIRECTION=10.0, RAIN_PARTICLE_EMIT_RATE=3.0,
             VOLLIGHT_FARFOG_PLAYER_RELATIVE=1.0)
    a.update(SKY_HAZINESS=1.0, WIND_DIRECTION=350.0, RAIN_PARTICLE_EMIT_RATE=0.0)
    half = blend_values(a, b, 0.5)
    assert half['SKY_HAZINESS'] == 0.5
    assert half['WIND_DIRECTION'] == 0.0
    assert blend_values(a, b, 0.25)['WIND_DIRECTION'] == 355.0
    assert blend_values(b, a, 0.75)['WIND_DIRECTION'] == 355.0
    assert half['RAIN_PARTICLE_EMIT_RATE'] == 2.0                # 1.5 rounds half up
    assert half['VOLLIGHT_FARFOG_PLAYER_RELATIVE'] == 1.0
    assert blend_values(a, b, 0.4999)['VOLLIGHT_FARFOG_PLAYER_RELATIVE'] == 0.0


def test_blend_needs_every_parameter():
    a = Weather('A', {}).values(0)
    b = dict(a)
    del b['WETNESS']
    with pytest.raises(ValueError, match="'WETNESS' is missing"):
        blend_values(a, b, 0.5)


# ----------------------------------------------------------------------------- tracks

def _const_weather(name, **values):
    return Weather(name, {k: Curve((0,), (v,)) for k, v in values.items()})


def reference_evaluate(track, frame, hour):
    """The specification's nested blend, computed from key 0 without shortcuts."""
    keys = track.keys
    if not keys:
        return {p.key: p.default for p in PARAMS}
    live = [k for k in keys if k.frame <= frame]
    if not live:
        return keys[0].weather.values(hour)
    state = live[0].weather.values(hour)
    for k in live[1:]:
        s = 1.0 if k.transition == 0 else min(max((frame - k.frame) / k.transition, 0.0), 1.0)
        state = blend_values(state, k.weather.values(hour), s * s * (3.0 - 2.0 * s))
    return state


@st.composite
def tracks(draw, min_transition=0.0, keys=ALL_KEYS):
    n = draw(st.integers(1, 4))
    frames = draw(st.lists(st.floats(-100.0, 100.0), min_size=n, max_size=n))
    transitions = draw(st.lists(st.one_of(st.just(min_transition), st.floats(min_transition, 60.0)),
                                min_size=n, max_size=n))
    ws = [draw(weathers(keys=keys, max_curves=5)) for _ in range(n)]
    return WeatherTrack([WeatherKey(f, w, t) for f, w, t in zip(frames, ws, transitions)])


def test_empty_track_gives_defaults():
    assert evaluate(WeatherTrack([]), 10, 12) == {p.key: p.default for p in PARAMS}


def test_track_sorts_keys_stably_and_validates():
    a, b, c = _const_weather('A'), _const_weather('B'), _const_weather('C')
    track = WeatherTrack([WeatherKey(10, a), WeatherKey(5, b), WeatherKey(10, c)])
    assert [k.weather.name for k in track.keys] == ['B', 'A', 'C']
    with pytest.raises(ValueError, match='>= 0'):
        WeatherKey(1, a, -1)
    with pytest.raises(ValueError, match='finite'):
        WeatherKey(math.nan, a)


def test_track_key_semantics():
    a = _const_weather('A', WETNESS=0.0, WIND_DIRECTION=350.0)
    b = _const_weather('B', WETNESS=1.0, WIND_DIRECTION=10.0)
    track = WeatherTrack([WeatherKey(10, a, 5), WeatherKey(20, b, 10)])
    at = lambda f: evaluate(track, f, 12.0)
    assert at(-50) == a.values(12) == at(10) == at(19.999)      # before and on the first key: its weather
    assert at(20) == a.values(12)                               # a transition starts at its key
    assert at(25)['WETNESS'] == 0.5 and at(25)['WIND_DIRECTION'] == 0.0
    assert at(22.5)['WETNESS'] == pytest.approx(0.15625)         # smoothstep(0.25)
    assert at(30) == b.values(12) == at(1000)                    # fully arrived: exact
    step = WeatherTrack([WeatherKey(10, a), WeatherKey(20, b)])
    assert evaluate(step, 19.999, 3) == a.values(3) and evaluate(step, 20, 3) == b.values(3)


def test_interrupted_transition_continues_from_the_current_state():
    a = _const_weather('A', WETNESS=0.0)
    b = _const_weather('B', WETNESS=1.0)
    c = _const_weather('C', WETNESS=0.0)
    two = WeatherTrack([WeatherKey(0, a), WeatherKey(10, b, 20)])
    three = WeatherTrack([WeatherKey(0, a), WeatherKey(10, b, 20), WeatherKey(20, c, 20)])
    # when c starts, b is half-way: the result must not jump to a or to b
    assert evaluate(three, 20, 0) == evaluate(two, 20, 0)
    assert evaluate(three, 20, 0)['WETNESS'] == 0.5
    assert evaluate(three, 20.001, 0)['WETNESS'] == pytest.approx(0.5, abs=1e-4)
    assert evaluate(three, 40, 0) == c.values(0)


@settings(max_examples=60, deadline=None)
@given(tracks(), st.floats(-150.0, 200.0), st.floats(0.0, 24.0))
def test_evaluate_matches_reference(track, frame, hour):
    assert evaluate(track, frame, hour) == reference_evaluate(track, frame, hour)


@settings(max_examples=60, deadline=None)
@given(tracks(), st.data(), st.floats(0.0, 24.0))
def test_evaluate_exact_at_key_frames_and_after_transitions(track, data, hour):
    k = data.draw(st.integers(0, len(track.keys) - 1))
    key = track.keys[k]
    later = [j for j in track.keys[k + 1:] if j.frame <= key.frame + key.transition]
    assume(not later)
    if k == 0 or key.transition == 0:
        assert evaluate(track, key.frame, hour) == key.weather.values(hour)
    after = key.frame + key.transition + data.draw(st.floats(0.0, 10.0))
    assume(all(j.frame > after for j in track.keys[k + 1:]))
    assert evaluate(track, after, hour) == key.weather.values(hour)


@settings(max_examples=80, deadline=None)
@given(tracks(min_transition=1.0, keys=FLOAT_KEYS), st.data(), st.floats(0.0, 24.0))
def test_evaluate_continuous_in_frame(track, data, hour):
    near = data.draw(st.sampled_from([k.frame for k in track.keys] +
                                     [k.frame + k.transition for k in track.keys]))
    f = near + data.draw(st.floats(-2.0, 2.0))
    df = 1e-3
    a, b = evaluate(track, f, hour), evaluate(track, f + df, hour)
    lipschitz = 1.5 * sum(1.0 / k.transition for k in track.keys[1:])   # smoothstep' <= 1.5
    for key in FLOAT_KEYS:
        spec = PARAM_BY_KEY[key]
        span = spec.maximum - spec.minimum
        assert abs(b[key] - a[key]) <= span * (lipschitz * df * (1 + 1e-9) + 1e-12)


@settings(max_examples=60, deadline=None)
@given(tracks(), st.floats(-150.0, 200.0), st.floats(-48.0, 48.0))
def test_evaluate_always_in_range(track, frame, hour):
    out = evaluate(track, frame, hour)
    assert list(out) == ALL_KEYS
    for spec in PARAMS:
        if spec.kind == 'ANGLE':
            assert 0.0 <= out[spec.key] < 360.0
        else:
            assert spec.minimum <= out[spec.key] <= spec.maximum


def test_evaluate_rejects_nonfinite():
    track = WeatherTrack([WeatherKey(0, _const_weather('A'))])
    with pytest.raises(ValueError):
        evaluate(track, math.nan, 12)
    with pytest.raises(ValueError):
        evaluate(track, 0, math.inf)


# ----------------------------------------------------------------------------- TimeOfDay

def tod(**kw):
    args = dict(latitude_deg=48.1, longitude_deg=11.6, year=2024, month=6, day=21)
    args.update(kw)
    return TimeOfDay(**args)


@pytest.mark.parametrize('kw, match', [
    (dict(latitude_deg=90.5), 'latitude'),
    (dict(latitude_deg=math.nan), 'finite'),
    (dict(longitude_deg=-181), 'longitude'),
    (dict(month=2, day=30), 'invalid date 2024-02-30'),
    (dict(month=13), 'invalid date'),
    (dict(year=2024.5), 'must be an int'),
    (dict(mode='LOOP'), 'unknown time-of-day mode'),
    (dict(fps=0), 'fps must be positive'),
    (dict(utc_offset_hours=15), 'UTC offset'),
    (dict(mode='KEYED'), 'at least one'),
    (dict(mode='KEYED', keys=((1, 6), (1, 7))), 'two time-of-day keys on frame'),
    (dict(keys=((1, math.inf),)), 'not finite'),
    (dict(keys=(1, 2)), 'pairs'),
])
def test_time_of_day_validation(kw, match):
    with pytest.raises(ValueError, match=match):
        tod(**kw)


def test_rate_clock():
    t = tod(start_hour=6.0, hours_per_second=0.5, fps=25.0, frame_start=1)
    assert t.hour_at(1) == 6.0 and t.hour_at(51) == 7.0 and t.hour_at(-49) == 5.0
    assert t.hour_at(1 + 25 * 40) == 26.0 and t.time_of_day_at(1 + 25 * 40) == 2.0
    assert tod(start_hour=13.25).hour_at(500) == 13.25            # rate 0: a fixed hour


@pytest.mark.parametrize('date, hour, expected', [
    ((2023, 12, 31), 25.5, datetime.datetime(2024, 1, 1, 1, 30, tzinfo=UTC)),     # year
    ((2024, 2, 28), 24.0, datetime.datetime(2024, 2, 29, 0, 0, tzinfo=UTC)),      # leap day
    ((2023, 2, 28), 24.0, datetime.datetime(2023, 3, 1, 0, 0, tzinfo=UTC)),
    ((2024, 3, 31), 48.0 + 23.0, datetime.datetime(2024, 4, 2, 23, 0, tzinfo=UTC)),
    ((2024, 1, 1), -1.0, datetime.datetime(2023, 12, 31, 23, 0, tzinfo=UTC)),     # backwards
])
def test_rate_clock_rolls_dates(date, hour, expected):
    y, m, d = date
    t = tod(year=y, month=m, day=d, start_hour=0.0, hours_per_second=1.0, fps=24.0, frame_start=1)
    frame = 1 + hour * 24.0
    assert t.utc_at(frame) == expected
    assert t.utc_at(frame).tzinfo is not None and t.utc_at(frame).utcoffset() == datetime.timedelta(0)


def test_utc_offset_and_dst_direction():
    tokyo = tod(year=2024, month=6, day=21, utc_offset_hours=9.0, start_hour=9.0)
    assert tokyo.utc_at(1) == datetime.datetime(2024, 6, 21, 0, 0, tzinfo=UTC)
    early = tod(year=2024, month=6, day=21, utc_offset_hours=9.0, start_hour=2.0)
    assert early.utc_at(1) == datetime.datetime(2024, 6, 20, 17, 0, tzinfo=UTC)
    new_york = tod(year=2024, month=7, day=4, utc_offset_hours=-5.0, dst=True, start_hour=12.0)
    assert new_york.utc_at(1) == datetime.datetime(2024, 7, 4, 16, 0, tzinfo=UTC)
    late = tod(year=2024, month=12, day=31, utc_offset_hours=-5.0, start_hour=22.0)
    assert late.utc_at(1) == datetime.datetime(2025, 1, 1, 3, 0, tzinfo=UTC)
    india = tod(utc_offset_hours=5.5, start_hour=12.0)
    assert india.utc_at(1) == datetime.datetime(2024, 6, 21, 6, 30, tzinfo=UTC)


@given(st.integers(1900, 2100), st.integers(1, 12), st.integers(1, 28),
       st.floats(-12.0, 14.0), st.booleans(), st.floats(0.0, 24.0, exclude_max=True),
       st.floats(-10.0, 10.0), st.floats(-5000.0, 5000.0))
def test_utc_at_agrees_with_local_calendar(y, m, d, offset, dst, start, rate, frame):
    t = TimeOfDay(0.0, 0.0, y, m, d, utc_offset_hours=offset, dst=dst, start_hour=start,
                  hours_per_second=rate, fps=24.0, frame_start=0.0)
    hour = t.hour_at(frame)
    local = t.utc_at(frame) + datetime.timedelta(hours=offset + (1 if dst else 0))
    days = math.floor(hour / 24.0)
    assert abs((local.replace(tzinfo=None) - datetime.datetime(y, m, d)) / datetime.timedelta(hours=1) - hour) < 1e-5
    expected_date = datetime.date(y, m, d) + datetime.timedelta(days=days)
    seconds_into_day = (hour - 24.0 * days) * 3600.0
    if 1e-3 < seconds_into_day < 86400.0 - 1e-3:        # away from midnight, where rounding may flip the date
        assert local.date() == expected_date
    assert 0.0 <= t.time_of_day_at(frame) < 24.0


def test_keyed_clock():
    t = tod(mode='KEYED', keys=((100, 20.0), (1, 6.0), (50, 12.0)))
    assert t.keys == ((1.0, 6.0), (50.0, 12.0), (100.0, 20.0))
    assert t.hour_at(-10) == 6.0 and t.hour_at(1) == 6.0
    assert t.hour_at(25.5) == 9.0 and t.hour_at(75) == 16.0
    assert t.hour_at(100) == 20.0 and t.hour_at(1e6) == 20.0
    night = tod(mode='KEYED', keys=((0, 22.0), (48, 26.0)))
    assert night.hour_at(24) == 24.0 and night.time_of_day_at(36) == 1.0
    assert night.utc_at(48) == datetime.datetime(2024, 6, 22, 2, 0, tzinfo=UTC)


def test_time_of_day_far_outside_calendar_is_a_value_error():
    t = tod(hours_per_second=1e6)
    with pytest.raises(ValueError, match='outside the calendar'):
        t.utc_at(1e12)
