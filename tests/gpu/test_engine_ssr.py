"""Screen-space reflections (passes/ssr.py, ssr_lib.glsl): the GLSL against its numpy twin
(core/ssr.py: the ray direction, the march over a depth image, the bilateral filter), the engine
against Cycles (one glossy bounce) on a mirror and a rough metal floor under objects after 16
frames, scored on the floor pixels whose mirror reflection is on screen (the twin's march over the
engine's own depth), and bad input: NaN in the history, orthographic and panoramic cameras, SSR
off, the hit-mask debug view, the pass's time."""
import math
import os

import bpy
import gpu
import numpy as np
import pytest

import engine_scenes as es
import harness

from bl_ext.user_default.firmament.addon.engine import pipeline, shaders, sync
from bl_ext.user_default.firmament.addon.engine.gpu_scene import float_texture
from bl_ext.user_default.firmament.addon.engine.passes import ssr as ssr_pass
from bl_ext.user_default.firmament.addon.engine.resources import pack_frame_data, uniform_buffer
from bl_ext.user_default.firmament.core import gbuffer, ssr

GLSL_TEST_DIR = os.path.join(os.path.dirname(os.path.abspath(__file__)), "glsl")
DIFF_DIR = os.path.join(harness.ROOT, "out", "test-diffs")
DESC = shaders.fullscreen_desc(
    "ssr_twins_test", "ssr_test_frag.glsl", include_dirs=(GLSL_TEST_DIR,),
    samplers=((0, "FLOAT_2D", "inputs"), (1, "FLOAT_2D", "depth_tx")),
    push_constants=(("MAT4", "u_proj"), ("MAT4", "u_inv_proj")))


def run_twin(columns, depth=None, proj=np.eye(4)):
    n = len(columns[0])
    inputs = np.zeros((4, n, 4), np.float32)
    for r, col in enumerate(columns):
        col = np.asarray(col, np.float32)
        inputs[r, :, :col.shape[1]] = col
    dt = float_texture(depth if depth is not None else np.ones((4, 4)), "R32F")
    target = gpu.types.GPUTexture((n, 1), format="RGBA32F")
    fb = gpu.types.GPUFrameBuffer(color_slots=(target,))
    with fb.bind():
        fb.clear(color=(0, 0, 0, 0))
        shaders.draw_fullscreen(shaders.load_shader(DESC), {"inputs": float_texture(inputs), "depth_tx": dt},
                                {"u_proj": proj, "u_inv_proj": np.linalg.inv(proj)})
        buf = fb.read_color(0, 0, n, 1, 4, 0, "FLOAT")
    return np.frombuffer(buf, np.float32).reshape(n, 4).astype(np.float64)


def test_ray_direction_glsl_matches_numpy():
    rng = np.random.default_rng(4)
    k = 600
    n = rng.normal(size=(k, 3))
    n /= np.linalg.norm(n, axis=1, keepdims=True)
    v = rng.normal(size=(k, 3))
    v /= np.linalg.norm(v, axis=1, keepdims=True)
    v = np.where((np.sum(v * n, 1) < 0)[:, None], -v, v)
    n, v = (a.astype(np.float32).astype(np.float64) for a in (n, v))
    rough, u1, u2 = rng.uniform(0, 0.7, k), rng.uniform(size=k), rng.uniform(size=k)
    want = ssr.ray_direction(n, v, rough, u1, u2)
    got = run_twin([np.c_[n, np.zeros(k)], np.c_[v, np.zeros(k)], np.c_[rough, u1, u2, np.zeros(k)],
                    np.zeros((k, 4))])[:, :3]
    err = np.linalg.norm(got - want, axis=1)
    print(f"ssr_ray_direction: max error {err.max():.2e}, median {np.median(err):.2e}")
    assert np.median(err) < 1e-5 and err.max() < 2e-3, (np.median(err), err.max())


def _synthetic_depth(w=128, h=72):
    """Window depth of a floor (z = 0) and a sphere seen by a perspective camera, and the camera."""
    f = 1.0 / math.tan(math.radians(30))
    aspect, near, far = w / h, 0.1, 100.0
    proj = np.array([[f / aspect, 0, 0, 0], [0, f, 0, 0], [0, 0, (far + near) / (near - far), 2 * far * near / (near - far)],
                     [0, 0, -1, 0]])
    eye, target = np.array([0.0, -6.0, 2.0]), np.array([0.0, 0.0, 0.6])
    fwd = (target - eye) / np.linalg.norm(target - eye)
    right = np.cross(fwd, [0, 0, 1.0])
    right /= np.linalg.norm(right)
    up = np.cross(right, fwd)
    view = np.eye(4)
    view[0, :3], view[1, :3], view[2, :3] = right, up, -fwd
    view[:3, 3] = -view[:3, :3] @ eye
    yy, xx = np.mgrid[0:h, 0:w]
    ndc = np.stack([(xx + 0.5) / w * 2 - 1, (yy + 0.5) / h * 2 - 1, np.ones_like(xx, float), np.ones_like(xx, float)], -1)
    pv = ndc @ np.linalg.inv(proj).T
    d_view = pv[..., :3] / pv[..., 3:]
    d = d_view @ np.linalg.inv(view)[:3, :3].T
    d /= np.linalg.norm(d, axis=-1, keepdims=True)
    t = np.where(d[..., 2] < 0, -eye[2] / np.minimum(d[..., 2], -1e-9), np.inf)
    c, r = np.array([0.6, 0.5, 0.7]), 0.7
    oc = eye - c
    b = np.sum(d * oc, -1)
    disc = b * b - (oc @ oc - r * r)
    ts = np.where(disc > 0, -b - np.sqrt(np.maximum(disc, 0)), np.inf)
    t = np.minimum(t, ts)
    t = np.where(t < 40.0, t, np.inf)
    p = eye + d * np.where(np.isfinite(t), t, 1.0)[..., None]
    pv = np.c_[p.reshape(-1, 3), np.ones(w * h)] @ (proj @ view).T
    depth = np.where(np.isfinite(t), (pv[:, 2] / pv[:, 3] * 0.5 + 0.5).reshape(h, w), 1.0)
    return depth.astype(np.float32), proj, view


def test_march_glsl_matches_numpy():
    depth, proj, view = _synthetic_depth()
    h, w = depth.shape
    rng = np.random.default_rng(6)
    ys, xs = np.nonzero(depth < 1.0)
    pick = rng.choice(len(xs), 1500, replace=False)
    x, y = xs[pick], ys[pick]
    ndc = np.stack([(x + 0.5) / w * 2 - 1, (y + 0.5) / h * 2 - 1, depth[y, x].astype(np.float64) * 2 - 1, np.ones(len(x))], -1)
    o = ndc @ np.linalg.inv(proj).T
    o = o[:, :3] / o[:, 3:]
    d = rng.normal(size=(len(x), 3)) * 0.4 + np.array([0.0, 0.6, -0.6])     # mostly up the screen, away
    d /= np.linalg.norm(d, axis=1, keepdims=True)
    o, d = (a.astype(np.float32).astype(np.float64) for a in (o, d))
    jitter = rng.uniform(size=len(x))
    want_hit, want_uv, _, want_dist = ssr.march(depth, o, d, proj, max_distance=30.0, jitter=jitter,
                                                thickness=ssr_pass.THICKNESS)
    got = run_twin([np.c_[o, np.zeros(len(x))], np.c_[d, np.zeros(len(x))],
                    np.c_[jitter, np.full(len(x), 30.0), np.full(len(x), ssr_pass.THICKNESS), np.zeros(len(x))],
                    np.c_[np.ones(len(x)), np.zeros((len(x), 3))]], depth, proj)
    got_hit = got[:, 0] > 0.5
    agree = (got_hit == want_hit).mean()
    both = got_hit & want_hit
    uv_err = np.abs(got[both, 1:3] - want_uv[both]).max(axis=1) * w
    print(f"ssr_march: {want_hit.mean():.0%} hit, hit/miss agree {agree:.2%}, "
          f"uv within 0.5 px {np.mean(uv_err < 0.5):.2%}, max {uv_err.max():.2f} px")
    assert 0.1 < want_hit.mean() < 0.9                    # both kinds of ray are in the sample
    assert agree > 0.98 and np.mean(uv_err < 0.5) > 0.98, (agree, np.mean(uv_err < 0.5))
    assert np.median(np.abs(got[both, 3] - want_dist[both]) / want_dist[both]) < 1e-3


def test_resolve_filter_glsl_matches_numpy():
    rng = np.random.default_rng(8)
    h, w = 24, 32
    traced = np.concatenate([rng.uniform(0, 2, (h, w, 3)), (rng.uniform(size=(h, w, 1)) > 0.4) * rng.uniform(0.3, 1, (h, w, 1))], -1)
    vd = 4.0 + np.linspace(0, 2, w)[None, :] + np.zeros((h, 1))
    vd[:4] = 1e30                                          # rows without a surface
    dist = rng.uniform(0.5, 6.0, (h, w))
    nrm = rng.normal(size=(h, w, 3)) * 0.15 + [0, 0, 1]
    nrm /= np.linalg.norm(nrm, axis=-1, keepdims=True)
    rough = rng.uniform(0, 0.6, (h, w))
    enc = gbuffer.encode_normal(nrm).astype(np.float16).astype(np.float32)
    gb1 = np.concatenate([enc, rough[..., None], np.zeros((h, w, 1))], -1).astype(np.float32)
    hit = np.stack([dist, vd, np.zeros_like(vd), np.zeros_like(vd)], -1)
    ppm = 50.0
    want = ssr.resolve(traced.astype(np.float32), dist.astype(np.float32), vd.astype(np.float32),
                       gbuffer.decode_normal(gb1[..., :2]), gb1[..., 2], ppm)
    target = gpu.types.GPUTexture((w, h), format="RGBA32F")
    fb = gpu.types.GPUFrameBuffer(color_slots=(target,))
    frame = pack_frame_data(np.eye(4), np.eye(4), (1, 1, 1, 1), (1, 2, 1, 0), (0,) * 4, (0,) * 4, 0, 0, 0)
    data = ssr_pass.pack_ssr_data(np.eye(4), np.eye(4), ppm, 0, True, False)
    with fb.bind():
        shaders.draw_fullscreen(shaders.load_shader(ssr_pass.SSR_RESOLVE_DESC),
                                {"trace_tx": float_texture(traced), "hit_tx": float_texture(hit), "gb1_tx": float_texture(gb1),
                                 "depth_tx": gpu.types.GPUTexture((4, 4), format="DEPTH_COMPONENT32F")},
                                None, {"frame_data": uniform_buffer(frame), "ssr_data": uniform_buffer(data)})
        got = np.frombuffer(fb.read_color(0, 0, w, h, 4, 0, "FLOAT"), np.float32).reshape(h, w, 4)
    err = np.abs(got - want)
    print(f"ssr resolve: max error {err.max():.2e}")
    assert np.mean(err < 1e-3) > 0.99 and np.median(err) < 1e-5, (err.max(), np.mean(err < 1e-3))


# --- the engine against Cycles ------------------------------------------------------------------

# the acceptance (measured on the project machine, llvmpipe: 35.1 and 25.8 dB; SSR off: 8.1 and
# 11.6 dB). The rough floor's loss: 16 one-ray frames leave noise, and the engine's reflection of the
# post and the cube fades faster down the floor than Cycles' (rays of the wider lobe that miss).
FLOORS = {0.0: 30.0, 0.3: 25.0}


def _scene_data(scene, w, h):
    depsgraph = bpy.context.evaluated_depsgraph_get()
    cam = sync.camera_from_object(scene.camera.evaluated_get(depsgraph), depsgraph, w, h)
    return sync.SceneSync().sync(depsgraph, cam)


def on_screen_mask(data, w, h):
    """Floor pixels (top row first) whose mirror reflection the twin's march finds on screen,
    on an object's front face, away from the border: from the engine's unjittered depth/normals."""
    pipe = pipeline.Pipeline(pipeline.Settings(taa=False, ssr=False))
    _, (dist, normal, _) = pipe.render_image(data, w, h, 1, with_aux=True)
    cam = data.camera
    proj, view = cam.proj, cam.view
    z_v = -np.minimum(dist, 1e6)
    depth = np.where(dist < 1e9, ((proj[2, 2] * z_v + proj[2, 3]) / (proj[3, 2] * z_v + proj[3, 3])) * 0.5 + 0.5, 1.0)
    yy, xx = np.mgrid[0:h, 0:w]
    floor = (depth < 1.0) & (normal[..., 2] > 0.999)
    ys, xs = np.nonzero(floor)
    ndc = np.stack([(xs + 0.5) / w * 2 - 1, (ys + 0.5) / h * 2 - 1, depth[ys, xs] * 2 - 1, np.ones(len(xs))], -1)
    o = ndc @ np.linalg.inv(proj).T
    o = o[:, :3] / o[:, 3:]
    dv = o / np.linalg.norm(o, axis=1, keepdims=True) if not cam.ortho else np.tile([0, 0, -1.0], (len(o), 1))
    n_view = normal[ys, xs] @ view[:3, :3].T
    r = dv - 2 * np.sum(dv * n_view, 1)[:, None] * n_view
    hit, uv, _, _ = ssr.march(depth, o, r, proj, max_distance=ssr_pass.MAX_DISTANCE, jitter=0.5,
                              thickness=ssr_pass.THICKNESS)
    hx = np.clip((uv[:, 0] * w).astype(int), 0, w - 1)
    hy = np.clip((uv[:, 1] * h).astype(int), 0, h - 1)
    r_world = r @ view[:3, :3]
    front = np.sum(normal[hy, hx] * r_world, 1) < 0
    ok = hit & front & (ssr.edge_fade(uv) > 0.99) & (normal[hy, hx, 2] < 0.99)
    mask = np.zeros((h, w), bool)
    mask[ys[ok], xs[ok]] = True
    return mask[::-1]


def masked_psnr(a, b, mask):
    d = es.display(a)[mask] - es.display(b)[mask]
    return float(10 * np.log10(1.0 / np.mean(d ** 2)))


@pytest.mark.parametrize("roughness", [0.0, 0.3])
def test_ssr_floor_matches_cycles_glossy(tmp_path, roughness):
    w, h = 128, 72
    scene = es.ssr_scene(harness.new_scene(), roughness, w, h)
    scene.firmament_render.samples = 16
    scene.cycles.samples = 64 if roughness == 0.0 else 256
    ref = es.render(scene, "CYCLES", str(tmp_path / "cycles.exr"))
    got = es.render(scene, "FIRMAMENT", str(tmp_path / "firmament.exr"))
    scene.firmament_render.use_ssr = False
    off = es.render(scene, "FIRMAMENT", str(tmp_path / "off.exr"))
    mask = on_screen_mask(_scene_data(scene, w, h), w, h)
    value, without, whole = masked_psnr(ref, got, mask), masked_psnr(ref, off, mask), es.psnr(ref, got)
    print(f"SSR floor roughness {roughness}: {value:.1f} dB vs Cycles on {mask.sum()} on-screen-reflection pixels "
          f"(floor {FLOORS[roughness]}; SSR off {without:.1f} dB), whole image {whole:.1f} dB")
    assert mask.sum() > 0.08 * w * h
    assert np.isfinite(got).all()
    if value < FLOORS[roughness] or without > value - 8.0:
        path = os.path.join(DIFF_DIR, f"ssr_{roughness}.png")
        es.comparison_png(path, [ref, got, off, mask[..., None] * np.ones(3)])
        pytest.fail(f"SSR roughness {roughness}: {value:.1f} dB (floor {FLOORS[roughness]}), off {without:.1f}; see {path}")


# --- bad input, settings, debug view, timing ----------------------------------------------------

def _frames(scene, w, h, settings, n, poison=None):
    data = _scene_data(scene, w, h)
    pipe = pipeline.Pipeline(settings)
    pipe.render_frame(data, w, h)
    if poison is not None:
        poison(pipe)
    for _ in range(n - 1):
        pipe.render_frame(data, w, h)
    return pipe, pipe.read_output()


def test_nan_history_leaves_no_nan_and_ssr_reflects():
    w, h = 64, 36
    scene = es.ssr_scene(harness.new_scene(), 0.0, w, h)

    def poison(pipe):       # a history full of NaN and inf texels where the floor reflects the objects
        t = pipe.targets
        bad = np.zeros((h, w, 4), np.float32)
        bad[::2] = np.nan
        bad[1::2] = np.inf
        t.history[t.current] = float_texture(bad)
    pipe, img = _frames(scene, w, h, pipeline.Settings(taa=False), 2, poison)
    assert np.isfinite(img).all()
    _, on = _frames(scene, w, h, pipeline.Settings(taa=False), 3)
    _, off = _frames(scene, w, h, pipeline.Settings(taa=False, ssr=False), 3)
    assert np.isfinite(on).all() and np.abs(on - off).max() > 0.05     # SSR on changes the floor, off does not
    assert "ssr" in pipe.frame.resources


def test_orthographic_and_panoramic_cameras_render_without_nan(tmp_path):
    w, h = 64, 36
    scene = es.ssr_scene(harness.new_scene(), 0.0, w, h)
    scene.firmament_render.samples = 2
    plain = es.render(scene, "FIRMAMENT", str(tmp_path / "persp.exr"))
    cam = scene.camera.data
    cam.type = "ORTHO"
    cam.ortho_scale = 7.0
    ortho = es.render(scene, "FIRMAMENT", str(tmp_path / "ortho.exr"))
    cam.type = "PANO"
    cam.panorama_type = "EQUIRECTANGULAR"
    pano = es.render(scene, "FIRMAMENT", str(tmp_path / "pano.exr"))
    from bl_ext.user_default.firmament.addon.engine import render_engine
    assert render_engine.last_report[scene.name]["error"] is None
    for img in (plain, ortho, pano):
        assert np.isfinite(img).all() and img.max() > 0.05


def test_hit_mask_debug_view_and_pass_timing():
    w, h = 96, 54
    scene = es.ssr_scene(harness.new_scene(), 0.0, w, h)
    _, lit = _frames(scene, w, h, pipeline.Settings(taa=False), 2)
    pipe, dbg = _frames(scene, w, h, pipeline.Settings(taa=False, debug_view="SSR", profile=True), 3)
    mask = on_screen_mask(_scene_data(scene, w, h), w, h)[::-1]        # bottom row first, like dbg
    green = (dbg[..., 1] > 0.3) & (dbg[..., 0] < 0.2)
    # the hit mask shows green where the twin finds the reflection on screen
    assert green[mask].mean() > 0.9, green[mask].mean()
    assert "ssr" in pipe.timings
    print(f"ssr pass {pipe.timings['ssr'] * 1000:.1f} ms at {w}x{h} (deferred {pipe.timings['deferred'] * 1000:.1f} ms)")
