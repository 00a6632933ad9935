"""The weather's clouds in the Firmament world, made by the frame handler (addon/clouds.py): the
GPU dome composited in Cycles and EEVEE, moving with the cloud wind, the shadow plane, and nothing
when the clouds are off."""
import numpy as np
import pytest

import bpy
from test_cloud_dome_world import cycles_vs_eevee_db

from bl_ext.user_default.firmament.addon import cloud_shadow
from bl_ext.user_default.firmament.addon.nodes import cloud_dome_nodes
from test_rig_track import preset_path


def _image(name):
    img = bpy.data.images[name]
    px = np.empty(img.size[0] * img.size[1] * 4, np.float32)
    img.pixels.foreach_get(px)
    return px.reshape(img.size[1], img.size[0], 4)[::-1, :, :3]        # row 0 at the top


@pytest.fixture
def cloudy(scene):
    props = scene.firmament
    props.time_of_day, props.hours_per_second = 14.0, 0.0
    bpy.ops.firmament.rig_add()
    bpy.ops.firmament.weather_load(filepath=preset_path("partly_cloudy"))
    bpy.ops.firmament.weather_key_add(weather="Partly cloudy", frame=1, transition=0.0)
    props.overrides.use_cloud_wind_speed, props.overrides.cloud_wind_speed = True, 30.0
    scene.frame_set(1)
    return scene


def test_the_handler_puts_the_weathers_clouds_in_the_world(cloudy):
    props = cloudy.firmament
    assert not props.state.warning, props.state.warning
    t = _image(cloud_dome_nodes.TRANSMITTANCE_IMAGE)[..., 0]
    sky_rows = t[: t.shape[0] // 2]                                    # above the horizon
    assert np.all(np.isfinite(t)) and sky_rows.min() < 0.5             # clouds somewhere
    assert 0.02 < (sky_rows < 0.9).mean() < 0.95                       # and clear sky elsewhere
    assert np.all(t[t.shape[0] // 2 + 2:] == 1.0)                      # nothing below the horizon
    assert cloud_shadow.SHADOW_NAME in bpy.data.objects                # the shadow plane
    # the wind moves them: 30 m/s for 48 frames at 24 fps is 60 m
    cloudy.frame_set(49)
    t2 = _image(cloud_dome_nodes.TRANSMITTANCE_IMAGE)[..., 0]
    assert np.abs(t2 - t).max() > 0.01
    # under a closed overcast deck the sky is the CIE overcast model: the clouds fade out with it
    k0 = 1.0 - props.state.weather.overcast_amount                     # the weather's own deck at frame 49
    assert 0.5 < k0 < 1.0
    props.overrides.use_overcast_amount, props.overrides.overcast_amount = True, 0.5
    cloudy.frame_set(49)
    t_half = _image(cloud_dome_nodes.TRANSMITTANCE_IMAGE)[..., 0]
    np.testing.assert_allclose(t_half, 1.0 - 0.5 * (1.0 - t2) / k0, atol=1e-5)
    props.overrides.overcast_amount = 1.0
    cloudy.frame_set(49)
    assert np.all(_image(cloud_dome_nodes.TRANSMITTANCE_IMAGE) == 1.0)
    props.overrides.use_overcast_amount = False
    # off: a clear dome, no shadow plane
    props.use_clouds = False
    cloudy.frame_set(49)
    assert np.all(_image(cloud_dome_nodes.TRANSMITTANCE_IMAGE) == 1.0)
    assert cloud_shadow.SHADOW_NAME not in bpy.data.objects


def test_cycles_and_eevee_show_the_same_weather_clouds(cloudy):
    """World views of the partly cloudy sky: Cycles and EEVEE at >= 35 dB (the issue's bound)."""
    world = cloudy.firmament.world
    views = [np.array([0.0, 0.7, 0.71]), np.array([0.6, -0.3, 0.74]), np.array([-0.5, 0.2, 0.84])]
    psnr = cycles_vs_eevee_db(world, views, fov_deg=60.0)
    print(f"Cycles vs EEVEE, the partly cloudy world: {psnr:.1f} dB")
    assert psnr >= 35.0
