"""core.brdf (the engine's BRDF, numpy twin of brdf_lib.glsl) and core.lights: the properties a
microfacet BRDF must have, checked by numerical integration, and the lamp conventions."""
import math

import numpy as np
import pytest

from core import brdf, lights


def hemisphere(n_theta=256, n_phi=128):
    """Midpoint quadrature of the upper hemisphere (z up): directions (N, 3), solid angles (N,)."""
    t = (np.arange(n_theta) + 0.5) / n_theta * (math.pi / 2)
    p = (np.arange(n_phi) + 0.5) / n_phi * 2 * math.pi
    tt, pp = np.meshgrid(t, p, indexing="ij")
    d = np.stack([np.sin(tt) * np.cos(pp), np.sin(tt) * np.sin(pp), np.cos(tt)], -1).reshape(-1, 3)
    w = (np.sin(tt) * (math.pi / 2 / n_theta) * (2 * math.pi / n_phi)).ravel()
    return d, w


@pytest.mark.parametrize("roughness", [0.1, 0.3, 0.6, 1.0])
def test_ggx_distribution_is_normalised(roughness):
    """The projected microfacet area is 1: 2 pi int_0^1 D(mu) mu dmu (midpoint rule, fine in mu)."""
    mu = (np.arange(400000) + 0.5) / 400000
    alpha = brdf.alpha_of(roughness)
    assert abs(2 * math.pi * np.mean(brdf.d_ggx(mu, alpha) * mu) - 1.0) < 1e-3


def ggx_albedo(roughness, n_v, base_color, metallic, n=256):
    """Directional albedo int f(l, v) n.l dl, integrated over GGX-distributed half vectors on a
    regular grid of the inverse CDF (exact for the D lobe however sharp): with
    dl = 4 (v.h) dh and pdf(h) = D(h) n.h, albedo = E[f n.l 4 (v.h) / (D n.h)]."""
    alpha = brdf.alpha_of(roughness)
    u = (np.arange(n) + 0.5) / n
    uu, ww = np.meshgrid(u, u, indexing="ij")
    th = np.arctan(alpha * np.sqrt(uu / (1 - uu)))
    ph = 2 * math.pi * ww
    h = np.stack([np.sin(th) * np.cos(ph), np.sin(th) * np.sin(ph), np.cos(th)], -1).reshape(-1, 3)
    v = np.array([math.sqrt(1 - n_v ** 2), 0.0, n_v])
    v_h = h @ v
    l = 2 * v_h[:, None] * h - v
    ok = (l[:, 2] > 0) & (v_h > 0)
    nrm = np.array([0.0, 0.0, 1.0])
    f = brdf.brdf(nrm, v, l[ok], base_color=base_color, metallic=metallic, roughness=roughness)
    weight = l[ok, 2] * 4 * v_h[ok] / (brdf.d_ggx(h[ok, 2], alpha) * h[ok, 2])
    return np.sum(f[:, 0] * weight) / len(h)


def test_brdf_is_reciprocal_but_for_the_layered_diffuse():
    """The specular lobe is reciprocal, f(v, l) = f(l, v); the dielectric's diffuse loses the coat's
    albedo at n.v only (as Cycles' Principled v2 layers it), so the whole BRDF's asymmetry is exactly
    base (1 - metallic) / pi (E_spec(n.l) - E_spec(n.v))."""
    rng = np.random.default_rng(0)
    n = np.array([0.0, 0.0, 1.0])
    for _ in range(50):
        v, l = (x / np.linalg.norm(x) for x in np.abs(rng.normal(size=(2, 3))))
        kw = dict(base_color=(0.8, 0.5, 0.2), metallic=rng.uniform(), roughness=rng.uniform(0.1, 1.0))
        metal = {**kw, "metallic": 1.0}
        np.testing.assert_allclose(brdf.brdf(n, v, l, **metal), brdf.brdf(n, l, v, **metal), rtol=1e-9)
        a, b = brdf.brdf(n, v, l, **kw), brdf.brdf(n, l, v, **kw)
        f0_d = brdf.dielectric_f0()
        asym = np.asarray(kw["base_color"]) / math.pi * (1 - kw["metallic"]) * (
            brdf.layer_albedo(f0_d, kw["roughness"], l[2]) - brdf.layer_albedo(f0_d, kw["roughness"], v[2]))
        np.testing.assert_allclose(a - b, asym, rtol=1e-9, atol=1e-12)
        assert np.all(a > 0) and np.all(np.isfinite(a))


@pytest.mark.parametrize("roughness", [0.2, 0.5, 0.9])
@pytest.mark.parametrize("n_v", [0.2, 0.5, 0.95])
def test_white_furnace_loses_energy_but_never_creates_it(roughness, n_v):
    """Directional albedo of a white metal (<= 1) is what the split-sum table says (env_brdf: the
    same lobe, tabulated); the dielectric's diffuse loses what its specular layer reflects, so the
    white dielectric reflects at most everything."""
    metal = ggx_albedo(roughness, n_v, (1.0, 1.0, 1.0), 1.0)
    assert metal <= 1.0 + 1e-3, metal
    a, b = brdf.env_brdf(roughness, n_v)
    assert abs((a + b) - metal) < 0.02, (a + b, metal)
    # the dielectric's specular lobe alone (black base) against the layer albedo the diffuse loses
    e_spec = ggx_albedo(roughness, n_v, (0.0, 0.0, 0.0), 0.0)
    assert abs(brdf.layer_albedo((0.04, 0.04, 0.04), roughness, n_v)[0] - e_spec) < 0.01, e_spec
    # and the whole white dielectric (diffuse under the layer + the lobe) stays <= 1
    d, w = hemisphere()
    nrm = np.array([0.0, 0.0, 1.0])
    v = np.array([math.sqrt(1 - n_v ** 2), 0.0, n_v])
    diffuse_only = brdf.brdf(nrm, v, d, base_color=(1.0, 1.0, 1.0), metallic=0.0, roughness=roughness) \
        - brdf.brdf(nrm, v, d, base_color=(0.0, 0.0, 0.0), metallic=0.0, roughness=roughness)
    total = np.sum(diffuse_only[:, 0] * d[:, 2] * w) + e_spec
    assert 0.9 < total <= 1.0 + 0.01, total


def test_principled_f0_mapping():
    assert np.allclose(brdf.dielectric_f0(0.5, 1.5), 0.04)
    assert np.allclose(brdf.dielectric_f0(1.0, 1.5), 0.08)
    assert np.allclose(brdf.material_f0((0.9, 0.6, 0.3), 1.0), (0.9, 0.6, 0.3))


def test_lambert_limit():
    """No specular (F0 = 0, roughness 1): a white surface reflects E / pi."""
    n = np.array([0.0, 0.0, 1.0])
    f = brdf.brdf(n, n, n, base_color=(1.0, 1.0, 1.0), metallic=0.0, roughness=1.0, specular=0.0)
    assert np.allclose(f, 1.0 / math.pi, rtol=0.01)


def test_lamp_conventions():
    pts = np.array([[0.0, 0.0, 0.0], [0.0, 0.0, -1.0], [3.0, 0.0, -1.0]])
    e, to = lights.irradiance(lights.POINT, (1.0, 1.0, 1.0), (0, 0, 2.0), (0, 0, -1.0), pts)
    assert np.allclose(e[:, 0], [1 / 4.0, 1 / 9.0, 1 / 18.0])            # inverse square
    assert np.allclose(to[0], (0, 0, 1))
    e_soft, _ = lights.irradiance(lights.POINT, (1.0, 1.0, 1.0), (0, 0, 2.0), (0, 0, -1.0), pts, soft_radius=1.0)
    assert np.allclose(e_soft[:, 0], [1 / 5.0, 1 / 10.0, 1 / 19.0])      # 1 / (d^2 + r^2)
    cos_half = math.cos(math.radians(30))
    spot, _ = lights.irradiance(lights.SPOT, (1.0, 1.0, 1.0), (0, 0, 2.0), (0, 0, -1.0), pts,
                                spot_cos_half=cos_half, spot_smooth=0.0)
    assert spot[0, 0] > 0 and spot[2, 0] == 0.0                         # inside / outside the cone
    e_cut, _ = lights.irradiance(lights.POINT, (1.0, 1.0, 1.0), (0, 0, 2.0), (0, 0, -1.0), pts, cull_radius=3.2)
    assert e_cut[2, 0] == 0.0 and math.isclose(e_cut[0, 0] / e[0, 0], (1 - (2 / 3.2) ** 4) ** 2)   # the window
    assert math.isclose(lights.POINT_INTENSITY_PER_WATT * 4 * math.pi, 1.0)


def test_no_specular_reflects_nothing_even_at_grazing_angles():
    """F0 = 0 (the Principled BSDF's Specular IOR Level 0: IOR 1 in Cycles, no reflection at any
    angle) is a plain Lambert surface, grazing views included; F90 is 1 from a real dielectric's F0
    (water, 0.02) up, so the usual materials keep Schlick's full grazing lobe."""
    n = np.array([0.0, 0.0, 1.0])
    for grazing in (0.05, 0.3, 1.0):
        v = np.array([np.sqrt(1 - grazing ** 2), 0.0, grazing])
        l = np.array([-0.6, 0.0, 0.8])
        f = brdf.brdf(n, v, l, base_color=(0.5, 0.5, 0.5), metallic=0.0, roughness=0.4, specular=0.0)
        np.testing.assert_allclose(f, 0.5 / np.pi, rtol=1e-12)
    assert np.all(brdf.layer_albedo((0.0, 0.0, 0.0), 0.3, np.linspace(0, 1, 9)) == 0.0)
    assert brdf.f90(0.02) == 1.0 and brdf.f90(np.array([0.04, 0.04, 0.04])) == 1.0 and brdf.f90(0.0) == 0.0
    f_grazing = brdf.fresnel_schlick(np.array([0.04, 0.04, 0.04]), 0.0)
    np.testing.assert_allclose(f_grazing, 1.0)
