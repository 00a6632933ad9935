"""Tests for core.sh: order-3 real spherical harmonics for the light probes.

Oracle: scipy is not installed in the project's .venv, so the basis is checked against an
independent construction written here: associated Legendre functions P_l^m(cos t) from the standard
three-term recurrence (P_m^m = (2m-1)!! sin^m t, P_{m+1}^m = (2m+1) cos t P_m^m,
(l-m) P_l^m = (2l-1) cos t P_{l-1}^m - (l+m-1) P_{l-2}^m, no Condon-Shortley phase), the factorial
normalisation K_lm and cos(m p) / sin(|m| p) of the spherical angles t = arccos z, p = atan2(y, x):
a different code path from core/sh.py's Cartesian closed forms.

Measured numbers (asserted with a margin below):
- clamped-cosine radiance lobe max(0, a . w): the order-2 SH irradiance vs the true lobe's
  irradiance (2/3)((pi - g) cos g + sin g) (brute-force quadrature agrees to < 1e-5): max error
  0.0164 = 0.78 % of the maximum 2 pi / 3, at n = a (SH gives pi (1/4 + 1/3 + 5/64) = 2.0781);
- a directional light (SH-projected delta, irradiance E0) vs the exact E0 max(0, n . s): max error
  0.09375 E0 (9.4 % of the maximum) at the horizon n . s = 0; +0.0625 E0 at n = s (1.0625 E0); the
  most negative value is -0.0396 E0 at n . s = -8/15;
- delta light radiance reconstruction minimum: -1.8/(4 pi) raw, -0.3/(4 pi) with Hann (width 3),
  -0.53/(4 pi) with Lanczos (width 3).
"""
import math

import numpy as np
import pytest

from core import sh

FOUR_PI = 4.0 * math.pi


# --------------------------------------------------------------------------- helpers

def random_directions(rng, shape):
    d = rng.normal(size=tuple(shape) + (3,))
    return d / np.linalg.norm(d, axis=-1, keepdims=True)


def random_rotation(rng, proper=True):
    q, r = np.linalg.qr(rng.normal(size=(3, 3)))
    q = q * np.sign(np.diag(r))
    if (np.linalg.det(q) < 0) == proper:
        q[:, 0] = -q[:, 0]
    return q


def rot_z(angle):
    c, s = math.cos(angle), math.sin(angle)
    return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])


def legendre_oracle_basis(directions, lmax=2):
    """Independent real SH (no Condon-Shortley phase) from the associated Legendre recurrence."""
    d = np.asarray(directions, dtype=float)
    d = d / np.linalg.norm(d, axis=-1, keepdims=True)
    theta = np.arccos(np.clip(d[..., 2], -1.0, 1.0))
    phi = np.arctan2(d[..., 1], d[..., 0])
    ct, st = np.cos(theta), np.sin(theta)
    P = {}
    for m in range(lmax + 1):
        double_fact = float(np.prod(np.arange(2 * m - 1, 0, -2))) if m > 0 else 1.0
        P[(m, m)] = double_fact * st ** m
        if m + 1 <= lmax:
            P[(m + 1, m)] = (2 * m + 1) * ct * P[(m, m)]
        for l in range(m + 2, lmax + 1):
            P[(l, m)] = ((2 * l - 1) * ct * P[(l - 1, m)] - (l + m - 1) * P[(l - 2, m)]) / (l - m)
    out = []
    for l in range(lmax + 1):
        for m in range(-l, l + 1):
            am = abs(m)
            K = math.sqrt((2 * l + 1) / FOUR_PI * math.factorial(l - am) / math.factorial(l + am))
            if m == 0:
                out.append(K * P[(l, 0)])
            elif m > 0:
                out.append(math.sqrt(2.0) * K * P[(l, am)] * np.cos(am * phi))
            else:
                out.append(math.sqrt(2.0) * K * P[(l, am)] * np.sin(am * phi))
    return np.stack(out, axis=-1)


def hemisphere_quadrature(n):
    """Quadrature of the upper hemisphere z >= 0: Gauss-Legendre on z in [0, 1] x 2n azimuths.

    Exact for polynomials of degree <= 2n - 1 restricted to z >= 0 (e.g. Y_i Y_j there)."""
    z, wz = np.polynomial.legendre.leggauss(n)
    z, wz = 0.5 * (z + 1.0), 0.5 * wz
    m = 2 * n
    phi = 2 * np.pi * (np.arange(m) + 0.5) / m
    s = np.sqrt(1 - z * z)
    d = np.stack([np.outer(s, np.cos(phi)), np.outer(s, np.sin(phi)), np.outer(z, np.ones(m))], -1)
    return d.reshape(-1, 3), np.outer(wz, np.full(m, 2 * np.pi / m)).ravel()


def clamped_cosine_pair(gamma):
    """Exact integral of max(0, a . w) max(0, n . w) dw for angle gamma between a and n."""
    return (2.0 / 3.0) * ((np.pi - gamma) * np.cos(gamma) + np.sin(gamma))


# --------------------------------------------------------------------------- basis

def test_constants_and_closed_forms():
    assert sh.SH9_C0 == pytest.approx(0.282095, abs=1e-6)
    assert sh.SH9_C1 == pytest.approx(0.488603, abs=1e-6)
    assert sh.SH9_C2 == pytest.approx(1.092548, abs=1e-6)
    assert sh.SH9_C3 == pytest.approx(0.315392, abs=1e-6)
    assert sh.SH9_C4 == pytest.approx(0.546274, abs=1e-6)
    x, y, z = 0.48, -0.6, 0.64                                       # a unit vector
    expected = [sh.SH9_C0, sh.SH9_C1 * y, sh.SH9_C1 * z, sh.SH9_C1 * x, sh.SH9_C2 * x * y,
                sh.SH9_C2 * y * z, sh.SH9_C3 * (3 * z * z - 1), sh.SH9_C2 * x * z, sh.SH9_C4 * (x * x - y * y)]
    np.testing.assert_allclose(sh.sh9_basis([x, y, z]), expected, rtol=0, atol=1e-15)
    # positive signs, no Condon-Shortley phase: +x gives +Y3, +y gives +Y1, xz > 0 gives +Y7
    assert sh.sh9_basis([1.0, 0, 0])[3] > 0 and sh.sh9_basis([0, 1.0, 0])[1] > 0
    assert sh.sh9_basis([1.0, 0, 1.0])[7] > 0 and sh.sh9_basis([0, 1.0, 1.0])[5] > 0


def test_basis_normalises_directions():
    rng = np.random.default_rng(1)
    d = random_directions(rng, (50,))
    scale = rng.uniform(0.01, 100.0, size=(50, 1))
    np.testing.assert_allclose(sh.sh9_basis(d * scale), sh.sh9_basis(d), rtol=0, atol=1e-14)


@pytest.mark.parametrize("n", [3, 4, 8])
def test_orthonormality_by_quadrature(n):
    d, w = sh.sh9_sphere_quadrature(n)
    Y = sh.sh9_basis(d)
    gram = Y.T @ (w[:, None] * Y)
    np.testing.assert_allclose(gram, np.eye(9), rtol=0, atol=1e-12)


def test_quadrature_exact_for_low_degree_polynomials():
    d, w = sh.sh9_sphere_quadrature(3)
    assert d.shape == (18, 3) and w.shape == (18,)
    np.testing.assert_allclose(np.linalg.norm(d, axis=-1), 1.0, atol=1e-15)
    x, y, z = d.T
    assert w.sum() == pytest.approx(FOUR_PI, rel=1e-14)
    assert np.sum(w * z ** 4) == pytest.approx(FOUR_PI / 5, rel=1e-13)
    assert np.sum(w * x ** 2 * y ** 2) == pytest.approx(FOUR_PI / 15, rel=1e-13)
    assert np.sum(w * x ** 4) == pytest.approx(FOUR_PI / 5, rel=1e-13)
    assert abs(np.sum(w * x ** 3 * z ** 2)) < 1e-14
    d2, w2 = sh.sh9_sphere_quadrature(3)
    np.testing.assert_array_equal(d, d2)                                # deterministic
    with pytest.raises(ValueError):
        sh.sh9_sphere_quadrature(2)


def test_basis_matches_independent_legendre_oracle():
    rng = np.random.default_rng(2)
    d = random_directions(rng, (2000,))
    d[:4] = [[0, 0, 1], [0, 0, -1], [1, 0, 0], [0, -1, 0]]              # poles and equator
    np.testing.assert_allclose(sh.sh9_basis(d), legendre_oracle_basis(d), rtol=0, atol=1e-12)


def test_oracle_is_itself_orthonormal():
    d, w = sh.sh9_sphere_quadrature(6)
    Y = legendre_oracle_basis(d)
    np.testing.assert_allclose(Y.T @ (w[:, None] * Y), np.eye(9), atol=1e-12)


# --------------------------------------------------------------------------- project / evaluate

def test_projection_recovers_known_coefficients():
    rng = np.random.default_rng(3)
    c = rng.normal(size=9)
    for n in (3, 5, 16):
        d, w = sh.sh9_sphere_quadrature(n)
        np.testing.assert_allclose(sh.sh9_project(d, sh.sh9_evaluate(c, d), w), c, atol=1e-12)
    cc = rng.normal(size=(9, 3))
    d, w = sh.sh9_sphere_quadrature(4)
    values = sh.sh9_evaluate(cc, d)
    assert values.shape == (d.shape[0], 3)
    got = sh.sh9_project(d, values, w)
    assert got.shape == (9, 3)
    np.testing.assert_allclose(got, cc, atol=1e-12)


def test_projection_discards_higher_bands():
    """A band-3 function (x^3 - 3 x y^2, l = 3) projects to zero; a constant to sqrt(4 pi) * value."""
    d, w = sh.sh9_sphere_quadrature(6)
    x, y, _ = d.T
    np.testing.assert_allclose(sh.sh9_project(d, x ** 3 - 3 * x * y ** 2, w), 0.0, atol=1e-13)
    np.testing.assert_allclose(sh.sh9_project(d, np.full(len(w), 2.5), w), sh.sh9_from_constant(2.5),
                               atol=1e-13)


def test_from_constant():
    c = sh.sh9_from_constant(2.0)
    assert c.shape == (9,) and c[0] == pytest.approx(2.0 * math.sqrt(FOUR_PI)) and not c[1:].any()
    rng = np.random.default_rng(4)
    np.testing.assert_allclose(sh.sh9_evaluate(c, random_directions(rng, (7,))), 2.0, rtol=1e-14)
    cc = sh.sh9_from_constant([1.0, 2.0, 3.0])
    assert cc.shape == (9, 3)
    np.testing.assert_allclose(sh.sh9_evaluate(cc, [0.3, 0.1, -0.9]), [1.0, 2.0, 3.0], rtol=1e-14)


def test_shapes():
    rng = np.random.default_rng(5)
    d = random_directions(rng, (4, 5)) * 3.0
    assert sh.sh9_basis(d).shape == (4, 5, 9)
    assert sh.sh9_basis([0, 0, 2.0]).shape == (9,)
    c, cc = rng.normal(size=9), rng.normal(size=(9, 3))
    assert sh.sh9_evaluate(c, d).shape == (4, 5)
    assert sh.sh9_evaluate(cc, d).shape == (4, 5, 3)
    assert sh.sh9_evaluate(c, [0, 0, 1.0]).shape == ()
    for ch in range(3):                                                  # channels are independent
        np.testing.assert_allclose(sh.sh9_evaluate(cc, d)[..., ch], sh.sh9_evaluate(cc[:, ch], d), atol=1e-14)
    assert sh.sh9_irradiance(c, d).shape == (4, 5)
    assert sh.sh9_irradiance(cc, d).shape == (4, 5, 3)
    R = random_rotation(rng)
    assert sh.sh9_rotate(c, R).shape == (9,) and sh.sh9_rotate(cc, R).shape == (9, 3)
    Rs = np.stack([random_rotation(rng) for _ in range(6)]).reshape(2, 3, 3, 3)
    Ms = sh.sh9_rotation_matrix(Rs)
    assert Ms.shape == (2, 3, 9, 9)
    np.testing.assert_allclose(Ms[1, 2], sh.sh9_rotation_matrix(Rs[1, 2]), atol=1e-15)
    assert sh.sh9_rotate(c, Rs).shape == (2, 3, 9) and sh.sh9_rotate(cc, Rs).shape == (2, 3, 9, 3)
    np.testing.assert_allclose(sh.sh9_rotate(cc, Rs)[0, 1], sh.sh9_rotate(cc, Rs[0, 1]), atol=1e-14)
    for f in (sh.sh9_irradiance_coeffs, sh.sh9_window):
        assert f(c).shape == (9,) and f(cc).shape == (9, 3)
    dp = random_directions(rng, (3, 4))                                  # project flattens sample axes
    np.testing.assert_allclose(sh.sh9_project(dp, np.ones((3, 4)), np.ones((3, 4))),
                               sh.sh9_project(dp.reshape(-1, 3), np.ones(12), np.ones(12)), atol=1e-14)
    T = np.broadcast_to(np.eye(9), (2, 5, 9, 9))
    assert sh.sh9_transfer_apply(T, c).shape == (2, 5, 9)
    assert sh.sh9_transfer_apply(T, cc).shape == (2, 5, 9, 3)
    with pytest.raises(ValueError):
        sh.sh9_evaluate(np.zeros(8), d)
    with pytest.raises(ValueError):
        sh.sh9_basis(np.zeros((4, 2)))
    with pytest.raises(ValueError):
        sh.sh9_project(dp, np.ones(5), np.ones((3, 4)))


# --------------------------------------------------------------------------- rotation

def test_rotation_commutes_with_evaluation():
    rng = np.random.default_rng(6)
    d = random_directions(rng, (500,))
    for proper in (True, True, True, False):                             # also a reflection
        R = random_rotation(rng, proper)
        c = rng.normal(size=9)
        lhs = sh.sh9_evaluate(sh.sh9_rotate(c, R), d)
        rhs = sh.sh9_evaluate(c, d @ R)                                   # rows of d @ R are R^T d
        np.testing.assert_allclose(lhs, rhs, rtol=0, atol=1e-10)
        cc = rng.normal(size=(9, 3))
        np.testing.assert_allclose(sh.sh9_evaluate(sh.sh9_rotate(cc, R), d), sh.sh9_evaluate(cc, d @ R),
                                   rtol=0, atol=1e-10)


def test_rotation_matrix_matches_quadrature_projection():
    """M_ij = integral Y_i(d) Y_j(R^T d) dw, by an exact (degree-5) quadrature: independent path."""
    rng = np.random.default_rng(7)
    d, w = sh.sh9_sphere_quadrature(3)
    R = random_rotation(rng)
    M_quad = sh.sh9_basis(d).T @ (w[:, None] * sh.sh9_basis(d @ R))
    np.testing.assert_allclose(sh.sh9_rotation_matrix(R), M_quad, atol=1e-13)


def test_rotation_composes_preserves_norm_and_identity():
    rng = np.random.default_rng(8)
    R1, R2 = random_rotation(rng), random_rotation(rng)
    M1, M2 = sh.sh9_rotation_matrix(R1), sh.sh9_rotation_matrix(R2)
    np.testing.assert_allclose(sh.sh9_rotation_matrix(R1 @ R2), M1 @ M2, atol=1e-13)
    np.testing.assert_allclose(M1.T @ M1, np.eye(9), atol=1e-13)          # orthogonal -> norm kept
    c = rng.normal(size=(9, 2))
    np.testing.assert_allclose(np.linalg.norm(sh.sh9_rotate(c, R1), axis=0), np.linalg.norm(c, axis=0),
                               rtol=1e-13)
    np.testing.assert_allclose(sh.sh9_rotation_matrix(np.eye(3)), np.eye(9), atol=0)
    np.testing.assert_allclose(sh.sh9_rotate(c, np.eye(3)), c, atol=0)
    np.testing.assert_allclose(sh.sh9_rotation_matrix(R1.T), M1.T, atol=1e-13)   # inverse
    # band structure: no mixing between bands
    mask = sh.SH9_BAND[:, None] != sh.SH9_BAND[None, :]
    assert np.all(M1[mask] == 0.0)


def test_rotation_90_about_z():
    M = sh.sh9_rotation_matrix(rot_z(math.pi / 2))
    e = np.eye(9)
    np.testing.assert_allclose(M @ e[3], e[1], atol=1e-15)               # x -> y
    np.testing.assert_allclose(M @ e[1], -e[3], atol=1e-15)              # y -> -x
    np.testing.assert_allclose(M @ e[2], e[2], atol=1e-15)               # z stays
    np.testing.assert_allclose(M @ e[6], e[6], atol=1e-15)               # zonal band 2 stays
    np.testing.assert_allclose(M @ e[8], -e[8], atol=1e-15)              # x^2 - y^2 -> y^2 - x^2
    np.testing.assert_allclose(M @ e[4], -e[4], atol=1e-15)              # xy -> (-x) y... = -xy
    np.testing.assert_allclose(M @ e[7], e[5], atol=1e-15)               # xz -> yz
    # a lobe pointing along +x, turned by R, points along R x = +y
    c = sh.sh9_project(*_lobe_samples(np.array([1.0, 0.0, 0.0])))
    c_rot = sh.sh9_rotate(c, rot_z(math.pi / 2))
    probe = random_directions(np.random.default_rng(9), (2000,))
    assert probe[np.argmax(sh.sh9_evaluate(c_rot, probe))] @ [0, 1, 0] > 0.97


def test_rotation_rejects_non_orthogonal():
    with pytest.raises(ValueError):
        sh.sh9_rotation_matrix(np.diag([2.0, 1.0, 1.0]))
    R32 = random_rotation(np.random.default_rng(10)).astype(np.float32)   # float32 world matrices pass
    sh.sh9_rotation_matrix(R32)


# --------------------------------------------------------------------------- irradiance

def _lobe_samples(a, n=64):
    d, w = sh.sh9_sphere_quadrature(n)
    return d, np.maximum(0.0, d @ a), w


def test_cosine_lobe_factors():
    A = sh.sh9_cosine_lobe()
    np.testing.assert_allclose(A, [math.pi] + [2 * math.pi / 3] * 3 + [math.pi / 4] * 5, rtol=1e-15)
    A[0] = 0.0
    assert sh.sh9_cosine_lobe()[0] == math.pi                           # a fresh array each call
    # Funk-Hecke: the projection of max(0, a . w) is A_l Y_lm(a)
    a = np.array([0.3, -0.5, 0.81])
    a /= np.linalg.norm(a)
    c = sh.sh9_project(*_lobe_samples(a, n=400))
    np.testing.assert_allclose(c, sh.sh9_cosine_lobe() * sh.sh9_basis(a), atol=2e-5)


def test_irradiance_of_constant_radiance_is_pi_L():
    rng = np.random.default_rng(11)
    n = random_directions(rng, (3, 100))
    np.testing.assert_allclose(sh.sh9_irradiance(sh.sh9_from_constant(1.7), n), math.pi * 1.7, rtol=1e-14)
    E = sh.sh9_irradiance(sh.sh9_from_constant([1.0, 0.5, 0.25]), n)
    np.testing.assert_allclose(E, np.broadcast_to(math.pi * np.array([1.0, 0.5, 0.25]), (3, 100, 3)), rtol=1e-14)


def test_irradiance_coeffs_evaluate_to_irradiance():
    rng = np.random.default_rng(12)
    c, n = rng.normal(size=(9, 2)), random_directions(rng, (40,))
    np.testing.assert_allclose(sh.sh9_evaluate(sh.sh9_irradiance_coeffs(c), n), sh.sh9_irradiance(c, n),
                               atol=1e-14)
    np.testing.assert_allclose(sh.sh9_irradiance_coeffs(c), sh.sh9_cosine_lobe()[:, None] * c, atol=0)


def test_irradiance_of_clamped_cosine_lobe():
    """L(w) = max(0, a . w): SH irradiance vs the true lobe's irradiance (order-2 truncation)."""
    a = np.array([0.2, 0.4, 0.8])
    a /= np.linalg.norm(a)
    c = sh.sh9_project(*_lobe_samples(a, n=400))
    # n = a: integral of max(0, cos)^2 = 2 pi / 3; SH keeps A_0^2 + 3 A_1^2 + 5 A_2^2 over 4 pi
    sh_peak = float(sh.sh9_irradiance(c, a))
    assert sh_peak == pytest.approx(math.pi * (0.25 + 1 / 3 + 5 / 64), abs=5e-5)
    assert abs(sh_peak - 2 * math.pi / 3) / (2 * math.pi / 3) < 0.01        # measured 0.78 %
    # general n: brute-force quadrature of the TRUE lobe (and its closed form)
    rng = np.random.default_rng(13)
    normals = np.concatenate([random_directions(rng, (60,)), a[None], -a[None]])
    dq, wq = sh.sh9_sphere_quadrature(400)
    true_lobe = np.maximum(0.0, dq @ a)
    brute = np.array([np.sum(wq * true_lobe * np.maximum(0.0, dq @ nn)) for nn in normals])
    gamma = np.arccos(np.clip(normals @ a, -1.0, 1.0))
    np.testing.assert_allclose(brute, clamped_cosine_pair(gamma), atol=2e-5)
    assert brute[-2] == pytest.approx(2 * math.pi / 3, abs=2e-5)
    err = np.abs(sh.sh9_irradiance(c, normals) - brute)
    assert err.max() < 0.03 * (2 * math.pi / 3)                         # the < 3 % bound
    assert err.max() < 0.009 * (2 * math.pi / 3)                        # measured 0.78 %
    # the dense profile over the angle: max error 0.0164 at gamma = 0
    g = np.linspace(0.0, np.pi, 721)
    prof = np.stack([np.sin(g), np.zeros_like(g), np.cos(g)], -1)
    c_z = sh.sh9_cosine_lobe() * sh.sh9_basis([0.0, 0.0, 1.0])          # exact projection (Funk-Hecke)
    e = np.abs(sh.sh9_irradiance(c_z, prof) - clamped_cosine_pair(g))
    assert e.max() == pytest.approx(2 * math.pi / 3 - math.pi * (0.25 + 1 / 3 + 5 / 64), abs=1e-12)
    assert np.argmax(e) == 0


def test_irradiance_of_projected_directional_light():
    """A delta light of irradiance E0 from s projects to E0 Y(s); compare to E0 max(0, n . s)."""
    rng = np.random.default_rng(14)
    s = random_directions(rng, ())
    E0 = 3.0
    c = E0 * sh.sh9_basis(s)
    normals = random_directions(rng, (20000,))
    normals[:3] = [s, -s, np.cross(s, [0.0, 0.0, 1.0]) / np.linalg.norm(np.cross(s, [0.0, 0.0, 1.0]))]
    E_sh = sh.sh9_irradiance(c, normals)
    t = normals @ s
    # closed form of the truncated series: E0 (1/4 + t/2 + 5 (3 t^2 - 1) / 32)
    np.testing.assert_allclose(E_sh, E0 * (0.25 + 0.5 * t + 5 * (3 * t * t - 1) / 32), atol=1e-12)
    err = E_sh - E0 * np.maximum(0.0, t)
    assert err[0] == pytest.approx(0.0625 * E0, abs=1e-12)              # n = s: 1.0625 E0
    assert err[2] == pytest.approx(0.09375 * E0, abs=1e-12)             # horizon: worst case
    assert np.abs(err).max() <= 0.09375 * E0 + 1e-12                    # 9.4 % of the maximum E0
    assert E_sh.min() == pytest.approx(-0.0396 * E0, abs=2e-4 * E0)     # the negative lobe


# --------------------------------------------------------------------------- transfer

def test_identity_transfer_leaves_sky():
    rng = np.random.default_rng(15)
    sky, skyc = rng.normal(size=9), rng.normal(size=(9, 3))
    np.testing.assert_array_equal(sh.sh9_transfer_apply(np.eye(9), sky), sky)
    np.testing.assert_array_equal(sh.sh9_transfer_apply(np.eye(9), skyc), skyc)
    T = np.broadcast_to(np.eye(9), (4, 9, 9))
    np.testing.assert_array_equal(sh.sh9_transfer_apply(T, skyc), np.broadcast_to(skyc, (4, 9, 3)))
    assert not sh.sh9_transfer_apply(np.zeros((9, 9)), sky).any()


def _ground_transfer():
    """T_ij = integral over z >= 0 of Y_i Y_j dw (ground plane blocks z < 0), exact hemisphere rule."""
    d, w = hemisphere_quadrature(4)
    Y = sh.sh9_basis(d)
    return Y.T @ (w[:, None] * Y)


def test_ground_plane_transfer_matches_masked_sky_projection():
    T = _ground_transfer()
    np.testing.assert_allclose(T, T.T, atol=1e-15)
    assert T[0, 0] == pytest.approx(0.5, abs=1e-14)                      # half the sphere
    assert np.trace(T) == pytest.approx(4.5, abs=1e-13)                  # sum_i Y_i^2 = 9 / (4 pi)
    assert T[0, 2] == pytest.approx(math.sqrt(3) / 4, abs=1e-14)         # c0 c1 integral z = c0 c1 pi
    d_hi, w_hi = hemisphere_quadrature(24)                               # a finer hemisphere rule
    np.testing.assert_allclose(sh.sh9_basis(d_hi).T @ (w_hi[:, None] * sh.sh9_basis(d_hi)), T, atol=1e-13)
    rng = np.random.default_rng(16)
    sky = rng.normal(size=(9, 3))
    out = sh.sh9_transfer_apply(T, sky)
    # direct projection of the masked sky function on the full-sphere quadrature (mask = z >= 0)
    # (the mask's jump at z = 0 makes that rule converge as 1/n^2: measured 1.2e-4 at n = 100,
    # 3.1e-5 at n = 200, 7.8e-6 at n = 400)
    errs = []
    for n in (100, 200):
        dq, wq = sh.sh9_sphere_quadrature(n)
        masked = sh.sh9_evaluate(sky, dq) * (dq[:, 2] >= 0.0)[:, None]
        errs.append(np.abs(out - sh.sh9_project(dq, masked, wq)).max())
    assert errs[1] < 5e-5 and errs[1] < errs[0] / 3
    # ... and, band-limited times a half-space, exactly on the hemisphere rule
    np.testing.assert_allclose(out, sh.sh9_project(d_hi, sh.sh9_evaluate(sky, d_hi), w_hi), atol=1e-13)


def test_ground_plane_transfer_gives_the_tilted_plane_sky_factor():
    """Constant sky L over a ground plane: E(n) = pi L (1 + n_z) / 2, exact at order 2 (H - 1/2 is odd)."""
    T = _ground_transfer()
    L = np.array([1.0, 0.8, 0.6])
    out = sh.sh9_transfer_apply(T, sh.sh9_from_constant(L))
    normals = random_directions(np.random.default_rng(17), (200,))
    E = sh.sh9_irradiance(out, normals)
    np.testing.assert_allclose(E, math.pi * L * (1 + normals[:, 2:3]) / 2, atol=1e-13)
    # the batched recipe from sh9_transfer_apply's docstring
    Ts = np.broadcast_to(T, (200, 9, 9))
    outs = sh.sh9_transfer_apply(Ts, sh.sh9_from_constant(1.0))
    E1 = np.einsum("pi,pi->p", sh.sh9_basis(normals) * sh.sh9_cosine_lobe(), outs)
    np.testing.assert_allclose(E1, math.pi * (1 + normals[:, 2]) / 2, atol=1e-13)


# --------------------------------------------------------------------------- windowing

@pytest.mark.parametrize("kind", ["hann", "lanczos"])
@pytest.mark.parametrize("width", [2.5, 3.0, 4.0, 8.0])
def test_window_factors(kind, width):
    f = sh.sh9_window_factors(kind, width)
    assert f.shape == (9,) and f[0] == 1.0
    per_band = f[[0, 1, 4]]
    assert np.all(np.diff(per_band) < 0) and np.all(per_band > 0)
    for l, first in ((1, 1), (2, 4)):
        np.testing.assert_array_equal(f[first:first + 2 * l + 1], f[first])
    l = np.array([0.0, 1.0, 2.0])
    expect = 0.5 * (1 + np.cos(np.pi * l / width)) if kind == "hann" else np.sinc(l / width)
    np.testing.assert_allclose(per_band, expect, rtol=1e-14)


def test_window_values_and_edge_cases():
    np.testing.assert_allclose(sh.sh9_window_factors("hann", 3.0)[[0, 1, 4]], [1.0, 0.75, 0.25], rtol=1e-14)
    np.testing.assert_allclose(sh.sh9_window_factors("lanczos", 3.0)[[0, 1, 4]],
                               [1.0, 3 * math.sqrt(3) / (2 * math.pi), 3 * math.sqrt(3) / (4 * math.pi)],
                               rtol=1e-14)
    np.testing.assert_allclose(sh.sh9_window_factors("hann", 2.0)[[0, 1, 4]], [1.0, 0.5, 0.0], atol=1e-16)
    np.testing.assert_array_equal(sh.sh9_window_factors("hann", 1.5)[4:], 0.0)    # l >= width cut off
    np.testing.assert_array_equal(sh.sh9_window_factors("none", 3.0), 1.0)
    with pytest.raises(ValueError):
        sh.sh9_window_factors("gauss", 3.0)
    with pytest.raises(ValueError):
        sh.sh9_window_factors("hann", 0.0)
    rng = np.random.default_rng(18)
    cc = rng.normal(size=(9, 3))
    np.testing.assert_allclose(sh.sh9_window(cc, "lanczos", 4.0),
                               sh.sh9_window_factors("lanczos", 4.0)[:, None] * cc, atol=0)


def test_window_reduces_negative_lobe_of_a_delta_light():
    s = np.array([0.0, 0.6, 0.8])
    c = sh.sh9_basis(s)                                                  # projected unit delta light
    probe, _ = sh.sh9_sphere_quadrature(300)
    raw = sh.sh9_evaluate(c, probe).min()
    assert raw == pytest.approx(-1.8 / FOUR_PI, rel=1e-3)                # min at cos = -0.2
    mins = {}
    for kind in ("hann", "lanczos"):
        mins[kind] = sh.sh9_evaluate(sh.sh9_window(c, kind, 3.0), probe).min()
        assert raw < mins[kind] <= 0.0
    assert mins["hann"] == pytest.approx(-0.3 / FOUR_PI, rel=1e-3)       # min at cos = -0.6
    assert mins["lanczos"] == pytest.approx(-0.5305 / FOUR_PI, rel=3e-3)
    # a wider window damps less; the peak keeps its direction
    assert sh.sh9_evaluate(sh.sh9_window(c, "hann", 6.0), probe).min() < mins["hann"]
    w = sh.sh9_window(c, "hann", 3.0)
    assert probe[np.argmax(sh.sh9_evaluate(w, probe))] @ s > 0.999
