"""shaders_glsl/fog_lib.glsl against core/fog.py on llvmpipe (issue 15's froxel model): random
height fogs (density, falloff, base height, anisotropy), suns, views and depths, froxel grids of
every slice distribution; the GLSL integrates each view's column slice by slice and reads it at a
depth between two boundaries, as the engine's froxel lookup will; numpy does the same with
core.fog.integrate and core.fog.apply (float32 on the GPU: error <= 1e-4 of the peak)."""
import os

import gpu
import numpy as np

from bl_ext.user_default.firmament.addon.engine import shaders
from bl_ext.user_default.firmament.addon.engine.gpu_scene import float_texture
from bl_ext.user_default.firmament.core import fog

GLSL_TEST_DIR = os.path.join(os.path.dirname(os.path.abspath(__file__)), "glsl")


def _draw_points(name, frag, table):
    """Draw test shader `frag` over one row of len(table[0]) pixels reading `table` as texture
    `points`; (n, 4) float32 read back."""
    n = table.shape[1]
    desc = shaders.fullscreen_desc(name, frag, include_dirs=(GLSL_TEST_DIR,), samplers=((0, "FLOAT_2D", "points"),))
    target = gpu.types.GPUTexture((n, 1), format="RGBA32F")
    fb = gpu.types.GPUFrameBuffer(color_slots=(target,))
    with fb.bind():
        fb.clear(color=(0, 0, 0, 0))
        shaders.draw_fullscreen(shaders.load_shader(desc), {"points": float_texture(table)}, None, None)
        return np.array(fb.read_color(0, 0, n, 1, 4, 0, "FLOAT").to_list(), np.float32).reshape(n, 4)


def test_fog_glsl_matches_numpy():
    rng = np.random.default_rng(5)
    n = 1024
    density = rng.uniform(0.0, 0.08, n)
    falloff = rng.uniform(0.0, 0.2, n)
    base = rng.uniform(-5.0, 10.0, n)
    g = rng.uniform(-0.3, 0.9, n)
    sun = rng.uniform(0.5, 4.0, (n, 3))
    cos = rng.uniform(-1.0, 1.0, n)
    depth = rng.uniform(0.0, 120.0, n)
    cam_z = rng.uniform(0.0, 20.0, n)
    view_z = rng.uniform(-0.3, 0.5, n)
    albedo = rng.uniform(0.5, 1.0, n)
    surface = rng.uniform(0.0, 1.0, (n, 3))
    grids = [fog.FroxelGrid(slices=64, near=0.5, far=100.0, distribution=d) for d in (0.0, 0.5, 1.0)]
    which = rng.integers(0, 3, n)
    table = np.zeros((5, n, 4))
    table[0] = np.stack([density, falloff, base, g], -1)
    table[1, :, :3], table[1, :, 3] = sun, cos
    table[2] = np.stack([depth, cam_z, view_z, albedo], -1)
    table[3, :, :3] = surface
    table[4] = [[grids[w].near, grids[w].far, grids[w].distribution, grids[w].slices] for w in which]
    desc = shaders.fullscreen_desc("fog_test", "fog_test_frag.glsl", include_dirs=(GLSL_TEST_DIR,),
                                   samplers=((0, "FLOAT_2D", "points"),))
    shader = shaders.load_shader(desc)
    target = gpu.types.GPUTexture((n, 1), format="RGBA32F")
    fb = gpu.types.GPUFrameBuffer(color_slots=(target,))
    with fb.bind():
        fb.clear(color=(0, 0, 0, 0))
        shaders.draw_fullscreen(shader, {"points": float_texture(table)}, None, None)
        out = fb.read_color(0, 0, n, 1, 4, 0, "FLOAT")
    got = np.array(out.to_list(), np.float32).reshape(n, 4)
    t32 = table.astype(np.float32).astype(np.float64)
    want = np.zeros((n, 3))
    want_t = np.zeros(n)
    for k in range(n):
        grid = grids[which[k]]
        b = grid.boundaries()
        mid = 0.5 * (b[:-1] + b[1:])
        st = fog.height_fog_extinction(t32[2, k, 1] + t32[2, k, 2] * mid, t32[0, k, 0], t32[0, k, 1], t32[0, k, 2])
        p = fog.phase_hg(t32[1, k, 3], t32[0, k, 3])
        ls = (t32[2, k, 3] * st * p)[:, None] * t32[1, k, :3]
        sc, tr = fog.integrate(st, ls, np.diff(b))
        want[k] = fog.apply(t32[3, k, :3], t32[2, k, 0], grid, sc, tr)
        s = grid.slice_of_depth(t32[2, k, 0])
        i = min(int(np.floor(s)), grid.slices - 1)
        want_t[k] = tr[i] + (tr[i + 1] - tr[i]) * (s - i)
    err = np.abs(got[:, :3] - want).max(1) / want.max()
    print(f"fog GLSL vs numpy: max error {err.max():.2e} of the peak, transmittance {np.abs(got[:, 3] - want_t).max():.2e}")
    assert (density > 0.03).sum() > 100 and (want_t < 0.5).sum() > 50      # thick fog is in the sample
    assert err.max() <= 1e-4, err.max()
    np.testing.assert_allclose(got[:, 3], want_t, atol=1e-4)


def test_fog_optical_depth_glsl_matches_numpy():
    """fog_lib's fog_height_optical_depth (a local lamp's light dimmed on its way to a froxel) against
    core.fog.height_fog_optical_depth over random segments: level, steep, crossing the base height."""
    rng = np.random.default_rng(9)
    n = 2048
    p0 = rng.uniform([-50, -50, -10], [50, 50, 60], (n, 3))
    p1 = p0 + rng.normal(0.0, 20.0, (n, 3))
    p1[: n // 8, 2] = p0[: n // 8, 2]                          # level segments
    p1[n // 8: n // 4, 2] = p0[n // 8: n // 4, 2] + rng.uniform(-1e-4, 1e-4, n // 8)
    density = rng.uniform(0.0, 0.08, n)
    falloff = rng.uniform(0.0, 0.3, n)
    base = rng.uniform(-5.0, 20.0, n)
    table = np.zeros((3, n, 4))
    table[0, :, :3], table[0, :, 3] = p0, density
    table[1, :, :3], table[1, :, 3] = p1, falloff
    table[2, :, 0] = base
    got = _draw_points("fog_tau_test", "fog_tau_test_frag.glsl", table)[:, 0]
    t32 = table.astype(np.float32).astype(np.float64)
    want = np.array([fog.height_fog_optical_depth(t32[0, k, :3], t32[1, k, :3], t32[0, k, 3], t32[1, k, 3],
                                                  t32[2, k, 0]) for k in range(n)])
    err = np.abs(got - want) / np.maximum(want, 1e-3)
    print(f"fog optical depth GLSL vs numpy: max relative error {err.max():.2e}")
    assert want.max() > 1.0 and (want > 0.1).sum() > n // 2
    assert err.max() <= 1e-4, err.max()


def test_far_fog_glsl_matches_numpy():
    """far_fog_lib's closed-form optical depth (the engine's far-fog pass) against core.far_fog at
    random rays (level ones included: the horizon), distances (the sky too) and parameters, with the
    values as the pass sends them (addon/engine/passes/far_fog.push_constants)."""
    from bl_ext.user_default.firmament.addon.engine.passes import far_fog as far_fog_pass
    from bl_ext.user_default.firmament.core import far_fog
    rng = np.random.default_rng(21)
    n = 2048
    table = np.zeros((4, n, 4))
    params, cams = [], []
    for k in range(n):
        znear = rng.uniform(0.0, 300.0)
        p = far_fog.FarFogParams(extinction=rng.uniform(0.01, 20.0), thickness=rng.choice([0.5, 50.0, 300.0, 2000.0]),
                                 height_decay=rng.uniform(0.0, 2.0), znear=znear, zfar=znear + rng.uniform(50, 8000),
                                 distance_decay=10 ** rng.uniform(-3, -0.5), depth_decay=rng.uniform(0, 3),
                                 bottom_height=rng.uniform(-150, 100), camera_relative=bool(rng.integers(0, 2)))
        cam_z = rng.uniform(-50.0, 200.0)
        d = rng.normal(size=3)
        if k % 4 == 0:
            d[2] = rng.uniform(-0.02, 0.02)
        d /= np.linalg.norm(d)
        dist = 1e30 if k % 3 == 0 else rng.uniform(0.0, 10000.0)
        push = far_fog_pass.push_constants(p, (0.0, 0.0, 0.0), cam_z)
        table[0, k] = (*d, dist)
        table[1, k], table[2, k] = push["u_ff0"], push["u_ff1"]
        table[3, k, 0] = cam_z
        params.append(p)
        cams.append(cam_z)
    got = _draw_points("far_fog_test", "far_fog_test_frag.glsl", table)
    want = np.array([far_fog.optical_depth(np.array([0.0, 0.0, cams[k]]), table[0, k, :3],
                                           np.inf if table[0, k, 3] >= 1e30 else table[0, k, 3], params[k])
                     for k in range(n)])
    t_err = np.abs(got[:, 1] - np.exp(-want))
    rel = np.abs(got[:, 0] - want) / np.maximum(want, 1e-3)
    print(f"far fog GLSL vs numpy: transmittance max error {t_err.max():.2e}, optical depth max relative {rel.max():.2e}")
    assert (want > 0.5).sum() > n // 10 and (want > 1e-4).sum() > n // 2      # real fog in the sample
    assert t_err.max() <= 2e-5, t_err.max()
    # float32: the ramp's two exponentials cancel near the start distance (tau = their difference);
    # measured 4.0e-3 of a small tau, 1.8e-5 of transmittance
    assert rel.max() <= 1e-2, rel.max()


def test_fog_volumes_glsl_match_numpy():
    """fog_lib's fog_volume_media and fog_volume_optical_depth (the engine's fog boxes) against
    core.fog at random points and rays around three overlapping boxes: rotated, mirrored, faded."""
    rng = np.random.default_rng(21)
    vols = []
    for k in range(3):
        m = np.eye(4)
        a = rng.uniform(0, 2 * np.pi)
        rot = np.array([[np.cos(a), -np.sin(a), 0], [np.sin(a), np.cos(a), 0], [0, 0, 1.0]])
        m[:3, :3] = rot @ np.diag(rng.uniform(1.0, 5.0, 3) * (-1.0 if k == 1 else 1.0, 1.0, 1.0))
        m[:3, 3] = rng.uniform(-2.0, 2.0, 3)
        vols.append(fog.FogVolume(matrix_world=m, density=rng.uniform(0.05, 0.5), colour=tuple(rng.uniform(0, 1, 3)),
                                  fade=(0.0, 0.3, 1.0)[k], anisotropy=rng.uniform(-0.5, 0.8)))
    packed, _ = fog.pack_volumes(vols)
    n = 2048
    p = rng.uniform(-7.0, 7.0, (n, 3))
    d = rng.normal(size=(n, 3))
    d /= np.linalg.norm(d, axis=-1, keepdims=True)
    length = np.where(rng.uniform(size=n) < 0.5, rng.uniform(0.1, 20.0, n), 1e30)
    table = np.zeros((2, n, 4))
    table[0, :, :3] = p
    table[1, :, :3], table[1, :, 3] = d, length
    desc = shaders.fullscreen_desc("fog_volume_test", "fog_volume_test_frag.glsl", include_dirs=(GLSL_TEST_DIR,),
                                   samplers=((0, "FLOAT_2D", "points"), (1, "FLOAT_2D", "vols")),
                                   push_constants=(("INT", "u_count"),))
    target = gpu.types.GPUTexture((n, 2), format="RGBA32F")
    fb = gpu.types.GPUFrameBuffer(color_slots=(target,))
    with fb.bind():
        fb.clear(color=(0, 0, 0, 0))
        shaders.draw_fullscreen(shaders.load_shader(desc), {"points": float_texture(table),
                                                            "vols": float_texture(packed)},
                                {"u_count": len(packed)}, None)
        got = np.array(fb.read_color(0, 0, n, 2, 4, 0, "FLOAT").to_list(), np.float32).reshape(2, n, 4)
    t32 = table.astype(np.float32).astype(np.float64)
    st, ss, g = fog.volume_media(t32[0, :, :3], packed)
    tau = fog.volume_optical_depth(t32[0, :, :3], t32[1, :, :3], np.minimum(t32[1, :, 3], 1e30), packed)
    inside = st > 0
    print(f"fog volumes GLSL vs numpy: sigma_t {np.abs(got[0, :, 0] - st).max():.2e}, optical depth "
          f"{np.abs(got[0, :, 2] - tau).max():.2e} (max {tau.max():.2f}); {inside.sum()} of {n} points in a box")
    assert inside.sum() > n // 8 and (tau > 0.5).sum() > n // 16
    np.testing.assert_allclose(got[0, :, 0], st, atol=2e-5 * st.max())
    np.testing.assert_allclose(got[1, :, :3], ss, atol=2e-5 * st.max())
    np.testing.assert_allclose(got[0, inside, 1], g[inside], atol=1e-4)
    np.testing.assert_allclose(got[0, :, 2], tau, atol=1e-4 * max(tau.max(), 1.0))
