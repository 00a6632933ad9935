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
