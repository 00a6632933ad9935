"""shaders_glsl/probe_lib.glsl against core.probe_grid on llvmpipe: several grids (rotated, scaled,
terrain-following, overlapping with different priorities) packed by core.probe_grid.pack_probe_buffer
as the engine uploads them, their blended irradiance over the sky at points inside, in the fade
margins and outside, for random normals (float32 on the GPU vs float64 numpy: relative error
<= 1e-5 of the peak), and the covered weight sum w."""
import os

import gpu
import numpy as np
import pytest

from bl_ext.user_default.firmament.addon.engine import shaders
from bl_ext.user_default.firmament.addon.engine.resources import storage_buffer
from bl_ext.user_default.firmament.core import probe_grid

GLSL_TEST_DIR = os.path.join(os.path.dirname(os.path.abspath(__file__)), "glsl")


def texture(rgb_rows):
    """(H, W, 3) float -> an RGBA32F texture, texel (x, y) = rgb_rows[y, x]."""
    a = np.asarray(rgb_rows, np.float32)
    rgba = np.concatenate([a, np.ones(a.shape[:2] + (1,), np.float32)], -1)
    buf = gpu.types.Buffer("FLOAT", rgba.size, np.ascontiguousarray(rgba).ravel())
    return gpu.types.GPUTexture((a.shape[1], a.shape[0]), format="RGBA32F", data=buf)


def _grid(rng, res, angle, scale, centre, priority, terrain, fade):
    m = np.eye(4)
    c, s = np.cos(angle), np.sin(angle)
    m[:3, :3] = np.array([[c, -s, 0], [s, c, 0], [0, 0, 1]]) @ np.diag(scale)
    m[:3, 3] = centre
    local = rng.normal(size=(*res, 9, 3)) * 0.3
    local[..., 0, :] += 2.0
    transfer = rng.normal(size=(*res, 9, 9)) * 0.05
    transfer[..., 0, 0] += 0.5
    heights = rng.uniform(-0.6, 0.6, res[:2]) if terrain else None
    return probe_grid.ProbeGrid(resolution=res, matrix_world=m, priority=priority, fade=fade, local=local,
                                transfer=transfer, column_heights=heights)


def _run(grids, sky, pts, nrm):
    probes = [probe_grid.probe_sh(g, sky) for g in grids]
    buf = probe_grid.pack_probe_buffer(grids, probes)
    desc = shaders.fullscreen_desc(
        "probe_grid_test", "probe_grid_test_frag.glsl", include_dirs=(GLSL_TEST_DIR,),
        samplers=((0, "FLOAT_2D", "points"),),
        storage_bufs=((0, "vec4", "probe_buf[]", ("READ",)), (1, "vec4", "sky_sh_buf[]", ("READ",))))
    shader = shaders.load_shader(desc)
    n_pts = len(pts)
    target = gpu.types.GPUTexture((n_pts, 1), format="RGBA32F")
    fb = gpu.types.GPUFrameBuffer(color_slots=(target,))
    with fb.bind():
        fb.clear(color=(0, 0, 0, 0))
        sky4 = np.concatenate([sky, np.ones((9, 1))], 1)
        shaders.draw_fullscreen(shader, {"points": texture(np.stack([pts, nrm]))}, None,
                                {"probe_buf": storage_buffer(buf), "sky_sh_buf": storage_buffer(sky4)})
        out = fb.read_color(0, 0, n_pts, 1, 4, 0, "FLOAT")
    got = np.array(out.to_list(), np.float32).reshape(n_pts, 4)
    want = probe_grid.irradiance(grids, pts, nrm, sky, probes=probes)
    covered = probe_grid.grid_weights(grids, pts).sum(0) if grids else np.zeros(n_pts)
    return got, want, covered


@pytest.mark.parametrize("terrain", [False, True])
def test_probe_grids_glsl_match_numpy(terrain):
    rng = np.random.default_rng(11)
    sky = rng.normal(size=(9, 3)) * 0.2
    sky[0] = (3.0, 3.2, 3.6)
    # a low-priority big grid, a high-priority small one overlapping it (listed first: the packing
    # sorts them), a third elsewhere
    grids = [_grid(rng, (3, 4, 2), 0.3, (1.0, 0.8, 0.7), (0.8, -0.6, 1.2), 5, terrain, (0.3, 0.2, 0.25)),
             _grid(rng, (4, 3, 3), 0.6, (2.0, 1.5, 1.0), (0.5, -1.0, 1.0), 0, False, (0.2, 0.3, 0.25)),
             _grid(rng, (2, 2, 2), -1.1, (0.7, 0.7, 0.7), (-2.5, 1.5, 0.6), 2, terrain, (0.5, 0.5, 0.5))]
    n_pts = 1024
    centres = np.array([g.matrix_world[:3, 3] for g in grids])
    pts = centres[rng.integers(0, 3, n_pts)] + rng.uniform(-2.5, 2.5, (n_pts, 3))
    nrm = rng.normal(size=(n_pts, 3))
    nrm /= np.linalg.norm(nrm, axis=1, keepdims=True)
    got, want, covered = _run(grids, sky, pts, nrm)
    w = probe_grid.grid_weights(grids, pts)
    # every case is sampled: outside all, in a fade margin, fully inside, two grids blended
    assert (covered == 0).sum() > 20 and ((covered > 0) & (covered < 1)).sum() > 20 and (covered == 1).sum() > 20
    assert ((w[0] > 0) & (w[1] > 0)).sum() > 10
    err = np.abs(got[:, :3] - want).max() / np.abs(want).max()
    assert err < 1e-5, err
    assert np.abs(got[:, 3] - covered).max() < 1e-5


def test_no_grid_is_the_sky():
    rng = np.random.default_rng(3)
    sky = rng.normal(size=(9, 3)) * 0.2
    sky[0] = (1.0, 2.0, 3.0)
    pts = rng.normal(size=(64, 3))
    nrm = rng.normal(size=(64, 3))
    nrm /= np.linalg.norm(nrm, axis=1, keepdims=True)
    got, want, _ = _run([], sky, pts, nrm)
    assert np.abs(got[:, :3] - want).max() / np.abs(want).max() < 1e-5
    assert np.all(got[:, 3] == 0.0)
