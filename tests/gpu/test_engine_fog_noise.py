"""The froxel fog's noise and wind (issue 15 item 1: "3D noise with wind animation from the wind offset
of the frame"): the engine's froxel extinction, read back from its froxel texture, against
core.fog.fog_extinction at the froxel centres, at two frames 2 s apart under a 6 m/s ground wind
(the field moves about 12 m between them); the numpy field of the one frame does not fit the other's
(the wind is what moved it)."""
import math

import bpy
import numpy as np

import test_engine_fog as tef
from bl_ext.user_default.firmament.addon.engine import pipeline, sync
from bl_ext.user_default.firmament.core import cloud_noise, fog

W, H = 96, 54


def _froxels(scene):
    """(extinction per metre (slices, rows, columns), world centres (..., 3), FogParams) of a frame."""
    depsgraph = bpy.context.evaluated_depsgraph_get()
    cam = sync.camera_from_object(scene.camera.evaluated_get(depsgraph), depsgraph, W, H)
    data = sync.SceneSync().sync(depsgraph, cam)
    pipe = pipeline.Pipeline(pipeline.Settings(taa=False, samples=1))
    pipe.render_frame(data, W, H)
    fp = pipe.pass_named("fog")
    grid, tex = fp.grid, fp.froxel_texture()
    a = np.array(tex.read().to_list(), np.float32).reshape(grid.slices, grid.height, grid.width, 4)
    inv_proj, inv_view = np.linalg.inv(cam.proj), np.linalg.inv(cam.view)
    u = (np.arange(grid.width) + 0.5) / grid.width
    v = (np.arange(grid.height) + 0.5) / grid.height
    d = grid.depth_of_slice(np.arange(grid.slices) + 0.5)
    uu, vv = np.meshgrid(u, v)

    def view_point(z_ndc):
        h = np.stack([uu * 2 - 1, vv * 2 - 1, np.full_like(uu, z_ndc), np.ones_like(uu)], -1) @ inv_proj.T
        return h[..., :3] / h[..., 3:]
    near, far = view_point(-1.0), view_point(1.0)
    t = (d[:, None, None] + near[None, ..., 2]) / (near[None, ..., 2] - far[None, ..., 2])
    pv = near[None] + t[..., None] * (far - near)[None]
    pw = pv @ inv_view[:3, :3].T + inv_view[:3, 3]
    stretch = np.linalg.norm(pw - cam.position, axis=-1) / d[:, None, None]
    return a[..., 3] / stretch, pw, fp.params


def test_the_froxels_density_is_the_noise_blown_by_the_wind():
    scene, *_ = tef._scene(0.03, 0.3)
    o = scene.firmament.overrides
    o.use_vollight_fog_noise, o.vollight_fog_noise = True, 0.8
    o.use_vollight_fog_noise_size, o.vollight_fog_noise_size = True, 20.0
    o.use_wind_speed, o.wind_speed = True, 6.0
    o.use_wind_direction, o.wind_direction = True, math.radians(90.0)     # from the east (an ANGLE: radians)
    scene.render.fps, scene.render.fps_base = 24, 1.0
    noise = cloud_noise.load_cloud_noise()
    fields = []
    for frame in (1, 49):
        scene.frame_set(frame)
        got, pts, params = _froxels(scene)
        want = fog.fog_extinction(pts, params, noise)
        fields.append((got, pts, params, want))
        err = np.abs(got - want).max() / want.max()
        print(f"frame {frame}: wind offset {params.wind[0]:.2f}, {params.wind[1]:.2f} m; froxel extinction vs numpy: "
              f"max error {err:.2e} of the peak; noise range {want.min():.4f}..{want.max():.4f} /m")
        assert abs(params.noise_amount - 0.8) < 1e-6 and want.std() > 0.2 * want.mean()      # a patchy fog
        assert err <= 1e-4, err
    (_, pts1, p1, w1), (g2, _, p2, w2) = fields
    moved = np.hypot(p2.wind[0] - p1.wind[0], p2.wind[1] - p1.wind[1])
    stale = np.abs(g2 - fog.fog_extinction(pts1, p1, noise)).max() / w2.max()
    print(f"the wind moved the fog {moved:.2f} m in 2 s; frame 49's froxels against frame 1's field: {stale:.2f} of the peak")
    assert 10.0 < moved < 14.0                          # ~6 m/s for 2 s (the gust adds a little)
    assert p2.wind[0] - p1.wind[0] < -10.0              # from the east: the air moved west
    assert stale > 0.1
