"""The user's ground below the horizon: scene.firmament.ground_albedo (World panel), the ground the
Firmament world shows in Cycles (and so in its reflections, probes and the engine's sky cube map),
keyable and saved with the file."""
import numpy as np
import pytest

import bpy
import sky_render

from bl_ext.user_default.firmament.core import sky_lut

DOWN = (0.0, 0.0, -1.0)


def ground_radiance(world):
    (img, _dirs), = sky_render.render_world_views(world, [DOWN], fov_deg=20.0, size=12, samples=4)
    return img.reshape(-1, 3).mean(0)


@pytest.fixture
def noon(scene):
    props = scene.firmament
    props.time_of_day, props.hours_per_second = 12.0, 0.0
    props.use_manual_exposure, props.exposure_ev = True, 15.0   # one exposure for both grounds
    bpy.ops.firmament.rig_add()
    scene.frame_set(1)
    return scene


def test_ground_albedo_sets_the_worlds_ground(noon, tmp_path):
    props = noon.firmament
    assert tuple(props.ground_albedo) == pytest.approx((0.3, 0.3, 0.3))     # the tables' own ground
    base = ground_radiance(props.world)
    props.ground_albedo = (0.9, 0.6, 0.1)
    noon.frame_set(1)
    got = ground_radiance(props.world)
    s = np.asarray(sky_lut.SPHERICAL_ALBEDO_RGB)
    a = np.array([0.9, 0.6, 0.1])
    want = (a / 0.3) * (1.0 - 0.3 * s) / (1.0 - a * s)
    np.testing.assert_allclose(got / base, want, rtol=0.01)                # Cycles, not our arithmetic
    path = str(tmp_path / "ground.blend")
    bpy.ops.wm.save_as_mainfile(filepath=path)
    bpy.ops.wm.open_mainfile(filepath=path)
    assert tuple(bpy.context.scene.firmament.ground_albedo) == pytest.approx((0.9, 0.6, 0.1))


def test_ground_albedo_is_keyable(noon):
    props = noon.firmament
    props.ground_albedo = (0.1, 0.1, 0.1)
    props.keyframe_insert("ground_albedo", frame=1)
    props.ground_albedo = (0.8, 0.8, 0.8)
    props.keyframe_insert("ground_albedo", frame=10)
    noon.frame_set(1)
    dark = ground_radiance(props.world)
    noon.frame_set(10)
    bright = ground_radiance(props.world)
    assert np.all(bright > 6.0 * dark)
