"""The frame's clouds as the renderers get them (addon.evaluation.cloud_params ->
SceneData.environment.clouds): the weather's CLOUD_* values at the frame, the cloud wind's
offset (a pure function of the frame), the seed, and off when the artist turns the clouds off."""
import bpy
import pytest

from bl_ext.user_default.firmament.addon import evaluation
from test_rig_track import preset_path


@pytest.fixture
def cloudy(scene):
    bpy.ops.firmament.rig_add()
    bpy.ops.firmament.weather_load(filepath=preset_path("partly_cloudy"))
    bpy.ops.firmament.weather_key_add(weather="Partly cloudy", frame=1, transition=0.0)
    scene.frame_set(1)
    return scene


def test_cloud_params_follow_the_weather_wind_and_seed(cloudy):
    props = cloudy.firmament
    ev = evaluation.evaluate_scene(cloudy, 1)
    c1 = evaluation.cloud_params(cloudy, ev.params, evaluation.wind_offsets(cloudy, 1))
    assert c1 is not None and c1.coverage == pytest.approx(ev.params["CLOUD_COVERAGE"])
    assert c1.altitude_min == pytest.approx(ev.params["CLOUD_ALTITUDE_MIN"])
    assert c1.wind_offset == pytest.approx((0.0, 0.0))                 # the first frame
    ev50 = evaluation.evaluate_scene(cloudy, 50)
    c50 = evaluation.cloud_params(cloudy, ev50.params, evaluation.wind_offsets(cloudy, 50))
    moved = (c50.wind_offset[0] ** 2 + c50.wind_offset[1] ** 2) ** 0.5
    fps = cloudy.render.fps / cloudy.render.fps_base
    speed = ev.params["CLOUD_WIND_SPEED"]
    assert moved == pytest.approx(speed * 49 / fps, rel=0.2)          # the keyed speed, over 49 frames
    props.cloud_seed = 7
    assert evaluation.cloud_params(cloudy, ev.params, None).seed == 7
    props.use_clouds = False
    assert evaluation.cloud_params(cloudy, ev.params, None) is None
    props.use_clouds = True
    props.overrides.use_cloud_coverage, props.overrides.cloud_coverage = True, 0.0
    ev0 = evaluation.evaluate_scene(cloudy, 1)
    assert evaluation.cloud_params(cloudy, ev0.params, None) is None  # no clouds to draw


def test_bad_cloud_values_are_sanitised(cloudy):
    params = dict(evaluation.evaluate_scene(cloudy, 1).params)
    params.update(CLOUD_COVERAGE=float("nan"), CLOUD_DENSITY=-3.0, CLOUD_ALTITUDE_MIN=5000.0, CLOUD_ALTITUDE_MAX=1000.0)
    assert evaluation.cloud_params(cloudy, params, {"clouds": (0.0, 2.0)}) is None   # density < 0: none
    params.update(CLOUD_DENSITY=0.5)
    c = evaluation.cloud_params(cloudy, params, {"clouds": (float("inf"), 2.0)})
    assert c is not None and 0.0 <= c.coverage <= 1.0                 # NaN coverage: the default
    assert all(abs(w) < float("inf") for w in c.wind_offset)
    assert c.altitude_min == 5000.0 and c.altitude_max == 1000.0       # crossed: core.clouds orders them


def test_wind_moves_the_clouds_at_the_keyed_speed_and_direction(cloudy):
    """Two frames 10 s apart: the cloud layer's density at mid-height, cross-correlated, has moved
    by the keyed wind (20 m/s from the south-west, 225 deg: towards the north-east) times 10 s; the
    rough shape (octave 0) drifts at the wind's own speed, the detail a little faster."""
    import numpy as np
    from bl_ext.user_default.firmament.core import cloud_noise
    from bl_ext.user_default.firmament.core import clouds as core_clouds
    props = cloudy.firmament
    props.overrides.use_cloud_wind_speed, props.overrides.cloud_wind_speed = True, 20.0
    props.overrides.use_cloud_wind_direction, props.overrides.cloud_wind_direction = True, np.radians(225.0)
    fps = cloudy.render.fps / cloudy.render.fps_base
    f0, f1 = 1, 1 + int(round(10.0 * fps))
    noise = cloud_noise.load_cloud_noise()
    n, step = 192, 40.0                                                # an 7.7 km square, 40 m cells
    c = (np.arange(n) - n / 2) * step
    X, Y = np.meshgrid(c, c)
    slices = []
    for f in (f0, f1):
        ev = evaluation.evaluate_scene(cloudy, f)
        params = evaluation.cloud_params(cloudy, ev.params, evaluation.wind_offsets(cloudy, f))
        mid = 0.5 * (params.altitude_min + params.altitude_max)
        pts = np.stack([X, Y, np.full_like(X, mid)], -1).reshape(-1, 3)
        slices.append(core_clouds.noise_sum(pts, params, noise).reshape(n, n))
    a, b = (s - s.mean() for s in slices)
    corr = np.fft.ifft2(np.fft.fft2(b) * np.conj(np.fft.fft2(a))).real
    j, i = np.unravel_index(np.argmax(corr), corr.shape)
    dy = (j if j < n // 2 else j - n) * step
    dx = (i if i < n // 2 else i - n) * step
    moved = np.hypot(dx, dy)
    heading = np.degrees(np.arctan2(dx, dy)) % 360.0                  # compass: 0 north, 90 east
    print(f"clouds moved {moved:.0f} m towards {heading:.0f} deg (wind: 200 m towards 45 deg)")
    assert 0.9 * 200.0 <= moved <= 1.25 * 200.0
    assert abs(heading - 45.0) < 12.0
