"""The froxel fog's temporal side (issue 15: "temporal reprojection with jittered samples so it is
stable; on a still camera it converges"), on the light shafts of tests/gpu/test_engine_fog_shafts.py
at the talk's 12-pixel froxels, through the pipeline as the viewport drives it (the camera swapped
without a re-sync).

- Still camera: the jittered frames converge (the change one more frame makes falls as the TAA's
  running average says, 1 / n) to a different image from the unjittered frame: the jitter is live.
- A moved camera: each froxel blends over its history reprojected from the previous frame, checked
  against numpy: the froxels of a frame at camera A, the camera turned and moved, the next frame's
  froxels less their own share (a fresh frame at B) are A's froxels sampled trilinearly where each
  of B's froxel samples lay in A's grid (the jitter held fixed, so a fresh frame at B is the moved
  frame's own share).

Measured: still, the change one frame makes falls from 3.3e-5 (frame 2) to 2.4e-6 (frame 33), the
converged frame 4.6 % of the shafts' contrast from the unjittered one."""
import math

import bpy
import numpy as np

import test_engine_fog_shafts as shafts
from bl_ext.user_default.firmament.addon.engine import pipeline, sync
from bl_ext.user_default.firmament.addon.engine.passes import fog as fog_pass

W, H = shafts.W, shafts.H


def _camera(scene, yaw_deg):
    cam = scene.camera
    cam.rotation_euler = (math.radians(88), 0.0, math.radians(90 + yaw_deg))
    depsgraph = bpy.context.evaluated_depsgraph_get()
    return sync.camera_from_object(cam.evaluated_get(depsgraph), depsgraph, W, H)


def _setup():
    scene = shafts._scene()
    scene.firmament_render.fog_froxel_px = 12
    depsgraph = bpy.context.evaluated_depsgraph_get()
    data = sync.SceneSync().sync(depsgraph, _camera(scene, 0.0))
    return scene, data


def _frames(pipe, data, n):
    out = []
    for _ in range(n):
        pipe.render_frame(data, W, H)
        out.append(pipe.read_output()[..., :3].astype(np.float64))
    return out


def _pipe():
    return pipeline.Pipeline(pipeline.Settings(taa=True, samples=64, ssao=False, amortise_sky_env=True))


def test_a_still_camera_converges_from_jittered_froxels():
    scene, data = _setup()
    pipe = _pipe()
    frames = _frames(pipe, data, 33)
    assert pipe.pass_named("fog").params.on
    step = [np.abs(frames[k + 1] - frames[k]).mean() for k in range(32)]
    jitter_effect = np.abs(frames[-1] - frames[0]).mean()
    structure = np.abs(frames[-1] - frames[-1].mean((0, 1))).mean()     # the shafts against the even fog
    print(f"still camera, 12-pixel froxels: change per frame {step[1]:.2e} (frame 2) -> {step[-1]:.2e} (frame 33); "
          f"converged vs unjittered frame {jitter_effect:.2e} (the image's mean deviation {structure:.2e})")
    assert jitter_effect > 0.02 * structure                    # the jitter changes the image
    assert np.mean(step[-4:]) < 0.2 * np.mean(step[1:5])       # and the frames settle (1 / n)


def _froxels(pipe):
    f = pipe.pass_named("fog")
    return np.array(f.froxel_texture().read().to_list(), np.float64), f.grid


def _centres_in(grid, cam_b, cam_a, jitter):
    """Where the samples of B's froxels (z, y, x; the centres moved by `jitter`) lie in A's froxel
    grid (moved by the same jitter in x, y): continuous texel coords (x, y, z: texel k's centre at k)
    and whether the shader would take the history there."""
    j = np.asarray(jitter, np.float64)
    k = np.stack(np.meshgrid(np.arange(grid.slices), np.arange(grid.height), np.arange(grid.width), indexing="ij"), -1)
    uv = (k[..., [2, 1]] + 0.5 + j[:2]) / np.array([grid.width, grid.height])
    d = grid.depth_of_slice(k[..., 0] + 0.5 + j[2])
    inv_proj = np.linalg.inv(cam_b.proj)
    ndc = np.concatenate([uv * 2 - 1, np.zeros(uv.shape[:-1] + (1,)), np.ones(uv.shape[:-1] + (1,))], -1)
    a = ndc @ inv_proj.T
    a = a[..., :3] / a[..., 3:]
    ndc[..., 2] = 1.0
    b = ndc @ inv_proj.T
    b = b[..., :3] / b[..., 3:]
    t = (d + a[..., 2]) / (a[..., 2] - b[..., 2])
    pv = a + t[..., None] * (b - a)
    pw = np.concatenate([pv, np.ones(pv.shape[:-1] + (1,))], -1) @ np.linalg.inv(cam_b.view).T
    clip = pw @ (cam_a.proj @ cam_a.view).T
    uv_a = clip[..., :2] / clip[..., 3:] * 0.5 + 0.5
    s = grid.slice_of_depth(clip[..., 3])
    h = np.concatenate([uv_a, (s / grid.slices)[..., None]], -1)
    h[..., :2] -= j[:2] / np.array([grid.width, grid.height])
    ok = (clip[..., 3] > 0) & np.all((h >= 0) & (h <= 1), -1) & (clip[..., 3] <= grid.far)
    texel = h * np.array([grid.width, grid.height, grid.slices]) - 0.5
    return texel, ok


def _trilinear(vol, texel):
    """vol (z, y, x, 4) sampled at continuous texel coords (x, y, z) with clamp to edge."""
    n = np.array(vol.shape[2::-1])
    t = np.clip(texel, 0.0, n - 1)
    i0 = np.minimum(np.floor(t).astype(int), n - 1)
    i1 = np.minimum(i0 + 1, n - 1)
    f = t - i0
    out = 0.0
    for cx in (0, 1):
        for cy in (0, 1):
            for cz in (0, 1):
                ix = (i1 if cx else i0)[..., 0]
                iy = (i1 if cy else i0)[..., 1]
                iz = (i1 if cz else i0)[..., 2]
                w = (f[..., 0] if cx else 1 - f[..., 0]) * (f[..., 1] if cy else 1 - f[..., 1]) * \
                    (f[..., 2] if cz else 1 - f[..., 2])
                out = out + w[..., None] * vol[iz, iy, ix]
    return out


def test_a_moved_camera_reprojects_the_froxel_history(monkeypatch):
    jitter = (0.3, -0.2, 0.25)                 # every frame the same, so a fresh frame at B is B's own share
    monkeypatch.setattr(fog_pass.core_fog, "froxel_jitter", lambda n: jitter)
    monkeypatch.setattr(pipeline.taa, "jitter_sequence", lambda n, w=None, h=None, ndc=False: np.zeros((n, 2)))
    scene, data = _setup()
    pipe = _pipe()
    cam_a = data.camera
    _frames(pipe, data, 1)
    f_a, grid = _froxels(pipe)
    scene.camera.location.x -= 0.3
    cam_b = data.camera = _camera(scene, 4.0)
    _frames(pipe, data, 1)
    alpha = pipe.pass_named("fog").history_alpha
    assert alpha == fog_pass.core_fog.HISTORY_MOVING_ALPHA
    f_b, _ = _froxels(pipe)
    fresh = _pipe()
    _frames(fresh, data, 1)
    assert fresh.pass_named("fog").history_alpha == 1.0
    c_b, _ = _froxels(fresh)
    texel, ok = _centres_in(grid, cam_b, cam_a, jitter)
    want = np.where(ok[..., None], (1 - alpha) * _trilinear(f_a, texel) + alpha * c_b, c_b)
    scale = np.abs(f_a).max((0, 1, 2))
    err = (np.abs(f_b - want) / scale).max()
    moved = (np.abs(_trilinear(f_a, texel) - c_b) / scale)[ok].mean()
    print(f"moved camera: froxels vs the numpy reprojection {err:.1e} of the peak; the history differs from "
          f"this frame's own by {moved:.1e} on average ({ok.mean():.0%} of the froxels reprojected)")
    assert ok.mean() > 0.5 and moved > 1e-3                     # a real move, with history where it was
    assert err < 2e-3, err


def test_a_final_render_reuses_the_priming_frames_froxels(monkeypatch):
    """A 1-sample final render draws an SSR priming frame and then its frame, the same scene and view:
    the fog computes its froxels once and the image is the one computing them twice gives."""
    scene, data = _setup()
    pipe = pipeline.Pipeline(pipeline.Settings(taa=True, samples=1, ssao=False))
    once, _ = pipe.render_image(data, W, H, 1)
    assert pipe.pass_named("fog").reused
    with monkeypatch.context() as m:                     # every key new: no reuse
        m.setattr(fog_pass.FogPass, "_reuse_key", lambda self, *args: object())
        again = pipeline.Pipeline(pipeline.Settings(taa=True, samples=1, ssao=False))
        twice, _ = again.render_image(data, W, H, 1)
        assert not again.pass_named("fog").reused
    np.testing.assert_allclose(once, twice, atol=1e-6 * max(float(np.abs(twice).max()), 1.0))
