"""Tests for core.taa: Halton jitter, jittered projections, YCoCg, AABB clipping, reprojection."""
import math

import numpy as np
import pytest

from core import taa
from projections import perspective, orthographic

W, H = 640, 360


PROJECTIONS = {
    "perspective": perspective(math.radians(60.0), W / H, 0.1, 100.0),
    "shifted": perspective(math.radians(40.0), W / H, 0.1, 100.0, 0.4, -0.3),
    "ortho": orthographic(8.0, 8.0 * H / W, 0.1, 100.0),
}


def to_pixels(m, p):
    h = np.c_[p, np.ones(len(p))] @ m.T
    ndc = h[:, :3] / h[:, 3:]
    return (ndc[:, :2] + 1.0) * 0.5 * np.array([W, H]), ndc[:, 2]


# --------------------------------------------------------------------------- Halton and jitter

def test_halton_known_values():
    np.testing.assert_allclose(taa.halton(np.arange(1, 8), 2), [1 / 2, 1 / 4, 3 / 4, 1 / 8, 5 / 8, 3 / 8, 7 / 8])
    np.testing.assert_allclose(taa.halton(np.arange(1, 9), 3),
                               [1 / 3, 2 / 3, 1 / 9, 4 / 9, 7 / 9, 2 / 9, 5 / 9, 8 / 9])
    assert taa.halton(0, 2) == 0.0
    assert taa.halton(1, 2) == 0.5 and isinstance(taa.halton(1, 2), float)
    assert taa.halton(11, 5) == pytest.approx(1 / 5 + 2 / 25)
    with pytest.raises(ValueError):
        taa.halton(1, 1)
    with pytest.raises(ValueError):
        taa.halton(-1, 2)


def test_jitter_sequence_range_and_mean():
    j = taa.jitter_sequence(16, W, H)
    assert j.shape == (16, 2)
    assert np.all(j >= -0.5) and np.all(j < 0.5)
    assert np.all(np.abs(j.mean(axis=0)) < 0.05)
    np.testing.assert_allclose(j[0], [0.0, 1 / 3 - 0.5])
    assert len({tuple(r) for r in j}) == 16
    np.testing.assert_allclose(taa.jitter_sequence(16, W, H, ndc=True), j * [2.0 / W, 2.0 / H])
    with pytest.raises(ValueError):
        taa.jitter_sequence(4, ndc=True)


@pytest.mark.parametrize("name", sorted(PROJECTIONS))
def test_jittered_projection_moves_points_by_the_jitter(name):
    proj = PROJECTIONS[name]
    rng = np.random.default_rng(1)
    pts = np.stack([rng.uniform(-3, 3, 50), rng.uniform(-2, 2, 50), -rng.uniform(0.5, 90, 50)], axis=1)
    base, z0 = to_pixels(proj, pts)
    for jit in [(0.25, -0.4), (-0.5, 0.5), (0.1234, 0.0)] + [tuple(r) for r in taa.jitter_sequence(8, W, H)]:
        pj = taa.jittered_projection(proj, jit, W, H)
        moved, z1 = to_pixels(pj, pts)
        np.testing.assert_allclose(moved - base, np.broadcast_to(jit, base.shape), atol=1e-9)
        np.testing.assert_allclose(z1, z0, atol=1e-12)          # depth untouched
    pj = taa.jittered_projection(proj, (0.3, -0.2), W, H)
    if name == "ortho":
        np.testing.assert_allclose(pj[:2, 3] - proj[:2, 3], [0.6 / W, -0.4 / H])
        np.testing.assert_array_equal(pj[:2, 2], proj[:2, 2])
    else:
        np.testing.assert_allclose(pj[:2, 2] - proj[:2, 2], [-0.6 / W, 0.4 / H])
        np.testing.assert_array_equal(pj[:2, 3], proj[:2, 3])


# --------------------------------------------------------------------------- colour and clipping

def test_ycocg_round_trip_and_values():
    rng = np.random.default_rng(2)
    c = rng.uniform(0.0, 10.0, (4, 5, 3))
    np.testing.assert_allclose(taa.ycocg_to_rgb(taa.rgb_to_ycocg(c)), c, rtol=1e-14, atol=1e-14)
    np.testing.assert_allclose(taa.rgb_to_ycocg([1.0, 1.0, 1.0]), [1.0, 0.0, 0.0])
    np.testing.assert_allclose(taa.rgb_to_ycocg([1.0, 0.0, 0.0]), [0.25, 0.5, -0.25])
    np.testing.assert_allclose(taa.rgb_to_ycocg([0.0, 1.0, 0.0]), [0.5, 0.0, 0.5])
    with pytest.raises(ValueError):
        taa.rgb_to_ycocg([1.0, 2.0])


def test_clip_to_aabb():
    rng = np.random.default_rng(3)
    lo = rng.uniform(-1.0, 0.0, (1000, 3))
    hi = lo + rng.uniform(0.01, 2.0, (1000, 3))
    centre, half = 0.5 * (lo + hi), 0.5 * (hi - lo)
    inside = lo + rng.random((1000, 3)) * (hi - lo)
    np.testing.assert_array_equal(taa.clip_to_aabb(inside, lo, hi), inside)
    outside = centre + rng.normal(size=(1000, 3)) * half * 5.0
    out_mask = np.any(np.abs(outside - centre) > half, axis=-1)
    r = taa.clip_to_aabb(outside, lo, hi)
    np.testing.assert_array_equal(r[~out_mask], outside[~out_mask])
    ro, oo, co, ho = r[out_mask], outside[out_mask], centre[out_mask], half[out_mask]
    # on the surface: the largest normalised coordinate is exactly 1
    np.testing.assert_allclose(np.max(np.abs(ro - co) / ho, axis=-1), 1.0, rtol=1e-12)
    # on the segment from the centre to the history colour
    t = np.linalg.norm(ro - co, axis=-1) / np.linalg.norm(oo - co, axis=-1)
    assert np.all((t > 0.0) & (t < 1.0))
    np.testing.assert_allclose(ro, co + t[:, None] * (oo - co), atol=1e-12)
    # broadcast box, and a flat box axis
    np.testing.assert_allclose(taa.clip_to_aabb([3.0, 0.0, 0.0], [0, 0, 0], [1, 1, 1]), [1.0, 0.4, 0.4])
    np.testing.assert_allclose(taa.clip_to_aabb([[0.5, 0.7, 0.5]], [0, 0.5, 0], [1, 0.5, 1]), [[0.5, 0.5, 0.5]])
    np.testing.assert_allclose(taa.clip_to_aabb([[0.2, 0.5, 0.9]], [0, 0.5, 0], [1, 0.5, 1]), [[0.2, 0.5, 0.9]])


def test_resolve():
    cur = np.array([[0.5, 0.5, 0.5], [0.2, 0.1, 0.0]])
    hist = np.array([[0.6, 0.5, 0.5], [5.0, 0.1, 0.0]])
    lo, hi = np.zeros(3), np.ones(3)
    out = taa.resolve(cur, hist, lo, hi, 0.25)
    np.testing.assert_allclose(out[0], 0.75 * hist[0] + 0.25 * cur[0])
    clipped = taa.clip_to_aabb(hist[1], lo, hi)
    np.testing.assert_allclose(out[1], 0.75 * clipped + 0.25 * cur[1])
    per_pixel = taa.resolve(cur, hist, lo, hi, np.array([1.0, 0.0]))
    np.testing.assert_allclose(per_pixel, [cur[0], clipped])


# --------------------------------------------------------------------------- reprojection

def view_matrix(position):
    v = np.eye(4)
    v[:3, 3] = -np.asarray(position, dtype=np.float64)
    return v


@pytest.mark.parametrize("name", sorted(PROJECTIONS))
def test_reproject_identity(name):
    proj = PROJECTIONS[name]
    rng = np.random.default_rng(4)
    vp = proj @ view_matrix([1.0, 2.0, 3.0])
    uv = rng.random((7, 9, 2))
    z = rng.uniform(-0.99, 0.99, (7, 9))
    np.testing.assert_allclose(taa.reproject(uv, z, np.linalg.inv(vp), vp), uv, atol=1e-9)


@pytest.mark.parametrize("name", sorted(PROJECTIONS))
def test_reproject_translated_camera(name):
    """The camera moved by t (world = view axes) since the previous frame: a point at view depth d
    was at previous NDC x + P00 t_x / d (perspective) or x + P00 t_x (ortho), i.e. uv + that / 2."""
    proj = PROJECTIONS[name]
    rng = np.random.default_rng(5)
    t = np.array([0.3, -0.2, 0.0])
    prev, cur = proj @ view_matrix([0.0, 0.0, 0.0]), proj @ view_matrix(t)
    d = rng.uniform(1.0, 50.0, 100)
    uv = rng.uniform(0.1, 0.9, (100, 2))
    zc, wc = proj[2, 2] * -d + proj[2, 3], proj[3, 2] * -d + proj[3, 3]
    z_ndc = zc / wc
    got = taa.reproject(uv, z_ndc, np.linalg.inv(cur), prev)
    scale = 1.0 / d if name != "ortho" else np.ones_like(d)
    expected = uv + 0.5 * np.stack([proj[0, 0] * t[0] * scale, proj[1, 1] * t[1] * scale], axis=-1)
    np.testing.assert_allclose(got, expected, atol=1e-9)
    # moving along the view axis: the ortho image does not change, a perspective one zooms
    t2 = np.array([0.0, 0.0, -1.0])
    got = taa.reproject(uv, z_ndc, np.linalg.inv(proj @ view_matrix(t2)), prev)
    if name == "ortho":
        np.testing.assert_allclose(got, uv, atol=1e-9)
    else:
        centre = np.array([0.5 - 0.5 * proj[0, 2], 0.5 - 0.5 * proj[1, 2]])    # uv of the view axis
        np.testing.assert_allclose(got - centre, (uv - centre) * (d / (d + 1.0))[:, None], atol=1e-9)


# --------------------------------------------------------------------------- accumulation

def test_accumulation_alpha_is_an_exact_average_while_still():
    rng = np.random.default_rng(6)
    frames = rng.random((12, 3))
    hist = np.zeros(3)
    for n, f in enumerate(frames):
        a = taa.accumulation_alpha(n)
        hist = hist + a * (f - hist)
        np.testing.assert_allclose(hist, frames[:n + 1].mean(axis=0), rtol=1e-12)
    assert taa.accumulation_alpha(0) == 1.0
    assert taa.accumulation_alpha(1000) == pytest.approx(1 / 1001)


def test_accumulation_alpha_moving_floor():
    n = np.arange(30)
    a = taa.accumulation_alpha(n, alpha_min=0.1, moving=True)
    np.testing.assert_allclose(a, np.maximum(1.0 / (n + 1.0), 0.1))
    assert a.min() == pytest.approx(0.1)
    mixed = taa.accumulation_alpha(np.array([50, 50]), moving=np.array([False, True]))
    np.testing.assert_allclose(mixed, [1 / 51, taa.ALPHA_MIN])
    with pytest.raises(ValueError):
        taa.accumulation_alpha(-1)
