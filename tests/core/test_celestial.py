"""Tests for core.celestial (Sun, Moon, Milky Way, equatorial frame) and core.stars (catalogue, faint
field, brightness and colour, the star map).

Oracles: core.astronomy (moon phase, bright limb, equatorial -> horizontal), PyEphem (test-only:
star positions of date, precession), closed forms (the limb-darkening law's integral, the
Lommel-Seeliger phase integral, geometric albedo), published numbers (magnitudes, star counts).
Disks are integrated on a fine gnomonic patch of directions, each pixel weighted by its solid angle.
"""
import datetime as dt
import math

import ephem
import numpy as np
import pytest

from core import astronomy as A
from core import celestial as C
from core import stars as S
from core import star_catalog, sunlight

UTC = dt.timezone.utc
SUN_Y = 127000.0 / 683.0       # the top-of-atmosphere Sun in Y units (127 klx)


def patch(center, half_angle_rad, n):
    """(dirs (n*n, 3), solid angles (n*n,), right, up) of a gnomonic n x n patch around ``center``."""
    c = np.asarray(center, float) / np.linalg.norm(center)
    up = np.array([0.0, 0.0, 1.0]) - c[2] * c
    if np.linalg.norm(up) < 1e-6:
        up = np.array([0.0, 1.0, 0.0]) - c[1] * c
    up /= np.linalg.norm(up)
    right = np.cross(c, up)
    t = math.tan(half_angle_rad)
    x = ((np.arange(n) + 0.5) / n * 2 - 1) * t
    xx, yy = np.meshgrid(x, x)
    d = c + xx.reshape(-1, 1) * right + yy.reshape(-1, 1) * up
    d /= np.linalg.norm(d, axis=1, keepdims=True)
    step = 2 * t / n
    omega = step * step / (1 + xx ** 2 + yy ** 2).reshape(-1) ** 1.5
    return d, omega, right, up


# ------------------------------------------------------------------------------------------
# the Sun
# ------------------------------------------------------------------------------------------

def test_limb_darkening_shape():
    mu = np.linspace(0.0, 1.0, 101)
    ld = C.sun_limb_darkening(mu)
    assert np.allclose(ld[-1], 1.0)
    assert np.all(np.diff(ld, axis=0) > 0)                 # brighter towards the centre, every channel
    r, g, b = ld[50].T                                      # mu = 0.5
    assert b < g < r                                        # darkening is stronger in the blue
    assert 0.66 < g < 0.76                                  # ~0.70 at 550 nm (Allen; Neckel & Labs ~0.71)
    assert 0.25 < ld[0, 1] < 0.40                           # extreme limb ~0.3 of the centre in green
    # the polynomial fits themselves, at 550 nm
    u, v = C.limb_darkening_coefficients(550.0)
    assert u == pytest.approx(0.914, abs=2e-3) and v == pytest.approx(-0.215, abs=2e-3)


def test_sun_disk_integrates_to_the_irradiance():
    a = C.SUN_ANGULAR_RADIUS_RAD
    e = np.array([0.9, 1.0, 1.1]) * SUN_Y
    lc = C.sun_disk_radiance_from_irradiance(e, a)
    s = C.world_direction(120.0, 35.0)
    dirs, omega, _, _ = patch(s, 1.2 * a, 700)
    got = (C.sun_disk(dirs, s, a, lc) * omega[:, None]).sum(0)
    np.testing.assert_allclose(got, e, rtol=3e-3)
    # without the rim, the closed form of the quadratic law: pi r^2 (1 - u/3 - v/2) per channel
    closed = math.pi * a * a * (1 - C.LIMB_DARKENING_U / 3 - C.LIMB_DARKENING_V / 2)
    np.testing.assert_allclose(C.sun_disk_irradiance(np.ones(3), a, 1e-9), closed, rtol=2e-4)


def test_sun_disk_rim_and_outside():
    a, w = C.SUN_ANGULAR_RADIUS_RAD, C.DISK_EDGE_WIDTH_RAD
    s = np.array([0.0, 0.0, 1.0])
    ang = np.array([0.0, a - w, a, a + 0.49 * w, a + 0.51 * w, 2 * a])
    dirs = np.stack([np.sin(ang), np.zeros_like(ang), np.cos(ang)], -1)
    out = C.sun_disk(dirs, s, a, np.ones(3))
    assert np.allclose(out[0], 1.0)
    assert np.all(out[1] > 0.1) and np.allclose(out[4:], 0.0)
    assert np.allclose(out[2], 0.5 * C.sun_limb_darkening(0.0)[0])     # half covered at the radius
    assert np.all(out[3] > 0)


def test_sun_is_400000_times_the_moon():
    """The talk: Sun luminance = Moon luminance * 400,000 (mean disk luminance, full Moon)."""
    a_s, a_m = C.SUN_ANGULAR_RADIUS_RAD, C.MOON_ANGULAR_RADIUS_RAD
    sun_mean = SUN_Y / (2 * math.pi * (1 - math.cos(a_s)))
    m = C.world_direction(0.0, 40.0)
    full = C.moon_disk(m[None], m, -m, a_m, SUN_Y)[0, 1]
    assert sun_mean / full == pytest.approx(400000, rel=0.1)


def test_angle_between_is_precise_at_small_angles():
    d = C.world_direction(10.0, 20.0)
    for theta in (1e-6, 1e-4, 4.6e-3):
        axis = np.cross(d, [0.0, 0.0, 1.0])
        axis /= np.linalg.norm(axis)
        v = d * math.cos(theta) + np.cross(axis, d) * math.sin(theta)
        assert C.angle_between(v[None], d)[0] == pytest.approx(theta, rel=1e-7)


# ------------------------------------------------------------------------------------------
# the Moon
# ------------------------------------------------------------------------------------------

PLACES_AND_TIMES = [
    (48.85, 2.35, "2024-01-14T18:00:00+00:00"),    # waxing crescent, evening
    (48.85, 2.35, "2024-01-18T20:00:00+00:00"),    # first quarter
    (-33.9, 151.2, "2024-03-20T10:00:00+00:00"),   # waxing gibbous
    (35.7, 139.7, "2024-03-31T20:00:00+00:00"),    # waning gibbous
    (64.1, -21.9, "2024-04-03T06:00:00+00:00"),    # last quarter
    (40.7, -74.0, "2024-06-02T09:00:00+00:00"),    # waning crescent, morning
]


def sky_dirs(lat, lon, when):
    saz, sel = A.sun_position(lat, lon, when, refraction=False)
    maz, mel = A.moon_position(lat, lon, when, refraction=False)
    return C.world_direction(saz, sel), C.world_direction(maz, mel)


@pytest.mark.parametrize("lat,lon,iso", PLACES_AND_TIMES)
def test_moon_phase_matches_astronomy(lat, lon, iso):
    when = dt.datetime.fromisoformat(iso)
    s, m = sky_dirs(lat, lon, when)
    k = A.moon_illuminated_fraction(when)
    assert C.moon_phase_fraction_of(m, s) == pytest.approx(k, abs=0.02)
    # and the rendered disk's lit area fraction (pixels with mu0 > 0 among those on the disk)
    a = C.MOON_ANGULAR_RADIUS_RAD
    dirs, omega, right, up = patch(m, 1.05 * a, 240)
    no_shine = C.moon_disk(dirs, m, s, a, SUN_Y, earthshine=0.0, edge_width_rad=1e-9)[:, 1]
    on = C.angle_between(dirs, m) < a
    lit = (no_shine > 0) & on
    assert lit.sum() / on.sum() == pytest.approx(k, abs=0.03)


@pytest.mark.parametrize("lat,lon,iso", PLACES_AND_TIMES)
def test_moon_bright_limb_faces_the_sun(lat, lon, iso):
    """The lit area's centroid, as the observer sees it (angle from up, counter-clockwise), is where
    core.astronomy puts the bright limb (Meeus ch. 48: chi - q)."""
    when = dt.datetime.fromisoformat(iso)
    s, m = sky_dirs(lat, lon, when)
    a = C.MOON_ANGULAR_RADIUS_RAD
    dirs, omega, right, up = patch(m, 1.05 * a, 200)
    rad = C.moon_disk(dirs, m, s, a, SUN_Y, earthshine=0.0)[:, 1]
    off = dirs - m
    cx = (rad * (off @ right)).sum() / rad.sum()
    cy = (rad * (off @ up)).sum() / rad.sum()
    angle = math.degrees(math.atan2(-cx, cy)) % 360.0           # from up towards the LEFT (counter-clockwise)
    want = A.moon_bright_limb_zenith_angle(lat, lon, when)
    assert abs((angle - want + 180.0) % 360.0 - 180.0) < 2.0
    # and literally: the side towards the Sun is the lit one
    towards_sun = (off @ (s - (s @ m) * m)) > 0
    assert rad[towards_sun].sum() > 1.2 * rad[~towards_sun].sum()


def test_lommel_seeliger_phase_integral_closed_form():
    """The closed form against a direct integration of mu0 / (mu0 + mu) over the disk."""
    a = C.MOON_ANGULAR_RADIUS_RAD
    m = np.array([0.0, 1.0, 0.0])
    dirs, omega, _, _ = patch(m, 1.02 * a, 400)
    ref = None
    for g_deg in (0.0, 40.0, 90.0, 130.0):
        g = math.radians(g_deg)
        s = np.array([math.sin(g), -math.cos(g), 0.0])       # cos g = -m.s
        rad = C.moon_disk(dirs, m, s, a, 1.0, earthshine=0.0, edge_width_rad=1e-9)[:, 0]
        flux = (rad * omega).sum() / float(C.moon_phase_correction(g))
        ref = flux if ref is None else ref
        assert flux / ref == pytest.approx(float(C.lommel_seeliger_phase_integral(g)), abs=4e-3)


@pytest.mark.parametrize("g_deg", [0.0, 30.0, 90.0, 140.0, 170.0])
def test_moon_disk_integrates_to_allens_phase_law(g_deg):
    a = C.MOON_ANGULAR_RADIUS_RAD
    m = C.world_direction(200.0, 30.0)
    axis = np.cross(m, [0.0, 0.0, 1.0])
    axis /= np.linalg.norm(axis)
    g = math.radians(g_deg)
    s = -m * math.cos(g) + np.cross(axis, m) * math.sin(g)    # -m rotated by g
    assert C.moon_phase_angle_of(m, s) == pytest.approx(g, abs=1e-9)
    dirs, omega, _, _ = patch(m, 1.05 * a, 500)
    e = np.array([1.0, 1.0, 1.0]) * SUN_Y
    got = (C.moon_disk(dirs, m, s, a, e, edge_width_rad=1e-6) * omega[:, None]).sum(0)
    want = C.moon_disk_irradiance(m, s, a, e)
    np.testing.assert_allclose(got, want, rtol=0.015 if g_deg <= 140.0 else 0.05)   # 170: a 3-pixel crescent
    if g_deg <= 90.0:   # the default anti-aliased rim: within its stated w / (2 r)
        rim = (C.moon_disk(dirs, m, s, a, e) * omega[:, None]).sum(0)
        np.testing.assert_allclose(rim, want, rtol=C.DISK_EDGE_WIDTH_RAD / (2 * a))
    if g_deg <= 140.0:
        allen = C.MOON_ALBEDO * a * a * SUN_Y * (C.moon_phase_law(g) + C.EARTHSHINE_FACTOR * 0.5 * (1 - math.cos(g)))
        assert got[1] == pytest.approx(allen, rel=0.015)
    if g_deg == 0.0:
        # geometric albedo p: the full Moon is p E r^2, ~ core.sunlight's 1/400,000 of the Sun
        assert got[1] / SUN_Y == pytest.approx(sunlight.FULL_MOON_TO_SUN, rel=0.03)


def test_earthshine_lights_the_dark_side_of_a_crescent():
    a = C.MOON_ANGULAR_RADIUS_RAD
    m = C.world_direction(250.0, 10.0)
    axis = np.cross(m, [0.0, 0.0, 1.0])
    axis /= np.linalg.norm(axis)
    g = math.radians(150.0)
    s = -m * math.cos(g) + np.cross(axis, m) * math.sin(g)
    dirs, _, _, _ = patch(m, 1.05 * a, 60)
    with_es = C.moon_disk(dirs, m, s, a, SUN_Y)[:, 1]
    without = C.moon_disk(dirs, m, s, a, SUN_Y, earthshine=0.0)[:, 1]
    on = C.angle_between(dirs, m) < 0.9 * a
    dark = on & (without == 0)
    assert dark.any() and np.all(with_es[dark] > 0)
    # earthshine is ~1e-4 of the lit limb's brightness
    assert 1e-5 < with_es[dark].max() / without.max() < 1e-2


# ------------------------------------------------------------------------------------------
# frames
# ------------------------------------------------------------------------------------------

def test_equatorial_frame_matches_equatorial_to_horizontal():
    rng = np.random.default_rng(3)
    for _ in range(40):
        lat = rng.uniform(-89, 89)
        lon = rng.uniform(-180, 180)
        when = dt.datetime(2000, 1, 1, tzinfo=UTC) + dt.timedelta(days=float(rng.uniform(0, 20000)))
        ra, dec = rng.uniform(0, 360), rng.uniform(-89, 89)
        az, el = A.equatorial_to_horizontal(ra, dec, lat, lon, when)
        frame = C.equatorial_frame(lat, A.local_sidereal_time_deg(lon, when))
        e = C.world_to_equatorial(C.world_direction(az, el)[None], frame)[0]
        sep = math.degrees(C.angle_between(e[None], C.equatorial_direction(ra, dec))[0])
        assert sep < 0.05 / 100        # exact up to rounding (the tolerance asked for is 0.05 deg)
        assert np.allclose(frame @ frame.T, np.eye(3), atol=1e-12) and np.linalg.det(frame) == pytest.approx(1)


def _ephem_star_altaz(name, lat, lon, when):
    o = ephem.Observer()
    o.lat, o.lon = math.radians(lat), math.radians(lon)
    o.elevation, o.pressure = 0.0, 0.0
    o.date = ephem.Date(when.replace(tzinfo=None))
    star = ephem.star(name)
    star.compute(o)
    return math.degrees(star.az), math.degrees(star.alt)


@pytest.mark.parametrize("name", ["Vega", "Sirius", "Polaris", "Acrux", "Betelgeuse"])
def test_catalogue_stars_land_where_pyephem_puts_them(name):
    """Catalogue J2000 position + equatorial_frame with precession vs PyEphem's apparent alt/az of date
    (it adds nutation, aberration and proper motion: < 0.01 deg together)."""
    lat, lon, when = 40.0, -105.0, dt.datetime(2025, 6, 1, 4, 0, tzinfo=UTC)
    row = next(r for r in star_catalog.STARS if r[0] == name)
    years = (A.julian_day(when) - A.J2000) / 365.25
    frame = C.equatorial_frame(lat, A.local_sidereal_time_deg(lon, when), precession_years=years)
    w = C.equatorial_direction(row[1], row[2]) @ frame          # world = M^T e
    az_e, el_e = _ephem_star_altaz(name, lat, lon, when)
    sep = math.degrees(C.angle_between(w[None], C.world_direction(az_e, el_e))[0])
    assert sep < 0.05
    frame0 = C.equatorial_frame(lat, A.local_sidereal_time_deg(lon, when))
    w0 = C.equatorial_direction(row[1], row[2]) @ frame0
    if abs(row[2]) < 80:
        assert math.degrees(C.angle_between(w0[None], w)[0]) > 0.1   # precession matters by 2025


def test_euler_xyz_rebuilds_the_frame():
    def rx(a):
        c, s = math.cos(a), math.sin(a)
        return np.array([[1, 0, 0], [0, c, -s], [0, s, c]])

    def ry(a):
        c, s = math.cos(a), math.sin(a)
        return np.array([[c, 0, s], [0, 1, 0], [-s, 0, c]])

    def rz(a):
        c, s = math.cos(a), math.sin(a)
        return np.array([[c, -s, 0], [s, c, 0], [0, 0, 1]])
    for lat, lst in ((52.0, 10.0), (-33.0, 250.0), (0.0, 90.0), (78.0, 359.0)):
        m = C.equatorial_frame(lat, lst)
        x, y, z = C.euler_xyz_from_matrix(m)
        np.testing.assert_allclose(rz(z) @ ry(y) @ rx(x), m, atol=1e-12)


def test_zenith_is_at_declination_latitude_and_ra_lst():
    frame = C.equatorial_frame(37.0, 123.0)
    e = C.world_to_equatorial([[0.0, 0.0, 1.0]], frame)[0]
    assert math.degrees(math.asin(e[2])) == pytest.approx(37.0)
    assert math.degrees(math.atan2(e[1], e[0])) % 360 == pytest.approx(123.0)
    north = C.world_to_equatorial([[0.0, math.cos(math.radians(37)), math.sin(math.radians(37))]], frame)[0]
    np.testing.assert_allclose(north, [0, 0, 1], atol=1e-12)       # the pole is north at elevation = latitude


# ------------------------------------------------------------------------------------------
# the Milky Way
# ------------------------------------------------------------------------------------------

def mag_per_arcsec2(radiance_y):
    lum = float(np.sum(radiance_y * S.REC709_LUMINANCE)) * 683.0      # cd/m^2
    sr_per_arcsec2 = math.radians(1 / 3600) ** 2
    return -2.5 * math.log10(lum * sr_per_arcsec2 / S.MAG0_ILLUMINANCE_LUX)


def test_galactic_frame():
    l, b = C.galactic_coordinates(C.equatorial_direction([192.85948, 266.40499], [27.12825, -28.93617]))
    assert math.degrees(b[0]) == pytest.approx(90.0, abs=1e-3)
    assert math.degrees(l[1]) == pytest.approx(0.0, abs=0.01) and math.degrees(b[1]) == pytest.approx(0.0, abs=0.01)


def test_milky_way_surface_brightness():
    def at(l_deg, b_deg):
        l, b = math.radians(l_deg), math.radians(b_deg)
        g = np.array([math.cos(b) * math.cos(l), math.cos(b) * math.sin(l), math.sin(b)])
        return C.milky_way((C.GALACTIC_FROM_EQUATORIAL.T @ g)[None])[0]
    pole, anti, inner, cloud = at(0, 90), at(180, 0), at(300, 0), at(2, -4)
    assert 23.8 < mag_per_arcsec2(pole) < 24.8
    assert 22.3 < mag_per_arcsec2(anti) < 23.3
    assert 21.0 < mag_per_arcsec2(inner) < 22.0
    assert 19.8 < mag_per_arcsec2(cloud) < 20.6                     # the Sagittarius star cloud
    assert np.sum(at(30, 1)) < np.sum(at(30, 6))                   # the Great Rift
    assert C.MILKY_WAY_RGB[0] > C.MILKY_WAY_RGB[2]                  # yellowish
    lum = float(np.sum(inner * S.REC709_LUMINANCE)) * 683.0
    assert 1.5e-4 < lum < 3.5e-4                                    # ~250 ucd/m^2 in the plane


# ------------------------------------------------------------------------------------------
# stars
# ------------------------------------------------------------------------------------------

def test_catalogue_is_deduplicated_and_plausible():
    names = [r[0] for r in star_catalog.STARS]
    assert len(names) == len(set(names)) > 100
    positions = {(r[1], r[2]) for r in star_catalog.STARS}
    assert len(positions) == len(names)
    sirius = next(r for r in star_catalog.STARS if r[0] == "Sirius")
    assert sirius[1] == pytest.approx(101.287, abs=0.01) and sirius[2] == pytest.approx(-16.716, abs=0.01)
    assert min(star_catalog.STARS, key=lambda r: r[3])[0] == "Sirius"


def test_star_illuminance_zero_point():
    # V = -26.74 (the Sun) -> the luminous solar constant; Vega ~2.5e-6 lux
    assert float(S.star_illuminance_lux(-26.74)) == pytest.approx(127000, rel=0.01)
    assert float(S.star_illuminance_lux(-12.73)) == pytest.approx(0.32, rel=0.02)
    assert float(S.star_irradiance_y(0.0)) * 683 == pytest.approx(2.54e-6)


def test_star_colours():
    assert float(S.bv_to_temperature(0.65)) == pytest.approx(5778, abs=30)    # the Sun (Ballesteros 2012)
    assert float(S.bv_to_temperature(0.0)) == pytest.approx(10125, abs=50)
    white = S.planck_rgb(6504.0)[0]
    np.testing.assert_allclose(white, 1.0, atol=0.06)                       # a 6504 K black body ~ D65
    hot, cool = S.bv_to_rgb(-0.2), S.bv_to_rgb(1.6)
    assert hot[2] > hot[0] and cool[0] > cool[2]
    for rgb in (hot, cool, white):
        assert float(rgb @ S.REC709_LUMINANCE) == pytest.approx(1.0)


def test_star_counts_follow_the_half_magnitude_law():
    allstars = S.all_stars()
    m = np.sort(allstars["vmag"])
    grid = np.arange(3.0, 6.51, 0.25)
    counts = np.searchsorted(m, grid)
    slope = np.polyfit(grid, np.log10(counts), 1)[0]
    assert slope == pytest.approx(0.5, abs=0.05)
    assert counts[-1] == pytest.approx(S.star_count_law(6.5), rel=0.02)     # ~8500 stars to V = 6.5
    assert np.searchsorted(m, 6.0) == pytest.approx(4800, rel=0.05)
    # concentrated towards the galactic plane
    f = S.procedural_stars()
    eq = C.equatorial_direction(f["ra_deg"], f["dec_deg"])
    _, b = C.galactic_coordinates(eq)
    bd = np.abs(np.degrees(b))
    low = np.sum(bd < 10) / (math.sin(math.radians(10)))
    high = np.sum(bd > 60) / (1 - math.sin(math.radians(60)))
    assert low / high > 1.6


def test_faint_field_is_deterministic_golden():
    """The faint field comes from numpy's frozen RandomState stream: these values must never change
    (a change re-rolls every faint star in every user's sky)."""
    f = S.procedural_stars()
    assert len(f["vmag"]) == 8425
    np.testing.assert_allclose([f["ra_deg"][0], f["dec_deg"][0], f["vmag"][0], f["bv"][0]],
                               GOLDEN_FIRST_STAR, rtol=0, atol=1e-9)


GOLDEN_FIRST_STAR = (145.5092341763702, -14.942538484305771, 5.6646341173221115, 0.260741673123844)


MAP_W, MAP_H = 512, 256


@pytest.fixture(scope="module")
def star_map():
    return S.star_map(MAP_W, MAP_H, include_milky_way=False)


@pytest.fixture(scope="module")
def catalog_map():
    return S.star_map(MAP_W, MAP_H, include_milky_way=False, stars=S.catalog_stars())


def test_star_map_conserves_every_stars_irradiance(star_map):
    omega = S.texel_solid_angles(MAP_W, MAP_H)
    total = (star_map.astype(float) * omega[:, None, None]).sum((0, 1))
    allstars = S.all_stars()
    want = (S.star_irradiance_y(allstars["vmag"])[:, None] * S.bv_to_rgb(allstars["bv"])).sum(0)
    np.testing.assert_allclose(total, want, rtol=1e-5)


def _flux_around(img, ra, dec, radius_texels=4):
    h, w = img.shape[:2]
    u, v = S.star_map_uv(C.equatorial_direction(ra, dec)[None])
    i, j = int(u[0] * w), int(v[0] * h)
    omega = S.texel_solid_angles(w, h)
    rows = np.arange(j - radius_texels, j + radius_texels + 1)
    cols = np.arange(i - radius_texels, i + radius_texels + 1) % w
    return float((img[np.ix_(rows, cols)].astype(float) * omega[rows][:, None, None]).sum((0, 1)) @ S.REC709_LUMINANCE)


def test_sirius_vega_ratio_and_placement(catalog_map):
    star_map = catalog_map
    cat = {r[0]: r for r in star_catalog.STARS}
    sirius, vega = cat["Sirius"], cat["Vega"]
    fs, fv = _flux_around(star_map, sirius[1], sirius[2]), _flux_around(star_map, vega[1], vega[2])
    assert fs / fv == pytest.approx(10 ** (0.4 * (vega[3] - sirius[3])), rel=0.02)   # ~3.9
    assert fv == pytest.approx(float(S.star_irradiance_y(vega[3])), rel=0.03)
    # the brightest texel of the whole map is Sirius', where star_map_uv says
    j, i = np.unravel_index(np.argmax(star_map.sum(-1)), star_map.shape[:2])
    u, v = S.star_map_uv(C.equatorial_direction(sirius[1], sirius[2])[None])
    assert abs((i + 0.5) / MAP_W - u[0]) <= 1.0 / MAP_W and abs((j + 0.5) / MAP_H - v[0]) <= 1.0 / MAP_H
    # RA increases to the LEFT (u = 0.5 - RA / 360), Dec upwards (row 0 at Dec -90)
    u1, v1 = S.star_map_uv(C.equatorial_direction([10.0, 20.0, 0.0], [0.0, 0.0, -89.0]))
    assert u1[0] > u1[1] and v1[2] < 0.01


def test_star_map_matches_the_analytic_star_radiance(star_map):
    sigma = S.STAR_SIGMA_TEXELS * math.pi / MAP_H
    cat = {r[0]: r for r in star_catalog.STARS}
    for name in ("Sirius", "Vega", "Polaris", "Canopus"):
        # bilinear sampling at the star itself: between half the analytic peak (star between 4 texel
        # centres, each exp(-0.5^2 / 0.36 ...) ~ 0.5 of it) and the peak
        d = C.equatorial_direction(cat[name][1], cat[name][2])[None]
        ratio = float(S.star_map_sample(star_map, d)[0] @ S.REC709_LUMINANCE) / \
            float(S.star_radiance(d, sigma)[0] @ S.REC709_LUMINANCE)
        assert 0.45 < ratio < 1.02, (name, ratio)
    # and texel by texel near Vega (the sampled texel centres themselves)
    h, w = star_map.shape[:2]
    u, v = S.star_map_uv(C.equatorial_direction(cat["Vega"][1], cat["Vega"][2])[None])
    i, j = int(u[0] * w), int(v[0] * h)
    jj, ii = np.meshgrid(np.arange(j - 2, j + 3), np.arange(i - 2, i + 3), indexing="ij")
    dirs = S.star_map_direction((ii + 0.5) / w, (jj + 0.5) / h).reshape(-1, 3)
    got = star_map[jj, ii].reshape(-1, 3).astype(float)
    want = S.star_radiance(dirs, sigma)
    np.testing.assert_allclose(got, want, rtol=0.02, atol=1e-3 * want.max())


def test_star_map_is_deterministic_and_includes_the_milky_way():
    a = S.star_map(128, 64)
    b = S.star_map(128, 64)
    assert a.dtype == np.float32 and a.shape == (64, 128, 3)
    assert np.array_equal(a, b)
    no_mw = S.star_map(128, 64, include_milky_way=False)
    assert np.all(a >= no_mw) and np.median(a - no_mw) > 0
    np.testing.assert_allclose(S.star_map(128, 64, scale=1e4), 1e4 * a, rtol=1e-6)


def test_star_map_sample_interpolates_and_wraps():
    img = np.zeros((4, 8, 3))
    img[2, 0] = 1.0
    img[2, 7] = 3.0
    # exactly between the last and the first column centres (u = 0): the mean of the two
    d = S.star_map_direction(0.0, 2.5 / 4)[None]
    np.testing.assert_allclose(S.star_map_sample(img, d)[0], 2.0)
    d = S.star_map_direction(0.5 / 8, 2.5 / 4)[None]
    np.testing.assert_allclose(S.star_map_sample(img, d)[0], 1.0)
