"""The clouds' sky dome in the Firmament world (addon/nodes/cloud_dome_nodes.py): Cycles and EEVEE
composite the same dome image over the sky (sky x T + in-scatter), with core.cloud_dome's
equirectangular convention, and agree with each other."""
import numpy as np
import pytest

import bpy
import sky_render

from bl_ext.user_default.firmament.addon.nodes import cloud_dome_nodes
from bl_ext.user_default.firmament.core import cloud_dome


@pytest.fixture
def rigged(scene):
    props = scene.firmament
    props.time_of_day, props.hours_per_second = 15.0, 0.0
    props.use_manual_exposure, props.exposure_ev = True, 15.0
    props.use_clouds = False                  # the handler's clouds stay out: the dome here is a test's
    bpy.ops.firmament.rig_add()
    scene.frame_set(1)
    return scene


def _dome(width=256, height=128, centre=(0.3, 0.5, 0.8)):
    """A smooth test dome: a cloud patch around `centre` (T down to 0.2, warm in-scatter), clear
    below the horizon."""
    d = cloud_dome.equirect_directions(width, height)
    c = np.asarray(centre) / np.linalg.norm(centre)
    w = np.exp(-((1.0 - d @ c) / 0.05)) * (d[..., 2] > 0)
    rgba = np.zeros((height, width, 4), np.float32)
    rgba[..., :3] = w[..., None] * np.array([0.6, 0.5, 0.4])
    rgba[..., 3] = 1.0 - 0.8 * w
    return rgba, c


def test_world_composites_the_dome_where_core_cloud_dome_says(rigged):
    world = rigged.firmament.world
    rgba, centre = _dome()
    far = np.array([-0.3, -0.5, 0.8]) / np.linalg.norm([-0.3, -0.5, 0.8])
    (sky_c, _), (sky_f, _) = sky_render.render_world_views(world, [centre, far], fov_deg=4.0, size=8, samples=4)
    assert cloud_dome_nodes.set_dome(world, rgba)
    (cl_c, dirs), (cl_f, _) = sky_render.render_world_views(world, [centre, far], fov_deg=4.0, size=8, samples=4)
    want = cloud_dome.equirect_lookup(rgba, dirs.reshape(-1, 3)).reshape(8, 8, 4)
    np.testing.assert_allclose(cl_c, sky_c * want[..., 3:] + want[..., :3], rtol=0.02, atol=1e-4)
    np.testing.assert_allclose(cl_f, sky_f, rtol=1e-3, atol=1e-6)        # clear where the dome is clear
    # bad values never reach a render
    rgba[10:20, 10:20] = np.nan
    assert cloud_dome_nodes.set_dome(world, rgba)
    for name in (cloud_dome_nodes.DOME_IMAGE, cloud_dome_nodes.TRANSMITTANCE_IMAGE):
        px = np.empty(len(bpy.data.images[name].pixels), np.float32)
        bpy.data.images[name].pixels.foreach_get(px)
        assert np.all(np.isfinite(px))


def cycles_vs_eevee_db(world, views, fov_deg=30.0, size=24):
    """PSNR (dB, peak = Cycles' max) of EEVEE's world views against Cycles' (EEVEE's exact
    per-pixel views, as sky_render advises for EEVEE)."""
    got = {engine: np.stack([img for img, _d in sky_render.render_world_views(
        world, views, fov_deg=fov_deg, size=size, samples=4, engine=engine)]) for engine in ("CYCLES", "BLENDER_EEVEE")}
    a, b = got["CYCLES"], got["BLENDER_EEVEE"]
    peak = float(a.max())
    return 10.0 * np.log10(peak * peak / float(np.mean((a - b) ** 2)))


def test_cycles_and_eevee_show_the_same_clouds(rigged):
    """The issue's acceptance: world-only panoramas of the cloudy sky agree at >= 35 dB (EEVEE's
    exact per-pixel views, as sky_render advises for EEVEE)."""
    world = rigged.firmament.world
    rgba, centre = _dome()
    assert cloud_dome_nodes.set_dome(world, rgba)
    psnr = cycles_vs_eevee_db(world, [centre, np.array([0.0, 0.9, 0.44]), np.array([0.7, -0.2, 0.69])])
    print(f"Cycles vs EEVEE, cloudy world views: {psnr:.1f} dB")
    assert psnr >= 35.0
