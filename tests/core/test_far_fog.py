"""core.far_fog: the closed-form optical depth against a dense quadrature of the density at random
rays and parameters (the presets' regimes and extremes), the weather's values, bad input."""
import numpy as np
import pytest

from core import far_fog


def _random_params(rng):
    znear = rng.uniform(0.0, 300.0)
    return far_fog.FarFogParams(
        extinction=rng.uniform(0.01, 20.0), thickness=rng.choice([0.5, 50.0, 300.0, 2000.0]) * rng.uniform(0.5, 2),
        height_decay=rng.uniform(0.0, 2.0), znear=znear, zfar=znear + rng.uniform(50.0, 8000.0),
        distance_decay=10 ** rng.uniform(-3, -0.5), depth_decay=rng.uniform(0.0, 3.0),
        bottom_height=rng.uniform(-150.0, 100.0), camera_relative=bool(rng.integers(0, 2)))


def _quadrature(cam, d, dist, p, n=20000):
    """Midpoint sums over the ray's fog span, refined around where it crosses the bottom height
    (a thin layer's density changes over centimetres there)."""
    end = min(dist, p.zfar)
    if end <= p.znear:
        return 0.0
    edges = [np.linspace(p.znear, end, n + 1)]
    if abs(d[2]) > 1e-12:
        tc = (p.bottom(cam[2]) - cam[2]) / d[2]
        scale = 60.0 / max(p.height_rate * abs(d[2]), 1e-9)       # 60 e-folds of the density
        lo, hi = max(p.znear, tc - scale), min(end, tc + scale)
        if hi > lo:
            edges.append(np.linspace(lo, hi, n + 1))
    b = np.unique(np.concatenate(edges))
    t = 0.5 * (b[1:] + b[:-1])
    return float((far_fog.density(cam + t[:, None] * d, cam, p) * np.diff(b)).sum())


def test_the_closed_form_is_the_integral_of_the_density():
    rng = np.random.default_rng(11)
    worst = 0.0
    for _ in range(200):
        p = _random_params(rng)
        cam = np.array([rng.uniform(-10, 10), rng.uniform(-10, 10), rng.uniform(-50.0, 200.0)])
        d = rng.normal(size=3)
        if rng.random() < 0.3:
            d[2] = rng.uniform(-0.02, 0.02)            # near-level rays: the horizon
        d /= np.linalg.norm(d)
        dist = rng.choice([np.inf, rng.uniform(0.0, 10000.0)])
        got = float(far_fog.optical_depth(cam, d, dist, p))
        want = _quadrature(cam, d, dist, p)
        err = abs(got - want) / max(want, 1e-9)
        worst = max(worst, err if want > 1e-9 else 0.0)
        assert abs(got - want) <= 1e-5 * want + 1e-9, (p, cam, d, dist, got, want)
    print(f"far fog closed form vs quadrature: worst relative error {worst:.2e}")


def test_vectorised_rays_and_the_sky():
    p = far_fog.FarFogParams(extinction=5.0, thickness=300.0, height_decay=1.0, znear=50.0, zfar=3000.0,
                             distance_decay=0.05, depth_decay=0.5, bottom_height=-20.0)
    rng = np.random.default_rng(2)
    d = rng.normal(size=(64, 3))
    d /= np.linalg.norm(d, axis=-1, keepdims=True)
    cam = np.array([0.0, 0.0, 10.0])
    tau = far_fog.optical_depth(cam, d, np.inf, p)
    one = np.array([far_fog.optical_depth(cam, d[k], np.inf, p) for k in range(64)])
    np.testing.assert_allclose(tau, one, rtol=1e-12)
    # beyond zfar nothing is added; nearer than znear nothing at all
    np.testing.assert_allclose(far_fog.optical_depth(cam, d, 5000.0, p), tau, rtol=1e-12)
    assert np.all(far_fog.optical_depth(cam, d, 49.0, p) == 0.0)
    # the horizon sees more fog than the zenith, and the colour goes to L_c
    h = far_fog.optical_depth(cam, np.array([[1.0, 0, 0], [0, 0, 1.0]]), np.inf, p)
    assert h[0] > 5 * h[1] > 0
    out = far_fog.apply(np.zeros((2, 3)), cam, np.array([[1.0, 0, 0], [0, 0, 1.0]]), np.inf, p, (1.0, 2.0, 3.0))
    np.testing.assert_allclose(out, np.outer(1 - np.exp(-h), [1, 2, 3]))


def test_from_weather_and_bad_input():
    p = far_fog.FarFogParams.from_weather({"VOLLIGHT_FARFOG_EXTINCTION": 12.0, "VOLLIGHT_FARFOG_TINT_R": 0.8})
    assert p.on and p.sigma0 == pytest.approx(0.012) and p.tint[0] == 0.8
    assert not far_fog.FarFogParams.from_weather({}).on                  # an old file without the rows: none
    bad = far_fog.FarFogParams.from_weather({
        "VOLLIGHT_FARFOG_EXTINCTION": 1e9, "VOLLIGHT_FARFOG_THICKNESS": 0.0, "VOLLIGHT_FARFOG_ZNEAR": 500.0,
        "VOLLIGHT_FARFOG_ZFAR": 100.0, "VOLLIGHT_FARFOG_HEIGHT_DECAY": float("nan"),
        "VOLLIGHT_FARFOG_DISTANCE_DECAY": -1.0, "VOLLIGHT_FARFOG_TINT_G": float("inf")})
    assert bad.zfar == bad.znear and not bad.on                          # end before start: no fog
    d = np.array([[1.0, 0.0, 0.0], [0.0, 0.6, -0.8], [0.0, 0.0, 1.0]])
    for p in (bad, far_fog.FarFogParams(extinction=1e6, thickness=far_fog.MIN_THICKNESS_M, height_decay=1e3,
                                        znear=0.0, zfar=1e6, distance_decay=1e3, depth_decay=1e3)):
        tau = far_fog.optical_depth(np.zeros(3), d, np.array([np.inf, np.nan, 10.0]), p)
        assert np.all(np.isfinite(tau)) and np.all(tau >= 0.0)
        out = far_fog.apply(np.ones((3, 3)), np.zeros(3), d, np.inf, p, (1.0, 1.0, 1.0))
        assert np.all(np.isfinite(out))


def test_visible_only_where_it_changes_the_picture():
    """core.far_fog.visible (every renderer draws the fog only then): the talk's Clear daytime column (a
    0.5 m layer 100 m under the ground) is not, a fog bank at the ground is, seen from in it and from
    a hill 500 m above it (only the rays down see it), and a faint haze (horizon tau 0.008) is not."""
    day = far_fog.FarFogParams(extinction=5.0, thickness=0.5, height_decay=0.3, znear=200.0, zfar=8000.0,
                               distance_decay=0.02, depth_decay=0.3, bottom_height=-100.0)
    assert day.on and not far_fog.visible(day, 1.7)
    bank = far_fog.FarFogParams(extinction=10.0, thickness=50.0, height_decay=1.0, znear=20.0, zfar=3000.0,
                                distance_decay=0.05, depth_decay=0.5, bottom_height=0.0)
    assert far_fog.visible(bank, 1.7) and far_fog.visible(bank, 500.0)
    level = far_fog.optical_depth(np.array([0, 0, 500.0]), np.array([1.0, 0, 0]), np.inf, bank)
    assert level < far_fog.VISIBLE_TAU                     # from the hill the level ray misses it
    haze = far_fog.FarFogParams(extinction=0.001, thickness=2000.0, height_decay=0.3, znear=200.0, zfar=8000.0,
                                distance_decay=0.02, depth_decay=0.3, bottom_height=-100.0)
    assert not far_fog.visible(haze, 1.7)
