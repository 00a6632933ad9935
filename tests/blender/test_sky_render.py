"""tools/sky_render.py, the instruments that put Blender's skies next to our reference atmosphere.

Proves the pixel -> direction mappings (panorama and perspective views, Cycles and EEVEE), that
a probe render leaves the user's file as it was, and the two facts the sky benchmark rests on:
Blender's `sun_rotation` is the sun's azimuth clockwise from north, and Blender's sky RGB is
Rec.709 of CIE XYZ with Y in W m^-2 sr^-1 (luminance / 683), factor 1.
"""
import math

import bpy
import numpy as np
import pytest

import sky_render as sr


def _inventory():
    return {name: len(getattr(bpy.data, name)) for name in ("scenes", "worlds", "objects", "cameras", "node_groups")}


def test_panorama_pixel_directions_and_user_file_untouched(scene):
    user_world = bpy.data.worlds.new("User World")
    scene.world = user_world
    settings = (scene.render.engine, scene.render.resolution_x, scene.render.filepath, scene.view_settings.view_transform)
    before = _inventory()
    dw = sr.direction_world()
    img = sr.render_world_panorama(dw, 64, 32, samples=1)
    bpy.data.worlds.remove(dw)
    assert img.shape == (32, 64, 3) and img.dtype == np.float32
    np.testing.assert_allclose(2.0 * img - 1.0, sr.panorama_directions(64, 32), atol=1e-5)
    # the centre column looks north, east is to its right, row 0 is near the zenith
    d = sr.panorama_directions(64, 32)
    assert d[16, 32, 1] > 0.99 and d[16, 48, 0] > 0.99 and d[0, 0, 2] > 0.99
    assert _inventory() == before
    assert bpy.context.scene == scene and scene.world == user_world and scene.camera is None
    assert (scene.render.engine, scene.render.resolution_x, scene.render.filepath,
            scene.view_settings.view_transform) == settings


def test_perspective_view_pixel_directions_cycles(scene):
    dw = sr.direction_world()
    dirs = [(0, 0, 1), (0, 0, -1), (1, 0, 0), (0.3, -0.5, 0.2)]
    views = sr.render_world_views(dw, dirs, fov_deg=60, size=9, samples=1)
    bpy.data.worlds.remove(dw)
    for d, (img, vd) in zip(dirs, views):
        assert img.shape == vd.shape == (9, 9, 3)
        np.testing.assert_allclose(2.0 * img - 1.0, vd, atol=1e-5, err_msg=str(d))
        np.testing.assert_allclose(vd[4, 4], np.asarray(d) / np.linalg.norm(d), atol=1e-12)
    _, vd = views[2]                               # looking east: up is +Z, right is south
    assert vd[0, 4, 2] > 0 and vd[4, 8, 1] < 0


def test_views_agree_with_the_panorama(scene):
    world = sr.blender_sky_world('MULTIPLE_SCATTERING', 40.0)
    pano = sr.render_world_panorama(world, 128, 64, samples=1)
    pd = sr.panorama_directions(128, 64)
    pixels = [(5, 10), (20, 64), (30, 100), (34, 30), (45, 80)]   # zenith side ... below the horizon
    views = sr.render_world_views(world, [pd[i, j] for i, j in pixels], fov_deg=30, size=9, samples=1)
    bpy.data.worlds.remove(world)
    for (i, j), (img, vd) in zip(pixels, views):
        # the same direction gives the same value
        np.testing.assert_allclose(img[4, 4], pano[i, j], rtol=1e-4, err_msg=str((i, j)))
        if i <= 20:  # away from the horizon the panorama interpolates the whole view
            ref = sr.luminance(sr.sample_panorama(pano, vd))
            assert np.max(np.abs(sr.luminance(img) / ref - 1.0)) < 0.03


@pytest.mark.parametrize("sky_type", ['MULTIPLE_SCATTERING', 'SINGLE_SCATTERING'])
def test_sun_rotation_is_the_azimuth_clockwise_from_north(scene, sky_type):
    """Fact 1: sun_rotation = azimuth (radians, clockwise from north +Y)."""
    d = sr.panorama_directions(180, 90)
    for rotation_deg in (0.0, 70.0, 200.0, 300.0):
        world = sr.blender_sky_world(sky_type, 30.0, sun_disc=True, sun_size_deg=6.0)
        world.node_tree.nodes["Sky"].sun_rotation = math.radians(rotation_deg)
        y = sr.luminance(sr.render_world_panorama(world, 180, 90, samples=1))
        disc = y > 0.5 * y.max()
        az, el = sr.angles_from_direction((d[disc] * y[disc, None]).sum(0))
        assert abs((az - rotation_deg + 180.0) % 360.0 - 180.0) < 1.0, (rotation_deg, az)
        assert abs(el - 30.0) < 1.5
        # finer: a narrow view aimed where the formula puts the sun sees the disc centred
        expected = sr.direction_from_angles(sr.azimuth_for_sun_rotation(math.radians(rotation_deg)), 30.0)
        (img, vd), = sr.render_world_views(world, [expected], fov_deg=12.0, size=24, samples=1)
        bpy.data.worlds.remove(world)
        yv = sr.luminance(img)
        disc = yv > 0.5 * yv.max()
        centre = (vd[disc] * yv[disc, None]).sum(0)
        miss = math.degrees(math.acos(min(1.0, centre @ expected / np.linalg.norm(centre))))
        assert miss < 0.1, (rotation_deg, miss)
    # and blender_sky_world's own azimuth argument uses the formula
    world = sr.blender_sky_world(sky_type, 10.0, sun_azimuth_deg=250.0)
    assert math.isclose(world.node_tree.nodes["Sky"].sun_rotation, math.radians(250.0), rel_tol=1e-6)
    bpy.data.worlds.remove(world)


# Top-of-atmosphere sun, X Y Z irradiance in W m^-2 (tristimulus integrals of the spectral
# irradiance), as Blender 5.3's sky models compute it: intern/sky/source/
# sky_multiple_scattering.cpp (SUN_SPECTRAL_IRRADIANCE times its 4x3 SPECTRAL_XYZ matrix) and
# sky_single_scattering.cpp (IRRADIANCE times the CIE 1931 table, 21 wavelengths x 20 nm).
# The sun disc pixel is that divided by the disc's solid angle, times limb darkening
# 1 - 0.6 (1 - sqrt(1 - (r/R)^2)) (intern/cycles/kernel/svm/sky.h).
TOA_SUN_XYZ = {'MULTIPLE_SCATTERING': (200.2364, 208.6838, 207.6263),
               'SINGLE_SCATTERING': (179.1295, 184.3681, 184.7113)}
# Measured solar illuminance outside the atmosphere, ~126-133 klx: in W m^-2 of Y (lm / 683).
TOA_SUN_Y_MEASURED = (126e3 / 683.0, 133e3 / 683.0)


@pytest.mark.parametrize("sky_type", ['MULTIPLE_SCATTERING', 'SINGLE_SCATTERING'])
def test_unit_factor_is_one(scene, sky_type):
    """Fact 2: rendered RGB = 1 x Rec.709(XYZ), Y = integral of L_lambda ybar in W m^-2 sr^-1.

    With air, aerosol and ozone at 0 the atmosphere is transparent and the sky black, so the sun
    disc is exactly the model's top-of-atmosphere radiance: no transmittance to model."""
    size_deg, az, el = 2.0, 30.0, 45.0
    world = sr.blender_sky_world(sky_type, el, az, air=0.0, aerosol=0.0, ozone=0.0, sun_disc=True,
                                 sun_size_deg=size_deg)
    sun = sr.direction_from_angles(az, el)
    (img, vd), = sr.render_world_views(world, [sun], fov_deg=size_deg / 2.0, size=8, samples=1)
    sky = sr.render_world_panorama(world, 32, 16, samples=1)
    bpy.data.worlds.remove(world)
    assert sky.max() == 0.0
    omega = 2.0 * math.pi * (1.0 - math.cos(math.radians(size_deg) / 2.0))
    r = np.degrees(np.arccos(np.clip(vd @ sun, -1.0, 1.0))) / (size_deg / 2.0)
    limb = 1.0 - 0.6 * (1.0 - np.sqrt(1.0 - r ** 2))
    expected = (sr.XYZ_TO_REC709 @ np.array(TOA_SUN_XYZ[sky_type]) / omega) * limb[..., None]
    k = img / expected
    np.testing.assert_allclose(k, sr.UNIT_FACTOR, rtol=1e-3)
    # independent anchor: the model's sun is the real one in these units (not x683, /683, x pi...)
    y_irradiance = sr.luminance(sr.to_reference_units(img) / limb[..., None]).mean() * omega
    lo, hi = TOA_SUN_Y_MEASURED
    assert 0.95 * lo < y_irradiance < 1.12 * hi, y_irradiance


def test_eevee_views_and_panorama(scene):
    """EEVEE: perspective views are exact; 5.3 also renders panoramic cameras (resampled, ~0.4 deg)."""
    dw = sr.direction_world()
    dirs = [(1, 0, 0), (0.3, -0.5, 0.2)]
    views = sr.render_world_views(dw, dirs, fov_deg=60, size=12, samples=1, engine='BLENDER_EEVEE')
    for d, (img, vd) in zip(dirs, views):
        got = 2.0 * img - 1.0
        got /= np.linalg.norm(got, axis=-1, keepdims=True)
        err = np.degrees(np.arccos(np.clip((got * vd).sum(-1), -1.0, 1.0)))
        assert err.max() < 0.3, (d, err.max())
    pano = sr.render_world_panorama(dw, 64, 32, samples=1, engine='BLENDER_EEVEE')
    bpy.data.worlds.remove(dw)
    got = 2.0 * pano - 1.0
    got /= np.linalg.norm(got, axis=-1, keepdims=True)
    err = np.degrees(np.arccos(np.clip((got * sr.panorama_directions(64, 32)).sum(-1), -1.0, 1.0)))
    assert err.mean() < 1.0 and err.max() < 2.5, (err.mean(), err.max())
