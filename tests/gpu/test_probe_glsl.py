"""shaders_glsl/sh_lib.glsl against core.probe_grid / core.sh on llvmpipe: a grid's irradiance at
points inside, in the fade margin and outside it, for random normals (float32 on the GPU vs float64
numpy: relative error <= 1e-5 of the peak)."""
import os

import gpu
import numpy as np
import pytest

from bl_ext.user_default.firmament.addon.engine import shaders
from bl_ext.user_default.firmament.core import probe_grid, sh

GLSL_TEST_DIR = os.path.join(os.path.dirname(os.path.abspath(__file__)), "glsl")


def texture(rgb_rows):
    """(H, W, 3) float -> an RGBA32F texture, texel (x, y) = rgb_rows[y, x]."""
    a = np.asarray(rgb_rows, np.float32)
    rgba = np.concatenate([a, np.ones(a.shape[:2] + (1,), np.float32)], -1)
    buf = gpu.types.Buffer("FLOAT", rgba.size, np.ascontiguousarray(rgba).ravel())
    return gpu.types.GPUTexture((a.shape[1], a.shape[0]), format="RGBA32F", data=buf)


@pytest.mark.parametrize("terrain", [False, True])
def test_probe_grid_irradiance_glsl_matches_numpy(terrain):
    rng = np.random.default_rng(11)
    res = (3, 4, 2)
    m = np.eye(4)
    a = 0.6
    m[:3, :3] = np.array([[np.cos(a), -np.sin(a), 0], [np.sin(a), np.cos(a), 0], [0, 0, 1]]) @ np.diag([2.0, 1.5, 1.0])
    m[:3, 3] = (0.5, -1.0, 1.0)
    local = rng.normal(size=(*res, 9, 3)) * 0.3
    local[..., 0, :] += 2.0
    heights = rng.uniform(-0.6, 0.6, res[:2]) if terrain else None      # a terrain-following lattice
    grid = probe_grid.ProbeGrid(resolution=res, matrix_world=m, fade=(0.2, 0.3, 0.25), local=local,
                                column_heights=heights)
    sky = rng.normal(size=(9, 3)) * 0.2
    sky[0] = (3.0, 3.2, 3.6)
    probes_sh = probe_grid.probe_sh(grid, sky)                       # (nx, ny, nz, 9, 3) world frame
    n_pts = 256
    q = rng.uniform(-1.5, 1.5, (n_pts, 3))                          # inside, margins and outside
    if terrain:
        q[:, 2] += probe_grid.column_offset(grid, q @ m[:3, :3].T + m[:3, 3])     # around the columns
    pts = q @ m[:3, :3].T + m[:3, 3]
    nrm = rng.normal(size=(n_pts, 3))
    nrm /= np.linalg.norm(nrm, axis=1, keepdims=True)
    want = probe_grid.irradiance([grid], pts, nrm, sky, probes=[probes_sh])
    # probe rows in the shader's order: index i + nx (j + ny k)
    rows = probes_sh.transpose(2, 1, 0, 3, 4).reshape(-1, 9, 3)
    desc = shaders.fullscreen_desc(
        "probe_grid_test", "probe_grid_test_frag.glsl", include_dirs=(GLSL_TEST_DIR,),
        push_constants=(("IVEC3", "u_res"), ("MAT4", "u_world_to_grid"), ("VEC3", "u_fade"), ("INT", "u_terrain")),
        samplers=((0, "FLOAT_2D", "probes"), (1, "FLOAT_2D", "sky"), (2, "FLOAT_2D", "points"),
                  (3, "FLOAT_2D", "heights")))
    shader = shaders.load_shader(desc)
    target = gpu.types.GPUTexture((n_pts, 1), format="RGBA32F")
    fb = gpu.types.GPUFrameBuffer(color_slots=(target,))
    with fb.bind():
        fb.clear(color=(0, 0, 0, 0))
        h = heights if terrain else np.zeros(res[:2])
        h_tex = texture(np.repeat(h.T[..., None], 3, -1))                 # texel (i, j) = h[i, j]
        shaders.draw_fullscreen(shader, {"probes": texture(rows), "sky": texture(sky[None]),
                                         "points": texture(np.stack([pts, nrm])), "heights": h_tex},
                                {"u_res": res, "u_world_to_grid": np.linalg.inv(m), "u_fade": grid.fade,
                                 "u_terrain": int(terrain)})
        buf = fb.read_color(0, 0, n_pts, 1, 4, 0, "FLOAT")
    got = np.array(buf.to_list(), np.float32).reshape(n_pts, 4)[:, :3]
    w = probe_grid.grid_weights([grid], pts)[0]
    assert (w == 0).sum() > 20 and ((w > 0) & (w < 1)).sum() > 20 and (w == 1).sum() > 20   # all three cases
    err = np.abs(got - want).max() / np.abs(want).max()
    assert err < 1e-5, err
