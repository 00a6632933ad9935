"""Tests for core.ies: IES LM-63 profiles read, expanded and interpolated as Cycles' IES node does.

The Cycles behaviour asserted here is from blender/blender (see core/ies.py's docstring):
``intern/cycles/util/ies.cpp`` (parsing, the 4 pi / 177.83 factor, symmetry expansion),
``intern/cycles/kernel/util/ies.h`` (Catmull-Rom lookup, zero outside the ranges, wrap flags) and
``intern/cycles/kernel/svm/ies.h`` (v = acos(-z), h = atan2(x, y) + pi). Oracles are written
independently here: the Catmull-Rom formula by hand, smooth analytic profiles, mirrored directions.

Measured numbers (asserted with a margin): the default 64 x 32 table reproduces :func:`evaluate` of
the smooth test profile within 0.23 % of its maximum; Catmull-Rom on its 5 deg x 15 deg grid is
within 0.07 % of the analytic function for v > 5 deg and 0.38 % in the first cell (Cycles mirrors
across the nadir at the same H).
"""
import math

import numpy as np
import pytest

from core import ies

V5 = np.arange(0.0, 180.1, 5.0)
H15 = np.arange(0.0, 360.1, 15.0)


def smooth_candela(v_deg, h_deg):
    """A smooth, physically regular (pole-consistent) distribution in candela."""
    v, h = np.radians(v_deg), np.radians(h_deg)
    return 1000.0 * (1.0 + 0.5 * np.cos(v)) * (1.0 + 0.3 * np.sin(v) * np.cos(h))


def grid_profile(v_deg, h_deg, fn=smooth_candela, **kw):
    cd = fn(np.asarray(v_deg)[None, :], np.asarray(h_deg)[:, None])
    return ies.parse_ies(ies.write_ies(None, v_deg, h_deg, cd, **kw), "grid")


def direction(v_deg, h_deg):
    """Light-local unit vector with Cycles' angles: v = acos(-z), h = atan2(x, y) + pi."""
    v, a = np.radians(v_deg), np.radians(h_deg) - math.pi
    return np.stack(np.broadcast_arrays(np.sin(v) * np.sin(a), np.sin(v) * np.cos(a), -np.cos(v)),
                    axis=-1)


def random_directions(rng, n):
    d = rng.normal(size=(n, 3))
    return d / np.linalg.norm(d, axis=-1, keepdims=True)


def cubic(a, b, c, d, x):
    """Catmull-Rom through b (x = 0) and c (x = 1), tangents (c - a) / 2 and (d - b) / 2."""
    m0, m1 = 0.5 * (c - a), 0.5 * (d - b)
    return ((2 * x**3 - 3 * x**2 + 1) * b + (x**3 - 2 * x**2 + x) * m0
            + (-2 * x**3 + 3 * x**2) * c + (x**3 - x**2) * m1)


# --------------------------------------------------------------------------- round trip, parse

def test_write_parse_round_trip(tmp_path):
    rng = np.random.default_rng(3)
    v = np.array([0.0, 2.5, 10.0, 22.5, 45.0, 67.5, 90.0])
    h = np.array([0.0, 22.5, 45.0, 90.0, 135.0, 180.0, 270.0, 360.0])
    cd = rng.uniform(0.0, 5000.0, size=(h.size, v.size))
    path = tmp_path / "synthetic.ies"
    text = ies.write_ies(path, v, h, cd, lumens=1200, multiplier=0.5,
                         ballast_factor=0.9, ballast_lamp_factor=1.1, keywords={"LAMP": "LED"})
    assert path.read_text(encoding="latin-1") == text
    assert text.splitlines()[0] == "IESNA:LM-63-2002"
    assert max(len(line) for line in text.splitlines()) <= 256      # LM-63-2002 line limit
    p = ies.load_ies(path)
    assert p.name == "synthetic" and p.photometric_type == 1
    np.testing.assert_array_equal(p.vertical_deg, v)
    np.testing.assert_array_equal(p.horizontal_deg, h)              # full circle: unchanged
    np.testing.assert_allclose(p.candela, cd * 0.5 * 0.9 * 1.1, rtol=1e-15)
    assert p.keyword("LAMP") == "LED" and p.keyword("[manufac]") == "Firmament"
    assert p.keyword("VERSION") == "IESNA:LM-63-2002"
    # writing the parsed profile again gives the same profile
    p2 = ies.parse_ies(ies.write_ies(None, p.vertical_deg, p.horizontal_deg, p.candela))
    np.testing.assert_array_equal(p2.candela, p.candela)


def test_parse_tolerates_commas_crlf_and_numbers_split_across_lines():
    text = ("IESNA91\r\n[TEST] x\r\nTILT=NONE\r\n1,-1,1,3\r\n1 1 2 0 0 0 1 1 0\r\n"
            "0 45\r\n90 0 10 20 30\r\n")
    p = ies.parse_ies(text)
    np.testing.assert_array_equal(p.vertical_deg, [0, 45, 90])
    np.testing.assert_array_equal(p.horizontal_deg, [0, 360])
    np.testing.assert_array_equal(p.candela, [[10, 20, 30], [10, 20, 30]])
    assert p.keyword("VERSION") == "IESNA91"


def test_lm63_1986_file_without_version_line_and_more_keyword():
    text = ("[TEST] lab 1\n[MORE] continued\nTILT=NONE\n1 1000 1 2 1 1 1 0 0 0\n1 1 10\n"
            "0 90\n0\n100 0\n")
    p = ies.parse_ies(text)
    assert p.keyword("VERSION") == "LM-63-1986" and p.keyword("TEST") == "lab 1 continued"


def test_load_ies_latin1(tmp_path):
    body = ies.write_ies(None, [0, 90], [0], [[100, 50]]).replace("[MANUFAC] Firmament",
                                                                  "[MANUFAC] Soci\xe9t\xe9")
    path = tmp_path / "lamp.IES"
    path.write_bytes(body.encode("latin-1"))
    p = ies.load_ies(str(path))
    assert p.name == "lamp" and p.keyword("MANUFAC") == "Soci\xe9t\xe9"


# --------------------------------------------------------------------------- symmetry expansion

def _rows(p):
    return {float(h): row for h, row in zip(p.horizontal_deg, p.candela)}


def test_single_horizontal_angle_is_rotationally_symmetric():
    p = ies.parse_ies(ies.write_ies(None, [0, 30, 60, 90], [0], [[400, 300, 100, 0]]))
    np.testing.assert_array_equal(p.horizontal_deg, [0, 360])
    np.testing.assert_array_equal(p.candela, [[400, 300, 100, 0]] * 2)


def test_quadrant_0_90_is_mirrored_twice():
    h = [0, 30, 60, 90]
    cd = np.arange(12.0).reshape(4, 3) + 1
    p = ies.parse_ies(ies.write_ies(None, [0, 45, 90], h, cd))
    np.testing.assert_array_equal(p.horizontal_deg, np.arange(0, 361, 30))
    rows = _rows(p)
    for k, hk in enumerate(h):
        for mirrored in (hk, 180 - hk, 180 + hk, 360 - hk):
            np.testing.assert_array_equal(rows[float(mirrored)], cd[k])


def test_bilateral_0_180_is_mirrored():
    h = [0, 45, 90, 135, 180]
    cd = np.arange(15.0).reshape(5, 3)
    p = ies.parse_ies(ies.write_ies(None, [0, 45, 90], h, cd))
    np.testing.assert_array_equal(p.horizontal_deg, np.arange(0, 361, 45))
    rows = _rows(p)
    for k, hk in enumerate(h):
        np.testing.assert_array_equal(rows[float(360 - hk)], cd[k])


def test_bilateral_90_270_is_rotated_then_mirrored():
    h = [90, 135, 180, 225, 270]
    cd = np.arange(15.0).reshape(5, 3)
    p = ies.parse_ies(ies.write_ies(None, [0, 45, 90], h, cd))
    np.testing.assert_array_equal(p.horizontal_deg, np.arange(0, 361, 45))
    np.testing.assert_array_equal(p.candela[:5], cd)                 # 90 -> 0, ..., 270 -> 180


def test_full_circle_kept_and_missing_360_column_added():
    cd = np.arange(12.0).reshape(4, 3)
    full = ies.parse_ies(ies.write_ies(None, [0, 45, 90], [0, 90, 180, 360], cd))
    np.testing.assert_array_equal(full.horizontal_deg, [0, 90, 180, 360])
    np.testing.assert_array_equal(full.candela, cd)
    short = ies.parse_ies(ies.write_ies(None, [0, 45, 90], [0, 90, 180, 270], cd))
    np.testing.assert_array_equal(short.horizontal_deg, [0, 90, 180, 270, 360])
    np.testing.assert_array_equal(short.candela[-1], cd[0])
    # no discernible step: Cycles leaves the range open and the node is zero beyond it
    odd = ies.parse_ies(ies.write_ies(None, [0, 45, 90], [0, 100, 200, 250], cd))
    np.testing.assert_array_equal(odd.horizontal_deg, [0, 100, 200, 250])
    assert ies.evaluate(odd, direction(45.0, 300.0)) == 0.0
    assert ies.evaluate(odd, direction(45.0, 150.0)) > 0.0


def test_mirrored_profile_evaluates_symmetrically():
    """Quadrant data mirrored by Cycles: x -> -x mirrors H about 180, y -> -y about 90. (Away from
    the 0/360 seam: Cycles' cubic does not wrap there, so it is not exactly symmetric across it.)"""
    q = np.array([0.0, 15, 30, 45, 60, 75, 90])
    p = grid_profile(V5, q, fn=lambda v, h: 1000 + 400 * np.cos(np.radians(v)) * np.cos(np.radians(2 * h)))
    rng = np.random.default_rng(5)
    v = rng.uniform(0.0, 179.0, 500)
    h = rng.uniform(35.0, 145.0, 500)
    d = direction(v, h)
    e = ies.evaluate(p, d)
    np.testing.assert_allclose(ies.evaluate(p, d * [-1, 1, 1]), e, rtol=1e-5)
    np.testing.assert_allclose(ies.evaluate(p, d * [1, -1, 1]), e, rtol=1e-5)


def test_type_b_and_type_a_layouts_follow_cycles():
    cd = np.array([[1.0, 2, 3], [4, 5, 6], [7, 8, 9]])              # rows: file H 0, 45, 90
    b = ies.parse_ies(ies.write_ies(None, [0, 45, 90], [0, 45, 90], cd, photometric_type=2))
    # transposed, then both axes mirrored around 90 (util/ies.cpp process_type_b)
    np.testing.assert_array_equal(b.horizontal_deg, [0, 45, 90, 135, 180])
    np.testing.assert_array_equal(b.vertical_deg, [0, 45, 90, 135, 180])
    t = cd.T
    np.testing.assert_array_equal(b.candela[2], [t[0, 2], t[0, 1], t[0, 0], t[0, 1], t[0, 2]])
    np.testing.assert_array_equal(b.candela[:, 2], [t[2, 0], t[1, 0], t[0, 0], t[1, 0], t[2, 0]])
    a = ies.parse_ies(ies.write_ies(None, [0, 45, 90], [0, 45, 90], cd, photometric_type=3))
    np.testing.assert_array_equal(a.vertical_deg, [90, 135, 180])
    np.testing.assert_array_equal(a.horizontal_deg, [90, 135, 180, 225, 270])
    np.testing.assert_array_equal(a.candela, cd[[2, 1, 0, 1, 2]])


# --------------------------------------------------------------------------- normalisation, angles

def test_normalisation_is_cycles_candela_to_watt_not_the_peak():
    """util/ies.cpp: factor = multiplier * ballast * ballast-lamp * 0.0706650768394 (4 pi / 177.83);
    no division by the maximum candela."""
    assert ies.CYCLES_CANDELA_TO_WATT == pytest.approx(4.0 * math.pi / 177.83, rel=1e-9)
    cd = [[2500.0, 1800.0, 900.0, 100.0]]
    p = ies.parse_ies(ies.write_ies(None, [0, 30, 60, 90], [0], cd, multiplier=1.5,
                                    ballast_factor=0.8, ballast_lamp_factor=1.25))
    assert p.normalisation == 0.0706650768394
    straight_down = ies.evaluate(p, [0.0, 0.0, -1.0])
    assert straight_down == pytest.approx(2500.0 * 1.5 * 0.8 * 1.25 * 0.0706650768394, rel=1e-7)
    assert ies.evaluate(p, [0.0, 0.0, -1.0], strength=2.0) == pytest.approx(2 * straight_down)
    np.testing.assert_allclose(p.values, p.candela * 0.0706650768394)


def test_straight_down_is_vertical_zero_and_up_is_outside_a_downlight():
    p = ies.parse_ies(ies.write_ies(None, [0, 30, 60, 90], [0, 90, 180, 270, 360],
                                    [[700, 500, 200, 0], [710, 500, 200, 0], [720, 500, 200, 0],
                                     [730, 500, 200, 0], [700, 500, 200, 0]]))
    # -Z (down) -> v = acos(1) = 0; h = atan2(0, 0) + pi = 180 deg -> row 2
    assert ies.evaluate(p, [0.0, 0.0, -1.0]) == pytest.approx(720 * ies.CYCLES_CANDELA_TO_WATT)
    up = direction(np.array([90.0, 100.0, 179.0]), 45.0)
    np.testing.assert_array_equal(ies.evaluate(p, up), 0.0)           # v >= 90: outside 0-90
    assert ies.evaluate(p, [0.0, 0.0, 1.0]) == 0.0


def test_upper_hemisphere_file_90_180_is_zero_below():
    p = ies.parse_ies(ies.write_ies(None, [90, 135, 180], [0], [[50, 80, 100]]))
    np.testing.assert_array_equal(p.vertical_deg, [90, 135, 180])
    assert ies.evaluate(p, direction(45.0, 10.0)) == 0.0
    assert ies.evaluate(p, direction(135.0, 10.0)) == pytest.approx(80 * ies.CYCLES_CANDELA_TO_WATT)


def test_horizontal_angle_convention_atan2_x_y_plus_pi():
    """svm_node_ies: h = atan2f(x, y) + pi: H 90 = -X, 180 = +Y, 270 = +X, 0 = -Y."""
    rows = [10.0, 20.0, 30.0, 40.0, 10.0]
    p = ies.parse_ies(ies.write_ies(None, [0, 90, 180], [0, 90, 180, 270, 360],
                                    [[r, r, r] for r in rows]))
    k = ies.CYCLES_CANDELA_TO_WATT
    s = math.sqrt(0.5)
    assert ies.evaluate(p, [-s, 0, -s]) == pytest.approx(20 * k, rel=1e-5)
    assert ies.evaluate(p, [0, s, -s]) == pytest.approx(30 * k, rel=1e-5)
    assert ies.evaluate(p, [s, 0, -s]) == pytest.approx(40 * k, rel=1e-5)
    assert ies.evaluate(p, [-1e-6, -s, -s]) == pytest.approx(10 * k, rel=1e-4)
    # exactly -Y with x = +0: atan2f(+0, -y) + pi == 2 pi == h_high, and Cycles returns 0 there
    assert ies.evaluate(p, [0.0, -s, -s]) == 0.0


def test_rotationally_symmetric_profile_depends_only_on_theta():
    p = ies.parse_ies(ies.write_ies(None, V5, [0], [smooth_candela(V5, 0.0)]))
    rng = np.random.default_rng(11)
    v = rng.uniform(0.0, 179.9, 64)
    e = ies.evaluate(p, direction(v[:, None], rng.uniform(0.0, 360.0, (64, 16))))
    assert e.shape == (64, 16)
    np.testing.assert_allclose(e, e[:, :1].repeat(16, axis=1), rtol=1e-12)
    assert np.ptp(e[:, 0]) > 0.0


def test_evaluate_shapes_normalises_and_zero_vectors():
    p = grid_profile(V5, H15)
    rng = np.random.default_rng(2)
    d = rng.normal(size=(4, 5, 3))
    e = ies.evaluate(p, d)
    assert e.shape == (4, 5)
    np.testing.assert_allclose(ies.evaluate(p, 7.5 * d), e, rtol=1e-6)
    assert ies.evaluate(p, [0.0, 0.0, 0.0]) == 0.0
    with pytest.raises(ValueError):
        ies.evaluate(p, np.zeros((3, 2)))


# --------------------------------------------------------------------------- interpolation

def test_vertical_catmull_rom_reproduces_a_quadratic():
    """Uniform Catmull-Rom is exact for quadratics in interior cells (Keys 1981, a = -1/2)."""
    f = lambda v: 100.0 + 3.0 * v + 0.05 * v * v
    p = ies.parse_ies(ies.write_ies(None, V5, [0], [f(V5)]))
    v = np.linspace(5.0, 174.9, 200)
    e = ies.evaluate(p, direction(v, 33.0)) / p.normalisation
    np.testing.assert_allclose(e, f(v), rtol=2e-6)


def test_interpolation_matches_a_smooth_function():
    p = grid_profile(V5, H15)
    rng = np.random.default_rng(7)
    v = rng.uniform(0.0, 179.5, 4000)
    h = rng.uniform(0.0, 360.0, 4000)
    e = ies.evaluate(p, direction(v, h)) / p.normalisation
    err = np.abs(e - smooth_candela(v, h)) / smooth_candela(0.0, 0.0)
    assert err[v > 5.0].max() < 1e-3
    # the first cell mirrors across the nadir at the same H (a = I[1]), which ignores the
    # sin(v) cos(h) term's sign change through the pole: 0.38 % there
    assert err.max() < 6e-3


def test_cycles_does_not_wrap_the_cubic_at_the_seam():
    """kernel_ies_interp: wrap_h = h_high > M_2PI_F - 1e-7f is false in float32 for a 360 deg end,
    so the first cell uses a = b; wrap_vlow (v_low = 0) mirrors across the nadir."""
    h = np.arange(0.0, 361.0, 30.0)
    rows = np.array([100.0, 140, 90, 60, 80, 120, 150, 110, 70, 50, 65, 95, 100])
    p = ies.parse_ies(ies.write_ies(None, [0, 45, 90, 135, 180], h, np.repeat(rows[:, None], 5, 1)))
    assert ies.cycles_wrap_flags(p) == (False, True, False)
    x = 0.5
    got = ies.evaluate(p, direction(45.0, 15.0)) / p.normalisation
    assert got == pytest.approx(cubic(rows[0], rows[0], rows[1], rows[2], x), rel=1e-5)
    assert got != pytest.approx(cubic(rows[11], rows[0], rows[1], rows[2], x), rel=1e-3)
    # last cell: d falls back to b (row 330), not c
    got = ies.evaluate(p, direction(45.0, 345.0)) / p.normalisation
    assert got == pytest.approx(cubic(rows[10], rows[11], rows[12], rows[11], x), rel=1e-5)
    # interior cell: ordinary Catmull-Rom
    got = ies.evaluate(p, direction(45.0, 105.0)) / p.normalisation
    assert got == pytest.approx(cubic(rows[2], rows[3], rows[4], rows[5], x), rel=1e-5)
    # first vertical cell: a = I[1] (mirrored across the nadir)
    vals = np.array([[500.0, 400, 200, 100, 50]] * 2)
    q = ies.parse_ies(ies.write_ies(None, [0, 10, 20, 30, 40], [0], vals[:1]))
    got = ies.evaluate(q, direction(5.0, 0.0)) / q.normalisation
    assert got == pytest.approx(cubic(400, 500, 400, 200, 0.5), rel=1e-5)


def test_cubic_overshoot_is_clamped_at_zero():
    p = ies.parse_ies(ies.write_ies(None, [0, 10, 20, 30, 40, 50], [0],
                                    [[0, 0, 0, 1000, 0, 0]]))
    e = ies.evaluate(p, direction(np.linspace(10, 20, 50), 0.0))
    assert e.min() == 0.0


# --------------------------------------------------------------------------- table

def test_table_layout_and_texel_centres():
    p = grid_profile(V5, H15)
    tab = ies.to_table(p, n_theta=16, n_phi=8)
    assert tab.shape == (8, 16) and tab.dtype == np.float32
    i, j = 3, 5
    theta, phi = 180.0 * j / 15, 360.0 * i / 8
    d = direction(theta, phi)
    assert tab[i, j] == pytest.approx(ies.evaluate(p, d), rel=1e-5)
    u, v = ies.table_uv(d, 16, 8)
    assert u == pytest.approx((j + 0.5) / 16) and v == pytest.approx((i + 0.5) / 8)
    assert ies.sample_table(tab, d) == pytest.approx(tab[i, j], rel=1e-6)
    # zenith column of a 0-180 file holds the limit, not Cycles' exact-endpoint zero
    assert tab[0, -1] == pytest.approx(smooth_candela(180.0, 0.0) * p.normalisation, rel=1e-5)


def test_sample_table_matches_evaluate_within_two_percent():
    p = grid_profile(V5, H15)
    tab = ies.to_table(p)
    assert tab.shape == (32, 64)
    d = random_directions(np.random.default_rng(1), 20000)
    e = ies.evaluate(p, d)
    s = ies.sample_table(tab, d)
    assert np.abs(s - e).max() < 0.02 * e.max()


def test_sample_table_wraps_phi_and_zeroes_outside_a_downlight():
    p = grid_profile(np.arange(0.0, 90.1, 5.0), H15)
    tab = ies.to_table(p)
    # across the phi seam (h = 0 / 360) the lookup is continuous (REPEAT), and between rows
    a = ies.sample_table(tab, direction(40.0, 359.9))
    b = ies.sample_table(tab, direction(40.0, 0.1))
    assert a == pytest.approx(b, rel=2e-3)
    up = direction(np.linspace(100.0, 180.0, 30), 77.0)
    np.testing.assert_array_equal(ies.sample_table(tab, up), 0.0)
    assert ies.sample_table(tab, [0.0, 0.0, 0.0]) == 0.0


# --------------------------------------------------------------------------- malformed input

GOOD = ies.write_ies(None, [0, 45, 90], [0, 90], [[10, 20, 30], [40, 50, 60]])


def test_good_file_parses():
    assert ies.parse_ies(GOOD).candela.shape == (5, 3)


@pytest.mark.parametrize("mutate, fragments", [
    (lambda t: t.replace("TILT=NONE", "NOTILT"), ["no 'TILT=' line"]),
    (lambda t: t.replace("TILT=NONE", "TILT=INCLUDE"), ["TILT=INCLUDE", "not supported", "ignore_tilt"]),
    (lambda t: t.replace("TILT=NONE", "TILT=lamp.tlt"), ["TILT=lamp.tlt"]),
    (lambda t: t.rsplit("\n", 2)[0] + "\n", ["too few numbers", "need 24", "has 21", "3 missing"]),
    (lambda t: t.replace("40 50 60", "40 abc 60"), ["line 13", "candela value (horizontal 2, vertical 2)",
                                                    "'abc' is not a number"]),
    (lambda t: t.replace("\n0 45 90\n", "\n0 90 45\n"), ["line 10", "vertical angle 3",
                                                         "strictly ascending"]),
    (lambda t: t.replace("\n0 90\n", "\n90 0\n"), ["horizontal angle 2", "strictly ascending"]),
    (lambda t: t.replace("1 -1 1 3 2 1 2", "1 -1 1 3 2 4 2"), ["line 8", "photometric type: 4",
                                                               "not supported"]),
    (lambda t: t.replace("1 -1 1 3 2 1 2", "1 -1 1 3.5 2 1 2"), ["number of vertical angles",
                                                                 "not an integer"]),
    (lambda t: t.replace("1 -1 1 3 2 1 2", "1 -1 1 0 2 1 2"), ["number of vertical angles",
                                                               "less than 1"]),
    (lambda t: t.replace("10 20 30", "10 nan 30"), ["not a finite number"]),
    (lambda t: t.split("TILT=NONE")[0] + "TILT=NONE\n1 -1 1", ["before number of vertical angles"]),
    (lambda t: "", ["no 'TILT=' line"]),
])
def test_malformed_files_raise_useful_errors(mutate, fragments):
    with pytest.raises(ies.IESError) as exc:
        ies.parse_ies(mutate(GOOD), "bad")
    msg = str(exc.value)
    assert "IES file 'bad'" in msg
    for frag in fragments:
        assert frag in msg, msg
    assert isinstance(exc.value, ValueError)


def test_tilt_include_is_skipped_when_ignoring_tilt_like_cycles():
    tilted = GOOD.replace("TILT=NONE", "TILT=INCLUDE\n1\n3\n0 45 90\n1.0 0.9 0.8")
    p = ies.parse_ies(tilted, ignore_tilt=True)
    np.testing.assert_array_equal(p.candela, ies.parse_ies(GOOD).candela)
    p = ies.parse_ies(GOOD.replace("TILT=NONE", "TILT=lamp.tlt"), ignore_tilt=True)
    np.testing.assert_array_equal(p.candela, ies.parse_ies(GOOD).candela)
    with pytest.raises(ies.IESError, match="TILT angle 3"):
        ies.parse_ies(GOOD.split("TILT=NONE")[0] + "TILT=INCLUDE\n1 3 0 45", ignore_tilt=True)


def test_write_ies_rejects_bad_input():
    with pytest.raises(ValueError, match="shape"):
        ies.write_ies(None, [0, 90], [0], [[1, 2, 3]])
    with pytest.raises(ValueError, match="ascending"):
        ies.write_ies(None, [90, 0], [0], [[1, 2]])
    with pytest.raises(ies.IESError, match="shape"):
        ies.IESProfile(np.array([0.0, 90.0]), np.array([0.0, 360.0]), np.zeros((3, 2)))
