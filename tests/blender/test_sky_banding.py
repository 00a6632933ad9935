"""No banding in the sky: the demo's dawn frame (Kyoto, 05:00, sun -10.6 degrees), where EEVEE drew
diagonal stripes across the sky and Cycles did not. The measure is the second difference of log
luminance down each column of a view of the sky (a smooth gradient has almost none; a step between
two bands is one pixel's jump): its median and 90th percentile in EEVEE against Cycles' (64 spp,
whose own noise sets the floor). The stars are left on, as the demo renders them: they touch few
pixels, which the median and the 90th percentile ignore.

Cause (sky_group's docstring): EEVEE's Linear image sampling on llvmpipe is not a plain bilinear
at the tables' resolution, and where the twilight tables' terms cancel its error was 8 % in
stripes one table row apart; the group now fetches the four texels itself."""
import math
import os
import sys

import bpy
import numpy as np
import pytest

import harness
import sky_render

sys.path.insert(0, os.path.join(harness.ROOT, "tools"))
import demo_scene  # noqa: E402

DAWN_FRAME = 51


def second_differences(img):
    y = np.log(np.maximum(sky_render.luminance(img), 1e-30))
    return np.abs(y[2:, :] - 2.0 * y[1:-1, :] + y[:-2, :])


@pytest.fixture(scope="module")
def dawn_views():
    scene = demo_scene.build(bpy, resolution=(160, 90))
    scene.firmament.use_clouds = False   # what is measured here is not the clouds (their own tests)
    scene.frame_set(DAWN_FRAME)
    st = scene.firmament.state
    assert -11.0 < st.sun_elevation < -10.0
    az = math.radians(st.sun_azimuth)
    views = [np.array([math.sin(az + da) * math.cos(math.radians(e)), math.cos(az + da) * math.cos(math.radians(e)),
                       math.sin(math.radians(e))]) for da, e in ((0.0, 50.0), (math.pi, 40.0))]
    world = scene.firmament.world
    eevee = sky_render.render_world_views(world, views, fov_deg=60.0, size=96, samples=4, engine='BLENDER_EEVEE')
    cycles = sky_render.render_world_views(world, views, fov_deg=60.0, size=96, samples=64, engine='CYCLES')
    return eevee, cycles


@pytest.mark.parametrize("view", [0, 1], ids=["towards the sun", "away from the sun"])
def test_no_banding_in_eevee_at_dawn(dawn_views, view):
    eevee, cycles = dawn_views
    e, c = second_differences(eevee[view][0]), second_differences(cycles[view][0])
    stats = {name: (float(np.median(d)), float(np.percentile(d, 90))) for name, d in (("EEVEE", e), ("Cycles", c))}
    print(f"dawn view {view}: |d2 log Y| median / p90: EEVEE {stats['EEVEE']}, Cycles {stats['Cycles']}")
    # measured: EEVEE median 1.8-2.4x Cycles (4 vs 64 samples), p90 equal (the stars); with the stripes
    # the median was 290-380x Cycles
    assert stats["EEVEE"][0] < 3.0 * stats["Cycles"][0] + 1e-4, stats
    assert stats["EEVEE"][1] < 3.0 * stats["Cycles"][1] + 1e-4, stats
    # and the two engines agree on the picture itself (mean luminance)
    ratio = sky_render.luminance(eevee[view][0]).mean() / sky_render.luminance(cycles[view][0]).mean()
    assert abs(ratio - 1.0) < 0.01, ratio
