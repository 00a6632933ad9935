"""core.reflection_probe: the time-of-day reflection probes of "Rendering Techniques of Final Fantasy
XV" (SIGGRAPH 2016), slides "Specular Reflection" (sky mask M, local lighting L, "sun and sky" S_n
packed as key RGB + ratio R' + M), plus box projection, probe fade and cube-map texel geometry."""
import math

import numpy as np
import pytest

from core import reflection_probe as rp

RNG_SEED = 20160724


def rng():
    return np.random.default_rng(RNG_SEED)


def random_texels(g, n, m_random=True):
    d = g.uniform(0.2, 2.0, (n, 3))            # sky colour D_r, strongly non-grey on purpose
    k = g.uniform(0.0, 5.0, (n, 3))            # dynamic sky K_r
    m = (g.uniform(size=n) < 0.4).astype(float) if m_random else np.zeros(n)
    return d, k, m


def rel(a, b):
    return np.max(np.abs(a - b) / np.maximum(np.abs(b), 1e-300))


# ---------------------------------------------------------------- luminance


def test_luminance_rec709_weights_and_shapes():
    assert rp.luminance([1.0, 0.0, 0.0]) == pytest.approx(0.2126, abs=0)
    assert rp.luminance([0.0, 1.0, 0.0]) == pytest.approx(0.7152, abs=0)
    assert rp.luminance([0.0, 0.0, 1.0]) == pytest.approx(0.0722, abs=0)
    assert rp.luminance([1.0, 1.0, 1.0]) == pytest.approx(1.0, abs=1e-15)
    assert rp.luminance(np.ones((4, 5, 3))).shape == (4, 5)
    with pytest.raises(ValueError):
        rp.luminance(np.ones((4, 2)))


# ---------------------------------------------------------------- pure limits


def test_pure_outdoor_limit_is_exact():
    """L = 0 everywhere: key = S, R' = 0, decode gives S and 0 exactly, recombine = 7-channel reference."""
    g = rng()
    n = 5000
    s = g.uniform(0.0, 3.0, (n, 3)) * g.lognormal(0.0, 2.0, (n, 1))
    l = np.zeros((n, 3))
    d, k, m = random_texels(g, n)
    key, ratio, mask = rp.encode(s, l, m)
    assert key.shape == (n, 3) and ratio.shape == (n,) and mask.shape == (n,)
    assert np.all(ratio == 0.0)
    s2, l2 = rp.decode(key, ratio)
    assert np.array_equal(s2, s) and np.all(l2 == 0.0)
    out = rp.recombine(key, ratio, mask, d, k)
    ref = (s * d) * (1.0 - m[:, None]) + k * m[:, None]
    assert np.max(np.abs(out - ref)) <= 1e-12
    assert np.array_equal(rp.reference_reflection(s, l, m, d, k), ref)


def test_pure_indoor_limit_is_exact():
    """S = 0 everywhere: key = L, R' = 2, decode gives 0 and L exactly."""
    g = rng()
    n = 5000
    s = np.zeros((n, 3))
    l = g.uniform(0.0, 3.0, (n, 3)) * g.lognormal(0.0, 2.0, (n, 1))
    d, k, m = random_texels(g, n)
    key, ratio, mask = rp.encode(s, l, m)
    assert np.all(ratio == 2.0)
    assert np.array_equal(key, l)
    s2, l2 = rp.decode(key, ratio)
    assert np.all(s2 == 0.0) and np.array_equal(l2, l)
    out = rp.recombine(key, ratio, mask, d, k)
    ref = l * (1.0 - m[:, None]) + k * m[:, None]
    assert np.max(np.abs(out - ref)) <= 1e-12


def test_both_zero_gives_zero_without_nan():
    z = np.zeros((7, 3))
    with np.errstate(all="raise"):
        key, ratio, mask = rp.encode(z, z, 0.0)
        s2, l2 = rp.decode(key, ratio)
        out = rp.recombine(key, ratio, mask, [0.5, 0.7, 1.2], [3.0, 2.0, 1.0])
    assert np.all(key == 0.0) and np.all(ratio == 0.0) and mask.shape == (7,)
    assert np.all(s2 == 0.0) and np.all(l2 == 0.0)
    assert np.all(out == 0.0) and np.all(np.isfinite(out))
    # masked texels still see the dynamic sky
    key, ratio, mask = rp.encode(z, z, 1.0)
    assert np.allclose(rp.recombine(key, ratio, mask, [0.5, 0.7, 1.2], [3.0, 2.0, 1.0]), [3.0, 2.0, 1.0])


# ---------------------------------------------------------------- proportional colours, ratio ranges


def test_proportional_colours_are_exact_and_ratio_ranges():
    g = rng()
    n = 20000
    s = g.uniform(0.01, 1.0, (n, 3)) * g.lognormal(0.0, 1.5, (n, 1))
    c = np.exp(g.uniform(np.log(1e-3), np.log(1e3), n))          # L = c S, same chromaticity
    l = s * c[:, None]
    d, k, m = random_texels(g, n)
    key, ratio, mask = rp.encode(s, l, m)
    s_key = c < 1.0
    assert np.all((ratio[s_key] >= 0.0) & (ratio[s_key] <= 1.0))
    assert np.all((ratio[~s_key] >= 1.0) & (ratio[~s_key] <= 2.0))
    assert np.array_equal(key[s_key], s[s_key]) and np.array_equal(key[~s_key], l[~s_key])
    assert np.allclose(ratio[s_key], c[s_key], rtol=1e-13, atol=0)
    assert np.allclose(ratio[~s_key], 2.0 - 1.0 / c[~s_key], rtol=1e-13, atol=0)
    s2, l2 = rp.decode(key, ratio)
    assert rel(s2, s) <= 1e-12 and rel(l2, l) <= 1e-12
    out = rp.recombine(key, ratio, mask, d, k)
    ref = rp.reference_reflection(s, l, m, d, k)
    assert rel(out, ref) <= 1e-12


def test_ratio_boundary_equal_luminance_is_continuous():
    """lum(S) = lum(L): the key is S with R' = 1, where both decodings agree (S = L = key)."""
    s = np.array([[0.3, 0.5, 0.9], [2.0, 1.0, 0.5], [1.0, 1.0, 1.0]])
    key, ratio, _ = rp.encode(s, s.copy(), 0.0)
    assert np.all(ratio == 1.0) and np.array_equal(key, s)
    s2, l2 = rp.decode(key, ratio)
    assert np.array_equal(s2, s) and np.array_equal(l2, s)
    # different colours, bitwise-equal luminance: the tie goes to S (key = S, R' = 1, L takes S's colour)
    s1 = np.array([0.9, 0.4, 0.1])
    l1 = np.array([0.1, 0.3, 0.95])
    l1 = l1 * (rp.luminance(s1) / rp.luminance(l1))
    for _ in range(200):
        if rp.luminance(l1) == rp.luminance(s1):
            break
        l1 = l1 * (1.0 + np.sign(rp.luminance(s1) - rp.luminance(l1)) * 2.0 ** -53)
        l1[1] = np.nextafter(l1[1], np.inf if rp.luminance(l1) < rp.luminance(s1) else -np.inf)
    assert rp.luminance(l1) == rp.luminance(s1)
    key, ratio, _ = rp.encode(s1, l1, 0.0)
    assert ratio == 1.0 and np.array_equal(key, s1)
    s2, l2 = rp.decode(key, ratio)
    assert np.array_equal(s2, s1) and np.array_equal(l2, s1)
    # just either side of the switch: the key flips between S and L, the decoded pair moves only by ~eps
    for eps in (1e-6, 1e-9):
        for side in (+1.0, -1.0):
            l = s * (1.0 + side * eps)
            key, ratio, _ = rp.encode(s, l, 0.0)
            assert abs(ratio - 1.0).max() <= 2 * eps
            assert np.all(ratio > 1.0) if side > 0 else np.all(ratio < 1.0)
            s2, l2 = rp.decode(key, ratio)
            assert rel(s2, s) <= 1e-12 and rel(l2, l) <= 1e-12


def test_decode_preserves_both_luminances_always():
    """Only the dimmer component's chromaticity is replaced; its luminance and the key's are kept."""
    g = rng()
    n = 20000
    s = g.uniform(0.0, 1.0, (n, 3)) * g.lognormal(0.0, 1.5, (n, 1))
    l = g.uniform(0.0, 1.0, (n, 3)) * g.lognormal(0.0, 1.5, (n, 1))   # unrelated colours
    key, ratio, _ = rp.encode(s, l, 0.0)
    assert np.all((ratio >= 0.0) & (ratio <= 2.0))
    s2, l2 = rp.decode(key, ratio)
    assert rel(rp.luminance(s2), rp.luminance(s)) <= 1e-12
    assert rel(rp.luminance(l2), rp.luminance(l)) <= 1e-12
    # the brighter one is stored verbatim
    brighter_s = rp.luminance(s) >= rp.luminance(l)
    assert np.array_equal(s2[brighter_s], s[brighter_s]) and np.array_equal(l2[~brighter_s], l[~brighter_s])


def test_mask_is_passed_through_and_broadcast():
    s = np.ones((2, 3, 3))
    _, _, mask = rp.encode(s, 0.5 * s, 1.0)
    assert mask.shape == (2, 3) and np.all(mask == 1.0)
    m = np.array([[0.0, 1.0, 0.0], [1.0, 1.0, 0.0]])
    _, _, mask = rp.encode(s, 0.5 * s, m)
    assert np.array_equal(mask, m)


# ---------------------------------------------------------------- the approximation in between

# Non-proportional S and L: per channel S_c / L_c = f_c * const with f_c in [0.7, 1.3] (a +-30 %
# chromaticity spread around a common colour), independent log-normal magnitudes (so every ratio
# R' from 0 to 2 occurs), random strongly non-grey sky colour D_r in [0.2, 2] per channel, M = 0
# (the worst case: M = 1 texels are exact). Measured with seed 20160724, n = 100000:
#   RGB-norm relative error |out - ref| / |ref|:  mean 0.0285, 99th percentile 0.134, max 0.262
#   per-channel relative error max_c:            mean 0.0527, 99th percentile 0.222, max 0.464
#   luminance relative error:                     mean 0.0024, max 0.086 (exactly 0 for a grey sky)
# Hard per-texel bound (derivation): the dimmer component X is replaced by lum(X) chroma(key), so
# X'_c / X_c = f_c / fbar with fbar a weighted mean of f, i.e. |X'_c - X_c| <= (max f / min f - 1) X_c,
# and X_c (times D_c when X = S) is part of out_c: per channel |err_c| / out_c <= max f / min f - 1.
MEAN_REL_ERR_BOUND = 0.035
P99_REL_ERR_BOUND = 0.16
MAX_REL_ERR_BOUND = 0.30
MEAN_CHANNEL_ERR_BOUND = 0.065


def spread_texels(g, n, spread=0.3):
    base = g.uniform(0.05, 1.0, (n, 3))
    l = base * g.lognormal(0.0, 1.5, (n, 1))
    f = g.uniform(1.0 - spread, 1.0 + spread, (n, 3))
    s = base * f * g.lognormal(0.0, 1.5, (n, 1))
    return s, l, f


def test_in_between_relative_error_is_bounded():
    g = rng()
    n = 100000
    s, l, f = spread_texels(g, n)
    d, k, m = random_texels(g, n, m_random=False)
    key, ratio, mask = rp.encode(s, l, m)
    out = rp.recombine(key, ratio, mask, d, k)
    ref = rp.reference_reflection(s, l, m, d, k)
    e = np.linalg.norm(out - ref, axis=-1) / np.linalg.norm(ref, axis=-1)
    assert 0.01 < e.mean() <= MEAN_REL_ERR_BOUND          # an approximation, and a good one
    assert np.percentile(e, 99) <= P99_REL_ERR_BOUND
    assert e.max() <= MAX_REL_ERR_BOUND
    ec = np.abs(out - ref) / ref
    assert ec.max(axis=-1).mean() <= MEAN_CHANNEL_ERR_BOUND
    hard = f.max(axis=-1) / f.min(axis=-1) - 1.0
    assert np.all(ec.max(axis=-1) <= hard + 1e-12)
    # with a grey sky colour the luminance of the result is exact (both luminances are preserved)
    grey = np.ones(3)
    out_g = rp.recombine(key, ratio, mask, grey, k)
    ref_g = rp.reference_reflection(s, l, m, grey, k)
    assert rel(rp.luminance(out_g), rp.luminance(ref_g)) <= 1e-12
    # masked texels are the dynamic sky, exactly
    m1 = np.ones(n)
    assert np.array_equal(rp.recombine(key, ratio, m1, d, k), k)


def test_error_shrinks_with_the_chromaticity_spread():
    g = rng()
    n = 20000
    means = []
    for spread in (0.3, 0.1, 0.01):
        s, l, _ = spread_texels(g, n, spread)
        d, k, m = random_texels(g, n, m_random=False)
        out = rp.recombine(*rp.encode(s, l, m), d, k)
        ref = rp.reference_reflection(s, l, m, d, k)
        means.append((np.linalg.norm(out - ref, axis=-1) / np.linalg.norm(ref, axis=-1)).mean())
    assert means[0] > means[1] > means[2] and means[2] < 1e-3


# ---------------------------------------------------------------- time of day


def test_new_sky_colour_matches_reference_at_that_sky_colour():
    """Bake once at sky colour D_b (two passes -> split -> encode); at a later time of day with sky
    colour D_r' the probe recombines to (S_n D_r' + L)(1 - M) + K_r' M: the reason for the scheme."""
    g = rng()
    n = 5000
    d_bake = np.array([0.55, 0.75, 1.30])                          # noon-ish blue sky
    d_later = np.array([1.40, 0.60, 0.25])                         # sunset orange
    base = g.uniform(0.01, 1.0, (n, 3))
    s_n = base * g.lognormal(0.0, 1.5, (n, 1))
    local = base * g.lognormal(0.0, 1.5, (n, 1))                   # proportional -> exact
    local[: n // 4] = 0.0                                          # purely outdoor texels
    s_n[n // 4: n // 2] = 0.0                                      # purely indoor texels
    m = (g.uniform(size=n) < 0.3).astype(float)
    s_n_stored = np.where(m[:, None] >= 0.5, 0.0, s_n)            # split_bake zeroes sky texels
    all_lights = s_n * d_bake + local
    s_split = rp.split_bake(all_lights, local, d_bake, m)
    assert rel(s_split, s_n_stored) <= 1e-12
    key, ratio, mask = rp.encode(s_split, local, m)
    k_later = g.uniform(0.0, 4.0, (n, 3))
    out = rp.recombine(key, ratio, mask, d_later, k_later)
    ref = (s_n * d_later + local) * (1.0 - m[:, None]) + k_later * m[:, None]
    assert rel(out, ref) <= 1e-12
    # it really changed with the time of day (not a frozen bake)
    out_bake = rp.recombine(key, ratio, mask, d_bake, k_later)
    lit = (m == 0.0) & (rp.luminance(s_n) > 0.0)
    assert lit.sum() > n // 4
    change = out[lit] - out_bake[lit]
    assert np.allclose(change, s_n[lit] * (d_later - d_bake), rtol=1e-12, atol=1e-12)
    assert np.all(np.abs(change).max(axis=-1) > 0.1 * rp.luminance(s_n[lit]))
    # per-texel sky colours broadcast too
    d_tex = g.uniform(0.1, 2.0, (n, 3))
    out_t = rp.recombine(key, ratio, mask, d_tex, k_later)
    assert rel(out_t, (s_n * d_tex + local) * (1.0 - m[:, None]) + k_later * m[:, None]) <= 1e-12


# ---------------------------------------------------------------- split_bake


def test_split_bake_round_trip_and_clamps():
    g = rng()
    s_n = g.uniform(0.0, 3.0, (4, 6, 3))
    local = g.uniform(0.0, 2.0, (4, 6, 3))
    sky = g.uniform(0.1, 2.0, 3)
    got = rp.split_bake(s_n * sky + local, local, sky, np.zeros((4, 6)))
    assert got.shape == (4, 6, 3) and rel(got, s_n) <= 1e-12
    assert rel(rp.split_bake(s_n * sky + local, local, sky, None), s_n) <= 1e-12
    # per-texel sky colour
    sky_t = g.uniform(0.1, 2.0, (4, 6, 3))
    assert rel(rp.split_bake(s_n * sky_t + local, local, sky_t, None), s_n) <= 1e-12
    # negative difference (bake noise) clamps to 0
    got = rp.split_bake([[0.1, 0.2, 0.3]], [[0.2, 0.1, 0.3]], sky, None)
    assert got[0, 0] == 0.0 and got[0, 2] == 0.0 and got[0, 1] == pytest.approx((0.2 - 0.1) / sky[1], rel=1e-14)
    # a black sky channel: nothing to divide out, S_n = 0 there, no NaN / inf
    with np.errstate(all="raise"):
        z = rp.split_bake([[1.0, 2.0, 3.0]], [[0.0, 0.0, 0.0]], [0.0, 1.0, 2.0], None)
    assert np.array_equal(z, [[0.0, 2.0, 1.5]])
    # texels that see the sky store no sun-and-sky term
    m = np.zeros((4, 6))
    m[1, 2] = 1.0
    got = rp.split_bake(s_n * sky + local, local, sky, m)
    assert np.all(got[1, 2] == 0.0) and rel(np.delete(got.reshape(-1, 3), 8, 0), np.delete(s_n.reshape(-1, 3), 8, 0)) <= 1e-12


# ---------------------------------------------------------------- box projection


def brute_box_hit(p, d, bmin, bmax):
    """Smallest t > 0 over the six face planes whose hit point lies on the box."""
    best = np.inf
    for a in range(3):
        if d[a] == 0.0:
            continue
        for plane in (bmin[a], bmax[a]):
            t = (plane - p[a]) / d[a]
            if t <= 0.0:
                continue
            q = p + t * d
            if np.all(q >= bmin - 1e-9) and np.all(q <= bmax + 1e-9):
                best = min(best, t)
    return p + best * d


def test_box_projection_centre_of_cube_room_returns_reflection_direction():
    g = rng()
    d = g.normal(size=(50, 3)) * g.uniform(0.1, 10.0, (50, 1))
    out = rp.box_projected_direction(np.zeros(3), d, -np.ones(3), np.ones(3), np.zeros(3))
    assert out.shape == (50, 3)
    assert np.allclose(out, d / np.linalg.norm(d, axis=-1, keepdims=True), atol=1e-14)


def test_box_projection_hand_computed_hits():
    # cube room [-2, 2]^3, probe at the centre, position (1, 0, 0), reflection (1, 1, 0):
    # the +X face x = 2 is reached at t = 1 (y = 1) before y = 2 (t = 2): hit (2, 1, 0)
    out = rp.box_projected_direction([1.0, 0.0, 0.0], [1.0, 1.0, 0.0], [-2.0] * 3, [2.0] * 3, [0.0] * 3)
    assert np.allclose(out, np.array([2.0, 1.0, 0.0]) / math.sqrt(5.0), atol=1e-15)
    # straight down (-Z) from (0, 1.5, 0) hits the floor z = -2 at (0, 1.5, -2); probe at (0.5, 0, 0)
    out = rp.box_projected_direction([0.0, 1.5, 0.0], [0.0, 0.0, -1.0], [-2.0] * 3, [2.0] * 3, [0.5, 0.0, 0.0])
    assert np.allclose(out, np.array([-0.5, 1.5, -2.0]) / math.sqrt(6.5), atol=1e-15)
    # a long room [0, 10] x [0, 4] x [0, 3], probe (5, 2, 1.5), position (8, 1, 1), reflection (1, 0, 0.5):
    # x = 10 at t = 2 (z = 2 < 3): hit (10, 1, 2) on the +X wall
    out = rp.box_projected_direction([8.0, 1.0, 1.0], [1.0, 0.0, 0.5], [0.0, 0.0, 0.0], [10.0, 4.0, 3.0],
                                     [5.0, 2.0, 1.5])
    assert np.allclose(out, np.array([5.0, -1.0, 0.5]) / math.sqrt(26.25), atol=1e-15)
    # the length of the reflection vector does not matter
    out2 = rp.box_projected_direction([8.0, 1.0, 1.0], [7.0, 0.0, 3.5], [0.0, 0.0, 0.0], [10.0, 4.0, 3.0],
                                      [5.0, 2.0, 1.5])
    assert np.allclose(out, out2, atol=1e-15)
    # the parallax correction matters: differs from the raw reflection direction
    assert not np.allclose(out, np.array([1.0, 0.0, 0.5]) / math.sqrt(1.25), atol=1e-3)


def test_box_projection_vectorised_matches_brute_force():
    g = rng()
    bmin, bmax = np.array([-3.0, -1.0, 0.0]), np.array([5.0, 2.0, 2.5])
    centre = np.array([0.5, 0.3, 1.2])
    p = g.uniform(bmin, bmax, (4, 5, 3))
    d = g.normal(size=(4, 5, 3))
    d[0, 0] = [0.0, 0.0, 1.0]                    # axis-aligned: zero components must not give NaN
    d[0, 1] = [-1.0, 0.0, 0.0]
    with np.errstate(divide="raise", invalid="raise"):
        out = rp.box_projected_direction(p, d, bmin, bmax, centre)
    assert out.shape == (4, 5, 3)
    assert np.allclose(np.linalg.norm(out, axis=-1), 1.0, atol=1e-14)
    for idx in np.ndindex(4, 5):
        hit = brute_box_hit(p[idx], d[idx], bmin, bmax)
        want = (hit - centre) / np.linalg.norm(hit - centre)
        assert np.allclose(out[idx], want, atol=1e-12), idx
    # per-texel boxes broadcast as well
    out_b = rp.box_projected_direction(p, d, np.broadcast_to(bmin, p.shape), np.broadcast_to(bmax, p.shape),
                                       centre)
    assert np.allclose(out_b, out, atol=0)


def test_box_fade_weight():
    bmin, bmax = -np.ones(3), np.ones(3)
    fade = 0.2
    assert rp.box_fade_weight([0.0, 0.0, 0.0], bmin, bmax, fade) == 1.0
    assert rp.box_fade_weight([0.8, -0.8, 0.5], bmin, bmax, fade) == pytest.approx(1.0, abs=1e-12)
    assert rp.box_fade_weight([0.9, 0.0, 0.0], bmin, bmax, fade) == pytest.approx(0.5, abs=1e-12)
    assert rp.box_fade_weight([0.0, -0.95, 0.0], bmin, bmax, fade) == pytest.approx(0.25, abs=1e-12)
    assert rp.box_fade_weight([0.9, 0.95, 0.0], bmin, bmax, fade) == pytest.approx(0.25, abs=1e-12)   # nearest face
    assert rp.box_fade_weight([1.0, 0.0, 0.0], bmin, bmax, fade) == 0.0
    assert rp.box_fade_weight([1.5, 0.0, 0.0], bmin, bmax, fade) == 0.0
    assert rp.box_fade_weight([0.0, 0.0, -7.0], bmin, bmax, fade) == 0.0
    # linear across the margin, vectorised
    x = np.linspace(0.8, 1.0, 41)
    pos = np.stack([x, np.zeros_like(x), np.zeros_like(x)], axis=-1)
    w = rp.box_fade_weight(pos, bmin, bmax, fade)
    assert w.shape == (41,)
    assert np.allclose(w, (1.0 - x) / fade, atol=1e-12)
    assert np.allclose(np.diff(w), np.diff(w)[0], atol=1e-12)
    g = rng()
    p = g.uniform(-2.0, 2.0, (3, 7, 3))
    w = rp.box_fade_weight(p, bmin, bmax, fade)
    assert w.shape == (3, 7) and np.all((w >= 0.0) & (w <= 1.0))
    outside = np.any(np.abs(p) >= 1.0, axis=-1)
    assert np.all(w[outside] == 0.0)
    assert np.all(w[np.all(np.abs(p) <= 0.8, axis=-1)] == 1.0)
    # per-axis fade, and a hard edge
    assert rp.box_fade_weight([0.9, 0.0, 0.0], bmin, bmax, [0.4, 0.2, 0.2]) == pytest.approx(0.25, abs=1e-12)
    assert rp.box_fade_weight([0.99, 0.0, 0.0], bmin, bmax, 0.0) == 1.0
    assert rp.box_fade_weight([1.0, 0.0, 0.0], bmin, bmax, 0.0) == 0.0


# ---------------------------------------------------------------- cube-map texel geometry


def gl_face_select(v):
    """OpenGL cube-map face selection (OpenGL 4.6 spec, table 8.19) -> (face, s, t)."""
    x, y, z = v
    ax, ay, az = abs(x), abs(y), abs(z)
    if ax >= ay and ax >= az:
        face, sc, tc, ma = (0, -z, -y, ax) if x > 0 else (1, z, -y, ax)
    elif ay >= az:
        face, sc, tc, ma = (2, x, z, ay) if y > 0 else (3, x, -z, ay)
    else:
        face, sc, tc, ma = (4, x, -y, az) if z > 0 else (5, -x, -y, az)
    return face, 0.5 * (sc / ma + 1.0), 0.5 * (tc / ma + 1.0)


def test_cubemap_directions_unit_and_face_order():
    size = 5
    dirs = rp.cubemap_directions(size)
    assert dirs.shape == (6, size, size, 3)
    assert np.allclose(np.linalg.norm(dirs, axis=-1), 1.0, atol=1e-15)
    axes = np.array([[1, 0, 0], [-1, 0, 0], [0, 1, 0], [0, -1, 0], [0, 0, 1], [0, 0, -1]], dtype=float)
    assert rp.CUBE_FACES == ("+X", "-X", "+Y", "-Y", "+Z", "-Z")
    for f in range(6):
        assert np.allclose(dirs[f, size // 2, size // 2], axes[f], atol=1e-15)      # face centre
        # every texel of face f has f's axis as its major axis
        assert np.all(dirs[f] @ axes[f] >= np.max(np.abs(dirs[f]), axis=-1) - 1e-15)
    # orientation: every texel centre maps back to its own (face, row, column) under GL's table
    for f, j, i in np.ndindex(6, size, size):
        face, s, t = gl_face_select(dirs[f, j, i])
        assert face == f
        assert s == pytest.approx((i + 0.5) / size, abs=1e-12)
        assert t == pytest.approx((j + 0.5) / size, abs=1e-12)
    # even size: no texel on an axis, directions all distinct
    d4 = rp.cubemap_directions(4).reshape(-1, 3)
    assert len(np.unique(np.round(d4, 12), axis=0)) == 6 * 16


@pytest.mark.parametrize("size", [1, 2, 3, 8, 64, 257])
def test_cubemap_solid_angles_sum_to_4pi(size):
    w = rp.cubemap_texel_solid_angles(size)
    assert w.shape == (6, size, size) and np.all(w > 0.0)
    assert abs(w.sum() - 4.0 * math.pi) <= 1e-12
    for f in range(6):
        assert abs(w[f].sum() - 4.0 * math.pi / 6.0) <= 1e-12
    # symmetric under the face's mirror symmetries
    assert np.allclose(w[0], w[0][::-1], atol=1e-15) and np.allclose(w[0], w[0].T, atol=1e-15)


def brute_solid_angle(x0, x1, y0, y1, n=2000):
    h, k = (x1 - x0) / n, (y1 - y0) / n
    x = x0 + (np.arange(n) + 0.5) * h
    y = y0 + (np.arange(n) + 0.5) * k
    xx, yy = np.meshgrid(x, y, indexing="ij")
    return np.sum(h * k / (1.0 + xx * xx + yy * yy) ** 1.5)


@pytest.mark.parametrize("size", [4, 16])
def test_cubemap_solid_angles_match_brute_force(size):
    w = rp.cubemap_texel_solid_angles(size)
    e = np.arange(size + 1) / size * 2.0 - 1.0
    corner = brute_solid_angle(e[0], e[1], e[0], e[1])
    assert w[3, 0, 0] == pytest.approx(corner, rel=1e-6)
    mid = size // 2
    centre = brute_solid_angle(e[mid], e[mid + 1], e[mid - 1], e[mid])
    assert w[1, mid - 1, mid] == pytest.approx(centre, rel=1e-6)
    # corner texels are smaller than centre ones (the cube's distortion), by ~ (1 + 2)^-1.5 at large sizes
    assert w[0, 0, 0] < w[0, mid, mid]


def test_solid_angle_weighted_directions_integrate_the_sphere():
    """Sum of Omega dir ~ 0 and Sum of Omega z^2 ~ 4 pi / 3 (texel-centre quadrature)."""
    size = 64
    dirs = rp.cubemap_directions(size)
    w = rp.cubemap_texel_solid_angles(size)
    assert np.allclose(np.einsum("fij,fijk->k", w, dirs), 0.0, atol=1e-12)
    assert np.einsum("fij,fij->", w, dirs[..., 2] ** 2) == pytest.approx(4.0 * math.pi / 3.0, rel=1e-3)


def test_equirect_round_trip():
    d = rp.equirect_directions(64, 32)
    assert d.shape == (32, 64, 3)
    np.testing.assert_allclose(np.linalg.norm(d, axis=-1), 1.0)
    np.testing.assert_allclose(d[16, 32], [0.0, 1.0, 0.0], atol=0.1)        # centre looks north
    img = np.random.default_rng(0).uniform(size=(32, 64, 3))
    np.testing.assert_allclose(rp.sample_equirect(img, d), img, atol=1e-12)  # pixel centres exact
    # a smooth function is interpolated closely between pixel centres
    f = lambda v: np.stack([v[..., 0], v[..., 1] ** 2, 0.5 + v[..., 2]], -1)   # noqa: E731
    big = f(rp.equirect_directions(256, 128))
    cube = rp.cubemap_directions(8)
    np.testing.assert_allclose(rp.sample_equirect(big, cube), f(cube), atol=2e-3)


def test_sample_cubemap_inverts_cubemap_directions():
    size = 8
    d = rp.cubemap_directions(size)
    cube = np.random.default_rng(4).uniform(size=(6, size, size, 3))
    np.testing.assert_allclose(rp.sample_cubemap(cube, d), cube, atol=1e-12)     # texel centres exact
    f = lambda v: np.stack([v[..., 0] + 2.0, v[..., 1] ** 2, 1.0 + 0.5 * v[..., 2]], -1)   # noqa: E731
    fine = f(rp.cubemap_directions(64))
    q = np.random.default_rng(5).normal(size=(500, 3))
    np.testing.assert_allclose(rp.sample_cubemap(fine, q), f(q / np.linalg.norm(q, axis=1, keepdims=True)),
                               atol=0.02)


# ---------------------------------------------------------------- the engine's prefiltered atlas


def _cube_probe(size, s_fn, l_fn, m_fn):
    d = rp.cubemap_directions(size)
    return rp.encode(s_fn(d), l_fn(d), m_fn(d))


def test_engine_atlas_of_a_uniform_probe_relights_exactly_at_every_roughness():
    """S_n, L constant and no sky: every level of every texel is A D_r + B exactly (a prefilter
    of a constant is the constant; the 5-channel code is exact for proportional S, L)."""
    s = np.array([0.3, 0.5, 0.7])
    key, ratio, mask = _cube_probe(8, lambda d: np.broadcast_to(s, d.shape), lambda d: np.broadcast_to(0.4 * s, d.shape),
                                   lambda d: np.zeros(d.shape[:-1]))
    atlas = rp.engine_atlas(key, ratio, mask, samples=16)
    g = rng()
    dirs = g.normal(size=(500, 3))
    d_r = np.array([2.0, 1.5, 0.5])
    k_r = g.uniform(0, 9, (500, 3))
    for rough in (0.0, 0.13, 0.5, 0.91, 1.0):
        got = rp.engine_probe_radiance(atlas, dirs / np.linalg.norm(dirs, axis=1, keepdims=True), rough, d_r, k_r)
        np.testing.assert_allclose(got, np.broadcast_to(s * d_r + 0.4 * s, got.shape), rtol=1e-12)


def test_engine_atlas_all_sky_shows_the_live_sky():
    key, ratio, mask = _cube_probe(8, lambda d: np.zeros(d.shape), lambda d: np.zeros(d.shape),
                                   lambda d: np.ones(d.shape[:-1]))
    atlas = rp.engine_atlas(key, ratio, mask, samples=16)
    g = rng()
    dirs = g.normal(size=(300, 3))
    k_r = g.uniform(0, 9, (300, 3))
    got = rp.engine_probe_radiance(atlas, dirs / np.linalg.norm(dirs, axis=1, keepdims=True), 0.4, (1.0, 2.0, 3.0), k_r)
    np.testing.assert_allclose(got, k_r, rtol=1e-12)


def test_engine_atlas_roughness_zero_is_the_probe_and_rougher_levels_blur_it():
    """Roughness 0: the relit reflection equals recombine() of the cube along the same direction
    (up to the resampling of a smooth probe); a higher roughness keeps the mean over the sphere
    (within a few %: the GGX lobe is normalised) but flattens the contrast of a sharp feature."""
    lobe = np.array([0.0, 0.6, 0.8])

    def s_fn(d):
        return np.exp(8.0 * (d @ lobe - 1.0))[..., None] * np.array([1.0, 0.8, 0.6]) + 0.05
    key, ratio, mask = _cube_probe(32, s_fn, lambda d: 0.2 * s_fn(d), lambda d: (d[..., 2] > 0.95).astype(float))
    atlas = rp.engine_atlas(key, ratio, mask, samples=64)
    g = rng()
    dirs = g.normal(size=(4000, 3))
    dirs /= np.linalg.norm(dirs, axis=1, keepdims=True)
    d_r, k_r = np.array([1.2, 1.0, 0.8]), np.full((4000, 3), 0.5)
    want = rp.recombine(*[rp.sample_cubemap(np.concatenate([key, ratio[..., None], mask[..., None]], -1), dirs)[..., i]
                          for i in (slice(0, 3), 3, 4)], d_r, k_r)
    got = rp.engine_probe_radiance(atlas, dirs, 0.0, d_r, k_r)
    err = np.abs(got - want) / np.max(want)
    assert np.percentile(err, 95) < 0.02, np.percentile(err, 95)
    peak0 = rp.engine_probe_radiance(atlas, lobe[None], 0.0, d_r, k_r[:1])[0]
    peak6 = rp.engine_probe_radiance(atlas, lobe[None], 0.6, d_r, k_r[:1])[0]
    assert peak6[0] < 0.7 * peak0[0]
    m0 = rp.engine_probe_radiance(atlas, dirs, 0.0, d_r, k_r).mean(0)
    m6 = rp.engine_probe_radiance(atlas, dirs, 0.6, d_r, k_r).mean(0)
    np.testing.assert_allclose(m6, m0, rtol=0.06)


def test_engine_reflection_blends_probes_by_priority_over_the_fallback():
    key, ratio, mask = _cube_probe(8, lambda d: np.ones(d.shape), lambda d: np.zeros(d.shape),
                                   lambda d: np.zeros(d.shape[:-1]))
    atlas = rp.engine_atlas(key, ratio, mask, samples=8)
    key2, ratio2, mask2 = _cube_probe(8, lambda d: np.zeros(d.shape), lambda d: np.full(d.shape, 3.0),
                                      lambda d: np.zeros(d.shape[:-1]))
    atlas2 = rp.engine_atlas(key2, ratio2, mask2, samples=8)
    small = dict(atlas=atlas, box_min=(-1, -1, -1), box_max=(1, 1, 1), fade=0.5, centre=(0, 0, 0))
    big = dict(atlas=atlas2, box_min=(-4, -4, -4), box_max=(4, 4, 4), fade=1.0, centre=(0, 0, 0))
    pts = np.array([[0, 0, 0], [1, 0, 0], [1.25, 0, 0], [2, 0, 0], [4, 0, 0], [4.5, 0, 0], [9, 0, 0]], float)
    r = np.tile([0.0, 0.0, 1.0], (len(pts), 1))
    d_r = np.array([2.0, 2.0, 2.0])
    fb = np.full((len(pts), 3), 10.0)
    got = rp.engine_reflection([small, big], pts, r, 0.2, d_r, np.zeros((len(pts), 3)), fb)[:, 0]
    # centre and the small box's face: the small probe (S_n D_r = 2); half its fade outside: half
    # small, half of the rest big (3); 2 m: the big one alone (and on its face at 4 m); half its
    # fade outside it: half big, half fallback; 9 m: the fallback
    np.testing.assert_allclose(got, [2.0, 2.0, 0.5 * 2 + 0.5 * 3, 3.0, 3.0, 0.5 * 3 + 0.5 * 10, 10.0], rtol=1e-12)


def test_influence_weight_is_one_on_the_box_and_fades_outside():
    lo, hi = np.array([-1.0, -2.0, 0.0]), np.array([1.0, 2.0, 3.0])
    p = np.array([[0, 0, 0], [1, 2, 3], [1.5, 0, 1], [1.3, 2.4, 1], [3, 0, 0], [0, 0, -0.1]], float)
    np.testing.assert_allclose(rp.influence_weight(p, lo, hi, 1.0), [1, 1, 0.5, 0.5, 0, 0.9], rtol=1e-12)
    np.testing.assert_array_equal(rp.influence_weight(p, lo, hi, 0.0), [1, 1, 0, 0, 0, 0])


def test_pack_engine_buffer_layout():
    probes = [dict(box_min=(-1, -2, -3), box_max=(1, 2, 3), fade=0.25, centre=(0.1, 0.2, 0.3)),
              dict(box_min=(0, 0, 0), box_max=(5, 5, 5), fade=(0.5, 0.5, 0.5), centre=(2, 2, 2))]
    rows = rp.pack_engine_buffer(probes, (0.5, 0.6, 0.7))
    assert rows.dtype == np.float32 and rows.shape == (2 + 3 * 2, 4)
    assert rows[0, 0] == 2
    np.testing.assert_allclose(rows[1, :3], (0.5, 0.6, 0.7), rtol=1e-7)
    np.testing.assert_allclose(rows[2], (-1, -2, -3, 0.25))
    np.testing.assert_allclose(rows[3], (1, 2, 3, 1))
    np.testing.assert_allclose(rows[6], (5, 5, 5, 257))
    np.testing.assert_allclose(rows[7, :3], (2, 2, 2))
    assert rp.pack_engine_buffer([], (1, 1, 1))[0, 0] == 0
    probes[0]["atlas"] = np.full((256, 192, 4), 1.0)
    probes[1]["atlas"] = np.full((256, 192, 4), 2.0)
    tex = rp.engine_texture(probes, (0.5, 0.6, 0.7))
    assert tex.shape == (513, 192, 4)
    np.testing.assert_array_equal(tex[0, :8], rows)
    assert (tex[0, 8:] == 0).all() and (tex[1:257] == 1).all() and (tex[257:] == 2).all()
