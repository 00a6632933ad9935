"""shaders_glsl/reflection_probe_lib.glsl against core.reflection_probe on llvmpipe: three baked-like
probes (random smooth components with a sky mask, prefiltered by core.reflection_probe.engine_atlas,
stacked under their header by engine_texture as passes/reflections.py uploads them), overlapping with
fades, the reflection at points inside, in the fade bands and outside, along random directions
at random roughness, relit with a non-grey sky colour over a fallback (float32 on the GPU vs
float64 numpy on the same float32 texels: error <= 1e-4 of the peak), and the probes' weight."""
import os

import gpu
import numpy as np

from bl_ext.user_default.firmament.addon.engine import shaders
from bl_ext.user_default.firmament.addon.engine.gpu_scene import float_texture
from bl_ext.user_default.firmament.core import reflection_probe as rp

GLSL_TEST_DIR = os.path.join(os.path.dirname(os.path.abspath(__file__)), "glsl")


def _probe(rng, size, centre, half, fade):
    d = rp.cubemap_directions(size)
    lobes = rng.normal(size=(3, 3))
    lobes /= np.linalg.norm(lobes, axis=1, keepdims=True)
    s = sum(np.exp(6.0 * (d @ l - 1.0))[..., None] * rng.uniform(0.2, 2.0, 3) for l in lobes) + 0.05
    local = np.exp(4.0 * (d @ -lobes[0] - 1.0))[..., None] * rng.uniform(0.0, 3.0, 3)
    mask = (d[..., 2] > rng.uniform(0.3, 0.8)).astype(float)
    key, ratio, m = rp.encode(s * (1 - mask[..., None]), local * (1 - mask[..., None]), mask)
    atlas = rp.engine_atlas(key, ratio, m, samples=24).astype(np.float32).astype(np.float64)
    c = np.asarray(centre, float)
    return {"atlas": atlas, "box_min": c - half, "box_max": c + half, "fade": fade,
            "centre": c + rng.uniform(-0.3, 0.3, 3)}


def test_reflection_probes_glsl_match_numpy():
    rng = np.random.default_rng(7)
    probes = [_probe(rng, 12, (0.0, 0.0, 1.0), np.array([1.0, 1.5, 1.0]), 0.4),
              _probe(rng, 12, (0.8, 0.5, 1.2), np.array([2.5, 2.0, 1.5]), 0.8),
              _probe(rng, 12, (-4.0, 2.0, 1.0), np.array([1.0, 1.0, 1.0]), 0.0)]
    n = 2048
    centres = np.array([p["centre"] for p in probes])
    pts = centres[rng.integers(0, 3, n)] + rng.uniform(-2.0, 2.0, (n, 3))
    r = rng.normal(size=(n, 3))
    r /= np.linalg.norm(r, axis=1, keepdims=True)
    rough = rng.uniform(0.0, 1.0, n)
    rough[:200] = 0.0
    k_r = rng.uniform(0.0, 4.0, (n, 3))
    fallback = rng.uniform(0.0, 2.0, (n, 3))
    d_r = np.array([1.6, 1.1, 0.7])
    atlas_tx = float_texture(rp.engine_texture(probes, d_r))
    desc = shaders.fullscreen_desc(
        "reflection_probe_test", "reflection_probe_test_frag.glsl", include_dirs=(GLSL_TEST_DIR,),
        samplers=((0, "FLOAT_2D", "points"), (1, "FLOAT_2D", "refl_atlas")))
    shader = shaders.load_shader(desc)
    table = np.stack([pts, r, np.stack([rough, rough, rough], -1), k_r, fallback])
    target = gpu.types.GPUTexture((n, 1), format="RGBA32F")
    fb = gpu.types.GPUFrameBuffer(color_slots=(target,))
    with fb.bind():
        fb.clear(color=(0, 0, 0, 0))
        shaders.draw_fullscreen(shader, {"points": float_texture(np.concatenate([table, np.ones(table.shape[:2] + (1,))], -1)),
                                         "refl_atlas": atlas_tx}, None, None)
        out = fb.read_color(0, 0, n, 1, 4, 0, "FLOAT")
    got = np.array(out.to_list(), np.float32).reshape(n, 4)
    p32, r32 = pts.astype(np.float32).astype(float), r.astype(np.float32).astype(float)
    want = rp.engine_reflection(probes, p32, r32, rough.astype(np.float32), d_r.astype(np.float32), k_r, fallback)
    w = np.zeros(n)
    left = np.ones(n)
    for pr in probes:
        wi = rp.influence_weight(p32, pr["box_min"], pr["box_max"], pr["fade"]) * left
        w += wi
        left -= wi
    inside = w > 0.0
    assert inside.sum() > n // 4 and (~inside).sum() > 100 and ((w > 0.05) & (w < 0.95)).sum() > 100
    err = np.abs(got[:, :3] - want) / np.max(want)
    # a point a float32 ulp from a box face or a level edge may fall on the other side: allow a few
    bad = np.any(err > 1e-4, axis=1)
    print(f"reflection probes GLSL vs numpy: {inside.sum()} of {n} inside, max error {err.max():.2e} of the peak")
    assert bad.sum() <= n // 500, (bad.sum(), err.max())
    np.testing.assert_allclose(got[:, 3], w, atol=1e-4)
