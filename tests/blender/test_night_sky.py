"""The night sky: at sun elevation -18 degrees the moon and the stars are where astronomy puts them,
and the automatic exposure keeps the frame out of black and out of clipping."""
import datetime
import math

import numpy as np
import pytest

import bpy
import sky_render

from bl_ext.user_default.firmament.core import astronomy, celestial, stars

# Tokyo, 2024-09-17 (full moon on the 18th): astronomical dusk (sun -18 deg) near 19:55 local.
LAT, LON, UTC_OFFSET = 35.6762, 139.6503, 9.0


def dusk_hour():
    """Local hour when the sun is at -18 degrees, found with core.astronomy (bisection)."""
    day = datetime.datetime(2024, 9, 17, tzinfo=datetime.timezone.utc)
    lo, hi = 18.0, 21.5
    for _ in range(40):
        mid = 0.5 * (lo + hi)
        el = astronomy.sun_position(LAT, LON, day + datetime.timedelta(hours=mid - UTC_OFFSET))[1]
        lo, hi = (mid, hi) if el > -18.0 else (lo, mid)
    return 0.5 * (lo + hi)


@pytest.fixture
def night(scene):
    props = scene.firmament
    props.latitude, props.longitude = LAT, LON
    props.year, props.month, props.day = 2024, 9, 17
    props.utc_offset, props.use_dst = UTC_OFFSET, False
    props.time_of_day, props.hours_per_second = dusk_hour(), 0.0
    bpy.ops.firmament.rig_add()
    scene.frame_set(1)
    return scene


def brightest_direction(img, dirs, mask):
    y = sky_render.luminance(img)
    y = np.where(mask, y, -1.0)
    j = np.unravel_index(np.argmax(y), y.shape)
    return dirs[j], y[j]


def test_moon_and_stars_are_placed_and_exposed(night):
    props = night.firmament
    st = props.state
    assert st.sun_elevation == pytest.approx(-18.0, abs=0.05)
    assert st.moon_elevation > 5.0 and st.moon_fraction > 0.95
    world = props.world
    utc = datetime.datetime(2024, 9, 17, tzinfo=datetime.timezone.utc) + datetime.timedelta(
        hours=props.time_of_day - UTC_OFFSET)
    # the moon: a narrow view centred where astronomy says it is
    m_az, m_el = astronomy.moon_position(LAT, LON, utc)
    m_dir = sky_render.direction_from_angles(m_az, m_el)
    (img, dirs), = sky_render.render_world_views(world, [m_dir], fov_deg=2.0, size=48, samples=8)
    disk = sky_render.luminance(img) > 0.5 * sky_render.luminance(img).max()
    centre = (dirs[disk] * sky_render.luminance(img)[disk][:, None]).sum(0)
    centre /= np.linalg.norm(centre)
    assert math.degrees(math.acos(min(1.0, float(centre @ m_dir)))) < 0.1
    y = sky_render.luminance(img)
    # physical: the full moon is ~1e4 times the moonlit sky, so it stands out (a real camera exposed
    # for the landscape clips it too; the talk's "brightest pixels can be clamped")
    assert y.max() > 100.0 * float(np.percentile(y, 5))
    # a bright star: Vega, high in the September evening sky, where astronomy puts it
    cat = stars.catalog_stars()
    names = list(cat["name"])
    k = names.index("Vega")
    ra, dec = float(cat["ra_deg"][k]), float(cat["dec_deg"][k])
    years = 2024.71 - 2000.0
    eq = celestial.equatorial_direction(ra, dec) @ celestial.precession_matrix(years).T
    ra_d = math.degrees(math.atan2(eq[1], eq[0])) % 360.0
    dec_d = math.degrees(math.asin(eq[2]))
    s_az, s_el = astronomy.equatorial_to_horizontal(ra_d, dec_d, LAT, LON, utc)
    assert s_el > 20.0
    s_dir = sky_render.direction_from_angles(s_az, s_el)
    (img, dirs), = sky_render.render_world_views(world, [s_dir], fov_deg=6.0, size=64, samples=8)
    found, peak = brightest_direction(img, dirs, np.ones(img.shape[:2], bool))
    assert math.degrees(math.acos(min(1.0, float(found @ s_dir)))) < 0.3
    background = float(np.median(sky_render.luminance(img)))
    assert peak > 5.0 * background
    # exposure: the sky overall is neither black nor clipped
    pano = sky_render.render_world_panorama(world, 64, 32, samples=8)
    up = pano[:16]
    mean_y = float(sky_render.luminance(up).mean())
    assert 1e-3 < mean_y < 1.0, mean_y


def test_moonless_night_ground_is_lit_as_the_meter_assumes(tmp_path):
    """The demo's moonless night (23:00, new Moon on the next day): the night sky's own glow (airglow,
    zodiacal light, with the stars and the Milky Way) lights a grey ground, in Cycles, as the exposure
    meter assumes (core.exposure.CLEAR_NIGHT_LUX): luminance within a factor 2 of 0.18 E / pi,
    measured before the exposure (the frame's scale divided out)."""
    import os
    import sys
    import harness
    sys.path.insert(0, os.path.join(harness.ROOT, "tools"))
    import demo_scene
    from bl_ext.user_default.firmament.addon import evaluation
    from bl_ext.user_default.firmament.core import exposure, exr
    scene = demo_scene.build(bpy, resolution=(64, 36))
    scene.firmament.use_clouds = False   # what is measured here is not the clouds (their own tests)
    scene.frame_set(231)
    st = scene.firmament.state
    assert st.sun_elevation < -18.0 and st.moon_elevation < 0.0, (st.sun_elevation, st.moon_elevation)
    ground = bpy.data.objects["Ground"]
    grey = bpy.data.materials.new("grey 18")
    nodes = grey.node_tree.nodes
    nodes.clear()
    diffuse = nodes.new("ShaderNodeBsdfDiffuse")
    diffuse.inputs["Color"].default_value = (0.18, 0.18, 0.18, 1.0)
    grey.node_tree.links.new(diffuse.outputs["BSDF"], nodes.new("ShaderNodeOutputMaterial").inputs["Surface"])
    ground.data.materials[0] = grey
    scene.render.engine = "CYCLES"
    scene.cycles.samples = 64
    scene.cycles.use_denoising = False
    scene.cycles.seed = 1
    scene.render.image_settings.file_format = "OPEN_EXR"
    scene.render.filepath = str(tmp_path / "night.exr")
    bpy.ops.render.render(write_still=True)
    img = exr.read_rgb(str(tmp_path / "night.exr"))[::-1].astype(np.float64)        # top row first
    lighting = evaluation.evaluate_scene(scene).lighting
    floor = img[-8:, 4:-4] @ np.array([0.2126, 0.7152, 0.0722])                   # ground in front, no objects
    luminance = float(floor.mean()) / lighting.scale * 683.0                       # cd/m^2, physical
    want = 0.18 * exposure.CLEAR_NIGHT_LUX / math.pi
    print(f"moonless ground {luminance:.3g} cd/m^2 vs the meter's {want:.3g} (ratio {luminance / want:.2f})")
    assert 0.5 < luminance / want < 2.0
    # and shown: the night adaptation with the default Night Brightness keeps it out of black
    display = float(floor.mean())
    assert display > 0.01, display


def test_night_brightness_is_keyable_and_moves_the_night_exposure(night):
    """Night Brightness (World panel and sidebar): keyframed like any property, it shifts the
    automatic exposure of a night by its value (the sun is 18 deg down, a full Moon up: part of it)."""
    props = night.firmament
    assert props.night_brightness == pytest.approx(1.0)                # the default
    props.night_brightness = 0.0
    props.keyframe_insert("night_brightness", frame=1)
    props.night_brightness = 3.0
    props.keyframe_insert("night_brightness", frame=2)
    night.frame_set(1)
    ev0, energy0 = props.state.exposure_ev, props.moon_object.data.energy
    night.frame_set(2)
    ev3, energy3 = props.state.exposure_ev, props.moon_object.data.energy
    assert props.night_brightness == pytest.approx(3.0)
    assert -3.0 < ev3 - ev0 < -0.5, (ev0, ev3)                       # brighter: a lower EV
    assert energy3 > energy0 * 2 ** 0.5                                # the lamps follow the exposure
    props.use_manual_exposure = True
    night.frame_set(1)
    m1 = props.state.exposure_ev
    night.frame_set(2)
    assert props.state.exposure_ev == pytest.approx(m1)              # no effect on a manual exposure
