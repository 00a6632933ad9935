"""core.aerial: B-spline basis, mid-ground fit and the composite."""
import numpy as np

from core import aerial as A
from core import sky_lut as S


def test_bspline_basis_partition_of_unity_and_ends():
    s = np.linspace(0, 1, 101)
    B = A.bspline_basis(s)
    assert B.shape == (101, A.CONTROL_COUNT)
    assert np.allclose(B.sum(1), 1.0)
    assert (B >= -1e-12).all()
    assert np.isclose(B[0, 0], 1.0) and np.isclose(B[-1, -1], 1.0, atol=1e-9)
    # C2 smooth: second differences small everywhere
    assert np.abs(np.diff(B, 2, axis=0)).max() < 0.01


def test_fit_recovers_a_sky_of_the_model_form_and_composite_limits():
    g = 0.8
    horizon_r = np.tile(np.array([0.02, 0.04, 0.08]), (S.SUN_COUNT, 1))
    horizon_m = np.tile(np.array([0.01, 0.01, 0.01]), (S.SUN_COUNT, 1))
    true_r = np.stack([np.full((S.SUN_COUNT, 3), 0.004 * (k + 1)) for k in range(A.CONTROL_COUNT - 2)])
    true_m = np.stack([np.full((S.SUN_COUNT, 3), 0.001 * (k + 1)) for k in range(A.CONTROL_COUNT - 2)])

    def inscatter(sun_el, dirs, d):
        s = np.radians(sun_el)
        sun = np.array([0.0, np.cos(s), np.sin(s)])
        ins, _ = A.aerial_perspective(np.full(len(dirs), d), dirs, sun, g, true_r, true_m,
                                      horizon_r, horizon_m, np.zeros(3))
        return ins
    mid_r, mid_m, residual = A.fit_midground(inscatter, horizon_r, horizon_m, g, azimuth_count=12)
    # a zenith sun sees every horizontal direction at mu = 0: only the sum is determined there
    assert np.allclose(mid_r[:, :-1], true_r[:, :-1], atol=1e-7) and np.allclose(mid_m[:, :-1], true_m[:, :-1], atol=1e-7)
    assert residual.max() < 1e-5
    sun = np.array([0.0, 0.8, 0.6])
    dirs = np.array([[0.0, 1.0, 0.0], [1.0, 0.0, 0.0]])
    ext = np.array([1e-5, 2e-5, 4e-5])
    ins0, t0 = A.aerial_perspective(np.zeros(2), dirs, sun, g, mid_r, mid_m, horizon_r, horizon_m, ext)
    assert np.allclose(ins0, 0.0) and np.allclose(t0, 1.0)
    far, tfar = A.aerial_perspective(np.full(2, 1e9), dirs, sun, g, mid_r, mid_m, horizon_r, horizon_m, ext)
    mu = dirs @ sun
    horizon = horizon_r[0] * S.phase_rayleigh(mu)[:, None] + horizon_m[0] * S.phase_mie(mu, g)[:, None]
    assert np.allclose(far, horizon, rtol=1e-4) and np.allclose(tfar, 0.0)
    _, t = A.aerial_perspective(np.array([1000.0, 1000.0]), dirs, sun, g, mid_r, mid_m, horizon_r, horizon_m, ext)
    assert np.allclose(t, np.exp(-1000.0 * ext))
    tinted, _ = A.aerial_perspective(np.full(2, 30000.0), dirs, sun, g, mid_r, mid_m, horizon_r, horizon_m, ext,
                                     tint=(0.0, 0.0, 0.0))
    plain, _ = A.aerial_perspective(np.full(2, 30000.0), dirs, sun, g, mid_r, mid_m, horizon_r, horizon_m, ext)
    assert (tinted < plain).all() and (tinted > 0).all()     # the tint scales the mid-ground only


def test_air_volume_coefficients_split_the_extinction():
    """The box of air's coefficients: molecules (Rayleigh phase) + aerosol scattering + absorption
    = the tables' extinction; the molecules' share is the reference atmosphere's at the ground
    (blue-heavy: lambda^-4), and a hazier weather adds aerosols only."""
    from core import aerial, atmosphere
    ext = np.array([3.0e-5, 4.0e-5, 6.5e-5])
    r, s, a = aerial.air_volume_coefficients(ext)
    np.testing.assert_allclose(r + s + a, ext, rtol=1e-12)
    assert np.all(r > 0) and np.all(s > 0) and np.all(a >= 0) and np.all(a < 0.1 * (s + a))
    assert r[2] / r[0] > 3.0                                       # Rayleigh is blue
    sca = atmosphere.spectral_coefficients_per_km(atmosphere.AtmosphereParams())[1][0] / 1000.0
    assert sca.min() * 0.9 < r[1] < sca.max()                      # within the spectrum's range
    r2, s2, _ = aerial.air_volume_coefficients(2.0 * ext)
    np.testing.assert_allclose(r2, r, rtol=1e-12)
    assert np.all(s2 > 2.0 * s)
    zero = aerial.air_volume_coefficients(np.zeros(3))
    assert all(np.all(z == 0.0) for z in zero)
