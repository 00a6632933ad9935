"""The engine's GLSL functions against their numpy twins on llvmpipe: the BRDF (core.brdf), light
falloffs (core.lights), the G-buffer normal encoding (core.gbuffer), the cluster lookup
(core.clusters), the IES table lookup (core.ies) and the TAA colour clip (core.taa)."""
import math
import os

import gpu
import numpy as np
import pytest

from bl_ext.user_default.firmament.addon.engine import shaders, sync
from bl_ext.user_default.firmament.addon.engine.gpu_scene import float_texture
from bl_ext.user_default.firmament.addon.engine.resources import storage_buffer
from bl_ext.user_default.firmament.core import brdf, clusters, gbuffer, ies, lights, shadow_plan, taa

GLSL_TEST_DIR = os.path.join(os.path.dirname(os.path.abspath(__file__)), "glsl")
ROWS = 8

DESC = shaders.fullscreen_desc(
    "engine_twins_test", "engine_twins_test_frag.glsl", include_dirs=(GLSL_TEST_DIR,),
    samplers=((0, "FLOAT_2D", "inputs"), (1, "FLOAT_2D", "dfg_lut")),
    storage_bufs=((0, "vec4", "lights_buf[]", ("READ",)), (1, "float", "ies_buf[]", ("READ",)),
                  (2, "vec4", "cluster_grid_buf[]", ("READ",)), (3, "float", "cluster_items_buf[]", ("READ",))),
    push_constants=(("INT", "u_mode"), ("VEC4", "u_cluster"), ("VEC4", "u_depth_params")),
    defines=(("IES_PHI", shadow_plan.IES_PHI), ("IES_THETA", shadow_plan.IES_THETA)))


def run(mode, columns, light_rows=None, ies_table=None, cluster=(32, 1, 1, 32), depth_params=(0.1, 100, 1, 0)):
    """columns: list of up to ROWS vec4 per case -> (n_cases, 4) float32 results."""
    n = len(columns[0])
    inputs = np.zeros((ROWS, n, 4), np.float32)
    for r, col in enumerate(columns):
        col = np.asarray(col, np.float32)
        inputs[r, :, :col.shape[1]] = col
    lt = storage_buffer(light_rows if light_rows is not None else np.zeros((1, shadow_plan.LIGHT_TEXELS, 4)))
    it = storage_buffer(ies_table if ies_table is not None else np.ones((shadow_plan.IES_PHI, shadow_plan.IES_THETA)))
    dfg = brdf.dfg_table()
    dt = float_texture(np.concatenate([dfg, np.zeros(dfg.shape[:2] + (2,), np.float32)], -1))
    target = gpu.types.GPUTexture((n, 1), format="RGBA32F")
    fb = gpu.types.GPUFrameBuffer(color_slots=(target,))
    shader = shaders.load_shader(DESC)
    with fb.bind():
        fb.clear(color=(0, 0, 0, 0))
        shaders.draw_fullscreen(shader, {"inputs": float_texture(inputs), "dfg_lut": dt},
                                {"u_mode": mode, "u_cluster": cluster, "u_depth_params": depth_params},
                                {"lights_buf": lt, "ies_buf": it, "cluster_grid_buf": storage_buffer(np.zeros(4)),
                                 "cluster_items_buf": storage_buffer(np.zeros(1))})
        buf = fb.read_color(0, 0, n, 1, 4, 0, "FLOAT")
    return np.frombuffer(buf, np.float32).reshape(n, 4).copy()


def unit(rng, n):
    v = rng.normal(size=(n, 3))
    return v / np.linalg.norm(v, axis=1, keepdims=True)


def test_brdf_glsl_matches_numpy():
    rng = np.random.default_rng(3)
    n_cases = 512
    nrm = unit(rng, n_cases)
    v = unit(rng, n_cases)
    v = np.where((np.sum(v * nrm, 1) < 0)[:, None], -v, v)
    l = unit(rng, n_cases)
    l = np.where((np.sum(l * nrm, 1) < 0)[:, None], -l, l)
    base = rng.uniform(0, 1, (n_cases, 3))
    metallic = rng.uniform(0, 1, n_cases)
    rough = rng.uniform(0, 1, n_cases)
    spec = rng.uniform(0, 1, n_cases)
    ior = rng.uniform(1.1, 2.0, n_cases)
    trans = rng.uniform(0, 1, n_cases)
    # a quarter of the cases near the mirror direction of smooth surfaces: the sharp highlights
    k = n_cases // 4
    mirror = 2 * np.sum(nrm[:k] * v[:k], 1)[:, None] * nrm[:k] - v[:k]
    l[:k] = mirror + rng.normal(0, 0.02, (k, 3))
    l[:k] /= np.linalg.norm(l[:k], axis=1, keepdims=True)
    rough[:k] = rng.uniform(0.05, 0.25, k)
    # the reference sees the float32 inputs the shader sees (GGX at alpha ~ 0.003 amplifies a 1e-7
    # change of n.h to 1e-3)
    nrm, v, l = (a.astype(np.float32).astype(np.float64) for a in (nrm, v, l))
    ms = (rng.uniform(0, 1, n_cases) < 0.5).astype(float)      # half with Multiscatter GGX's compensation
    want = brdf.brdf(nrm, v, l, base, metallic, rough, spec, ior, trans, multiscatter=ms > 0.5)
    f0 = brdf.dielectric_f0(spec, ior)
    got = run(0, [np.c_[nrm, np.zeros(n_cases)], np.c_[v, np.zeros(n_cases)], np.c_[l, np.zeros(n_cases)],
                  np.c_[base, metallic], np.c_[rough, trans, ms, np.zeros(n_cases)], np.c_[f0, np.zeros(n_cases)]])[:, :3]
    scale = np.maximum(np.abs(want), 1e-3)
    err = np.abs(got - want) / scale
    # float32 GGX near the peak of a sharp lobe (n.h -> 1, alpha ~ 0.003: 1 - n.h^2 cancels) loses
    # digits; elsewhere the twins agree to float precision
    assert np.median(err) < 1e-5 and err[k:].max() < 1e-4 and err[:k].max() < 1e-2, \
        (np.median(err), err[k:].max(), err[:k].max())
    assert want.max() > 10.0       # sharp highlights were in the sample


def _light(kind, **kw):
    m = np.eye(4)
    a = 0.4
    m[:3, :3] = np.array([[1, 0, 0], [0, math.cos(a), -math.sin(a)], [0, math.sin(a), math.cos(a)]])
    m[:3, 3] = (0.3, -0.2, 2.0)
    d = dict(name="l", kind=kind, position=m[:3, 3].copy(), direction=-m[:3, 2], color=np.array([2.0, 1.0, 0.5]),
             matrix=m)
    d.update(kw)
    return sync.LightData(**d)


@pytest.mark.parametrize("kind, extra", [
    (sync.KIND_POINT, {}), (sync.KIND_POINT, {"radius": 0.4}), (sync.KIND_SPOT, {"spot_cos_half": math.cos(0.6), "spot_smooth": (1 - math.cos(0.6)) * 0.3}),
    (sync.KIND_AREA, {}), (sync.KIND_SUN, {})])
def test_light_falloff_glsl_matches_numpy(kind, extra):
    rng = np.random.default_rng(5)
    light = _light(kind, **extra)
    pts = rng.uniform(-3, 3, (400, 3)) * (1, 1, 0.6)
    want, to_light = lights.irradiance(kind, light.color, light.position, light.direction, pts,
                                       spot_cos_half=light.spot_cos_half, spot_smooth=light.spot_smooth,
                                       soft_radius=light.radius if kind in (0, 1) else 0.0,
                                       cull_radius=4.0 if kind != sync.KIND_SUN else np.inf)
    probe = unit(rng, len(pts))
    rows = shadow_plan.light_row(light, 4.0 if kind != sync.KIND_SUN else 1e30)[None]
    got = run(1, [np.c_[pts, np.zeros(len(pts))], np.c_[probe, np.zeros(len(pts))]], light_rows=rows)
    err = np.abs(got[:, :3] - want).max() / np.abs(want).max()
    assert err < 1e-5, err
    assert np.allclose(got[:, 3], np.sum(to_light * probe, 1), atol=1e-5)
    if kind == sync.KIND_SPOT:
        assert (want[:, 0] == 0).mean() > 0.2 and (want[:, 0] > 0).mean() > 0.05


def test_ies_lookup_glsl_matches_numpy():
    vert = np.linspace(0, 180, 19)
    horiz = np.linspace(0, 360, 9)
    th, ph = np.meshgrid(np.radians(vert), np.radians(horiz))
    cd = 500 * np.clip(np.cos(th), 0, None) ** 2 * (1.2 + np.sin(ph)) + 10
    prof = ies.parse_ies(ies.write_ies(None, vert, horiz, cd))
    table = ies.to_table(prof, n_theta=shadow_plan.IES_THETA, n_phi=shadow_plan.IES_PHI)
    d = unit(np.random.default_rng(9), 500)
    want = ies.sample_table(table, d)
    got = run(4, [np.c_[d, np.zeros(len(d))]], ies_table=table)[:, 0]
    assert np.abs(got - want).max() < 5e-4 * np.abs(want).max()      # float32 acos / atan in the shader


def test_normal_encoding_glsl_matches_numpy():
    n = unit(np.random.default_rng(1), 500)
    got = run(2, [np.c_[n, np.zeros(len(n))]])
    e = gbuffer.encode_normal(n)
    assert np.abs(got[:, :2] - e).max() < 1e-6
    assert np.abs(got[:, 2:4] - gbuffer.decode_normal(e)[:, :2]).max() < 1e-5
    assert np.abs(gbuffer.decode_normal(e) - n).max() < 1e-6


def test_cluster_lookup_glsl_matches_numpy():
    grid = clusters.make_grid(640, 360, 0.1, 500.0)
    rng = np.random.default_rng(2)
    px = rng.uniform(0, 640, 600)
    py = rng.uniform(0, 360, 600)
    d = np.exp(rng.uniform(np.log(0.05), np.log(800.0), 600))
    want = clusters.cluster_index(grid, px, py, d)
    got = run(3, [np.c_[px, py, d, np.zeros(600)]], cluster=(grid.tile_px, grid.tiles_x, grid.tiles_y, grid.slices),
              depth_params=(grid.near, grid.far, math.log(grid.far / grid.near), 0.0))
    flat = (got[:, 1] * grid.tiles_y * grid.tiles_x + got[:, 0]).astype(int)
    # a depth within float32 rounding of a slice boundary may land either side
    s = clusters.slice_of_depth(d, grid.near, grid.far)
    frac = np.log(d / grid.near) / math.log(grid.far / grid.near) * grid.slices
    near_edge = np.abs(frac - np.round(frac)) < 1e-4
    assert np.array_equal(flat[~near_edge], want[~near_edge])
    assert s.max() == grid.slices - 1 and s.min() == 0


def test_taa_clip_glsl_matches_numpy():
    rng = np.random.default_rng(4)
    lo = rng.uniform(-1, 0.5, (300, 3))
    hi = lo + rng.uniform(0, 1, (300, 3))
    hist = rng.uniform(-2, 2, (300, 3))
    want = taa.clip_to_aabb(hist, lo, hi)
    got = run(5, [np.c_[hist, np.zeros(300)], np.c_[lo, np.zeros(300)], np.c_[hi, np.zeros(300)]])[:, :3]
    assert np.abs(got - want).max() < 1e-5
    rgb = rng.uniform(0, 4, (300, 3))
    assert np.abs(run(6, [np.c_[rgb, np.zeros(300)]])[:, :3] - taa.rgb_to_ycocg(rgb)).max() < 1e-5
