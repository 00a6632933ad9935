"""shaders_glsl/clouds_lib.glsl + cloud_dome_frag.glsl (addon/engine/cloud_dome.py) against their
numpy twins (core.clouds, core.cloud_etm, core.cloud_dome) on llvmpipe.

The dome is compared with core.clouds.march_clouds in 'etm' mode along core.cloud_dome's texel
directions, with the very ETM arrays the GPU sampled (CloudDome.etms). PSNR on linear values
normalised by the reference's peak (transmittance: peak 1), held about 3 dB under what it measures
(the numbers next to the assertions; docs/clouds.md "GPU").
"""
import os
import time

import numpy as np
import pytest

import gpu

from bl_ext.user_default.firmament.addon.engine import cloud_dome as gpu_dome
from bl_ext.user_default.firmament.addon.engine import shaders
from bl_ext.user_default.firmament.addon.engine.resources import ResourceGroup, compose, uniform_buffer
from bl_ext.user_default.firmament.core import cloud_dome, cloud_etm, cloud_noise, clouds

GLSL_TEST_DIR = os.path.join(os.path.dirname(os.path.abspath(__file__)), "glsl")
SIZE, STEPS, ETM_SIZE, ETM_SAMPLES = 64, 64, 64, 128
PARAMS = clouds.CloudParams(coverage=0.8, density=0.5, altitude_min=1500.0, altitude_max=3000.0, radius=12000.0,
                            seed=3, wind_offset=(1234.5, -987.25))
ALTITUDE = 300.0
SKY, GROUND = (0.25, 0.45, 0.9), (0.08, 0.07, 0.06)


def _unit(v):
    v = np.asarray(v, np.float64)
    return v / np.linalg.norm(v)


LIGHT_DIRS = np.array([_unit([0.55, 0.35, 0.6]), _unit([-0.4, 0.2, 0.8])])     # sun, moon
LIGHT_COLOURS = np.array([[3.0, 2.8, 2.4], [0.02, 0.022, 0.025]])


MARGIN_DB, FLOAT32_CAP_DB = 3.0, 100.0


def floor(measured_db):
    return min(measured_db - MARGIN_DB, FLOAT32_CAP_DB)


def psnr(test, ref, peak=None):
    peak = float(np.max(np.abs(ref))) if peak is None else peak
    mse = float(np.mean((np.asarray(test, np.float64) - ref) ** 2))
    return np.inf if mse == 0 else 10 * np.log10(peak * peak / mse)


def _new_dome(**kw):
    kw.setdefault("etm_size", ETM_SIZE)
    kw.setdefault("etm_samples", ETM_SAMPLES)
    kw.setdefault("steps", STEPS)
    return gpu_dome.CloudDome(**kw)


@pytest.fixture(scope="module")
def noise():
    return cloud_noise.load_cloud_noise()


@pytest.fixture(scope="module")
def rendered(noise):
    """A CloudDome that has drawn the test dome once (shader compiled, ETMs built)."""
    dome = _new_dome(noise=noise)
    t = time.perf_counter()
    assert dome.render(PARAMS, LIGHT_DIRS, LIGHT_COLOURS, SKY, GROUND, SIZE, ALTITUDE)
    got = dome.read()
    print(f"first dome (ETMs {ETM_SIZE}^2 x 2 on the CPU, compile, draw, read): {time.perf_counter() - t:.2f} s")
    return dome, got


# ---- the pieces: noise, density, ETM, E2 --------------------------------------------------------

W, H = 64, 32


def _pieces(dome, points, mode, light=0):
    desc = compose("clouds_test", None, "clouds_test_frag.glsl",
                   (gpu_dome.CLOUDS, ResourceGroup("test", samplers=(("FLOAT_2D", "points"),),
                                                   push_constants=(("INT", "u_mode"), ("INT", "u_light")))),
                   include_dirs=(GLSL_TEST_DIR,))
    rgba = np.zeros((H, W, 4), np.float32)
    rgba[..., :points.shape[-1]] = points.reshape(H, W, -1)
    pts = gpu.types.GPUTexture((W, H), format="RGBA32F", data=gpu.types.Buffer("FLOAT", rgba.size, rgba.ravel()))
    words = gpu_dome.pack_cloud_data(PARAMS, LIGHT_DIRS, LIGHT_COLOURS, dome.etms, SKY, GROUND, (0, 0, ALTITUDE),
                                     STEPS, dome.lighting, SIZE)
    target = gpu.types.GPUTexture((W, H), format="RGBA32F")
    fb = gpu.types.GPUFrameBuffer(color_slots=(target,))
    samplers = dict(dome._samplers(), points=pts)
    with fb.bind():
        fb.clear(color=(0, 0, 0, 0))
        shaders.draw_fullscreen(shaders.load_shader(desc), samplers, {"u_mode": mode, "u_light": light},
                                {"cloud_data": uniform_buffer(words)})
        buf = fb.read_color(0, 0, W, H, 4, 0, "FLOAT")
    return np.frombuffer(buf, np.float32).reshape(H * W, 4).astype(np.float64)


def test_noise_sampling_matches_numpy(rendered, noise):
    """Manual trilinear of 8 texelFetch (REPEAT by index) = core.clouds.sample_noise, to float32."""
    dome, _ = rendered
    rng = np.random.default_rng(1)
    uvw = rng.uniform(-3.0, 3.0, (W * H, 3)).astype(np.float32)
    uvw[:8] = [[0, 0, 0], [1 / 64, 1 / 64, 1 / 64], [-1 / 64, 0.5, 1.0], [0.999999, 0.0, 0.25],
               [31.5 / 32, 0.5 / 32, 2.0], [-2.0, -1.0, 3.0], [0.1, 0.2, 0.3], [1e-7, -1e-7, 0.5]]
    got = _pieces(dome, uvw, 0)[:, :3]
    want = clouds.sample_noise(noise, uvw.astype(np.float64))
    err = np.abs(got - want).max()
    print(f"noise sample: max abs error {err:.2e}")
    assert err < 2e-6, err      # measured 2.9e-7


def test_density_and_etm_match_numpy(rendered, noise):
    """The 7-octave density (octave uniforms, profile, coverage, radial fade), the ETM lookup and E2."""
    dome, _ = rendered
    rng = np.random.default_rng(2)
    n = W * H
    pts = np.stack([rng.uniform(-12500, 12500, n), rng.uniform(-12500, 12500, n),
                    rng.uniform(1400, 3100, n)], -1).astype(np.float32)
    p64 = pts.astype(np.float64)
    got = _pieces(dome, pts, 1)
    want_n = clouds.noise_sum(p64, PARAMS, noise)
    want_d = clouds.cloud_density(p64, PARAMS, noise)
    inside = (p64[:, 2] > PARAMS.base) & (p64[:, 2] < PARAMS.top) & (np.hypot(p64[:, 0], p64[:, 1]) < PARAMS.radius)
    err_n = np.abs(got[inside, 1] - want_n[inside]).max()
    err_d = np.abs(got[:, 0] - want_d).max() / PARAMS.extinction_max
    print(f"n(p) max abs error {err_n:.2e}; density max error {err_d:.2e} of sigma_max "
          f"({np.mean(want_d > 0):.2f} of the points in cloud)")
    assert np.mean(want_d > 0) > 0.1
    assert err_n < 5e-6, err_n          # measured 9.1e-7 (float32 uvw of 10 km points)
    assert err_d < 1e-4, err_d          # measured 1.5e-5 (the edge ramp amplifies n's error by 1 / EDGE)
    for light in (0, 1):
        tau = _pieces(dome, pts, 2, light)[:, 0]
        want_tau = cloud_etm.etm_optical_depth(dome.etms[light], p64)
        err_t = np.abs(np.exp(-tau) - np.exp(-want_tau)).max()
        print(f"ETM light {light}: max transmittance error {err_t:.2e}")
        assert err_t < 1e-4, err_t      # measured 9.5e-6 (sun), 1.8e-5 (moon)
    x = np.concatenate([[0.0, 1e-6, 0.5, 1.0, 1.0 + 1e-6, 3.0, 20.0, 80.0], np.geomspace(1e-4, 50.0, n - 8)])
    got_e2 = _pieces(dome, x[:, None].astype(np.float32), 3)[:, 0]
    err_e2 = np.abs(got_e2 - clouds.expint_e2(x.astype(np.float32).astype(np.float64))).max()
    print(f"E2 max abs error {err_e2:.2e}")
    assert err_e2 < 1e-6, err_e2        # measured 1.9e-7


# ---- the dome ---------------------------------------------------------------------------------

def test_dome_matches_numpy_march(rendered, noise):
    """The GLSL dome = core.cloud_dome.march_dome (march_clouds, 'etm', the same ETM arrays), >= 40 dB
    (issue 12's acceptance)."""
    dome, got = rendered
    t = time.perf_counter()
    want = cloud_dome.march_dome(PARAMS, noise, LIGHT_DIRS, LIGHT_COLOURS, SKY, GROUND, SIZE, ALTITUDE,
                                 etms=dome.etms, steps=STEPS, lighting=dome.lighting)
    t_np = time.perf_counter() - t
    assert np.all(np.isfinite(got))
    db_rgb, db_t = psnr(got[..., :3], want[..., :3]), psnr(got[..., 3], want[..., 3], 1.0)
    cover = float(np.mean(want[..., 3] < 0.99))
    ratio = float(got[..., :3].mean() / want[..., :3].mean())
    print(f"dome {SIZE}^2 x {STEPS} steps: in-scatter {db_rgb:.1f} dB, transmittance {db_t:.1f} dB, "
          f"mean ratio {ratio:.5f}, {cover:.2f} of the texels clouded; numpy {t_np:.1f} s")
    assert 0.2 < cover < 0.95                      # a dome with clouds and gaps
    assert db_rgb >= 40.0 and db_t >= 40.0, (db_rgb, db_t)     # the bound
    # measured 118.0 / 115.4 dB: float32 against float64, nothing else differs; held at the suite's
    # float32 cap (another driver's transcendentals need not reproduce more)
    assert db_rgb >= floor(118.0) and db_t >= floor(115.4), (db_rgb, db_t)
    assert abs(ratio - 1.0) < 1e-3
    # and the lookup: texel centres give the texels back, between them the bilinear mix
    d = cloud_dome.dome_directions(SIZE)
    np.testing.assert_allclose(cloud_dome.lookup(want, d[5:9, 10:14].reshape(-1, 3)),
                               want[5:9, 10:14].reshape(-1, 4), rtol=1e-9, atol=1e-12)


def test_dome_timing_and_no_redraw(rendered):
    """ms per full dome and per slice (printed, for docs/clouds.md); unchanged inputs draw nothing."""
    dome, _ = rendered
    draws, builds = dome.draws, dome.etm_builds
    assert not dome.render(PARAMS, LIGHT_DIRS, LIGHT_COLOURS, SKY, GROUND, SIZE, ALTITUDE)
    assert not dome.update(PARAMS, LIGHT_DIRS, LIGHT_COLOURS, SKY, GROUND, SIZE, ALTITUDE)
    assert dome.draws == draws and dome.etm_builds == builds
    t = time.perf_counter()
    dome.read()
    t_read = time.perf_counter() - t
    t = time.perf_counter()
    assert dome.render(PARAMS, LIGHT_DIRS, LIGHT_COLOURS, SKY, GROUND, SIZE, ALTITUDE + 50.0)   # a new key
    dome.read()
    t_full = time.perf_counter() - t - t_read
    assert dome.etm_builds == builds            # the camera moved: the ETMs stay
    dome.begin(PARAMS, LIGHT_DIRS, LIGHT_COLOURS, SKY, GROUND, SIZE, ALTITUDE, slices=64)
    t = time.perf_counter()
    dome.render_slices(32)
    dome.read("next")
    t_slice = time.perf_counter() - t - t_read
    print(f"dome {SIZE}^2, {STEPS} steps: full {1e3 * t_full:.0f} ms, one of 64 slices {1e3 * t_slice:.1f} ms "
          f"(read-back {1e3 * t_read:.1f} ms subtracted)")
    dome.finish()
    assert t_full > 0.0 and dome.complete


def test_amortised_dome_equals_full_render(rendered, noise):
    """update() over 64 slices + the cross-fade ends where render() is; the cross-fade is a mix of
    two complete domes; an unchanged input then draws nothing more."""
    _, full = rendered
    dome = _new_dome(noise=noise, fade_steps=4)
    other = clouds.CloudParams(**{**PARAMS.__dict__, "wind_offset": (0.0, 0.0)})
    assert dome.update(other, LIGHT_DIRS, LIGHT_COLOURS, SKY, GROUND, SIZE, ALTITUDE)       # first: whole
    first = dome.read()
    assert dome.complete and dome.draws == 1
    calls = 0
    while True:
        changed = dome.update(PARAMS, LIGHT_DIRS, LIGHT_COLOURS, SKY, GROUND, SIZE, ALTITUDE)
        calls += 1
        if 64 < calls < 64 + 4 and dome.weight > 0.0:
            shown = dome.read()
            w = dome.weight
            np.testing.assert_allclose(shown, first * (1 - w) + dome.read("next") * w, rtol=1e-6, atol=1e-7)
        if not changed:
            break
        assert calls < 100
    assert calls == 64 + 4 + 1 and dome.draws == 1 + 64
    np.testing.assert_array_equal(dome.read(), full)
    assert not np.array_equal(first, full)


def test_clear_dome_for_no_clouds_or_bad_noise(rendered, noise, tmp_path):
    """Zero coverage, a damaged noise file or a NaN noise: transmittance 1, in-scatter 0, no NaN."""
    bad = tmp_path / "cloud_noise.exr"
    bad.write_bytes(b"not an exr")
    nan_noise = noise.copy()
    nan_noise[3, 4, 5, 0] = np.nan
    cases = [(_new_dome(noise=noise), clouds.CloudParams(**{**PARAMS.__dict__, "coverage": 0.0})),
             (_new_dome(noise=str(bad)), PARAMS), (_new_dome(noise=nan_noise), PARAMS),
             (_new_dome(noise=np.zeros((8, 8, 8, 3))), PARAMS)]
    for k, (dome, params) in enumerate(cases):
        assert (dome.error is None) == (k == 0), dome.error
        assert dome.render(params, LIGHT_DIRS, LIGHT_COLOURS, SKY, GROUND, 16, ALTITUDE)
        got = dome.read()
        assert np.all(np.isfinite(got))
        np.testing.assert_array_equal(got[..., 3], 1.0)
        np.testing.assert_array_equal(got[..., :3], 0.0)
    assert "cloud_noise.exr" in cases[1][0].error
