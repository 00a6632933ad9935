"""The acceptance scenario: install, add the rig, key three weathers, scrub, compare with core."""
import datetime
import math

import bpy
import pytest

from bl_ext.user_default.firmament.addon import presets
from bl_ext.user_default.firmament.addon.nodes import sky_group
from bl_ext.user_default.firmament.core import astronomy, weather, weather_file
from bl_ext.user_default.firmament.core.weather_params import PARAMS


def preset_path(stem):
    return {p.rsplit("/", 1)[-1].rsplit(".", 1)[0]: p for _, p in presets.preset_files()}[stem]


def lamp_az_el(obj):
    """Direction the lamp's light comes from (its +Z axis), as azimuth clockwise from +Y and elevation."""
    bpy.context.view_layer.update()   # matrix_world is refreshed by the depsgraph, as the UI does after edits
    z = obj.matrix_world.col[2]
    x, y, zz = z[0], z[1], z[2]
    n = math.sqrt(x * x + y * y + zz * zz)
    return math.degrees(math.atan2(x, y)) % 360.0, math.degrees(math.asin(zz / n))


def separation_deg(az1, el1, az2, el2):
    a1, e1, a2, e2 = map(math.radians, (az1, el1, az2, el2))
    c = math.sin(e1) * math.sin(e2) + math.cos(e1) * math.cos(e2) * math.cos(a1 - a2)
    return math.degrees(math.acos(max(-1.0, min(1.0, c))))


@pytest.fixture
def rigged(scene):
    props = scene.firmament
    props.latitude, props.longitude = 35.6762, 139.6503     # Tokyo
    props.year, props.month, props.day = 2024, 6, 21
    props.utc_offset, props.use_dst = 9.0, False
    props.time_mode = 'RATE'
    props.time_of_day = 4.0
    props.hours_per_second = 2.0                            # 24 fps: one hour every 12 frames
    scene.frame_start, scene.frame_end = 1, 241
    scene.render.fps, scene.render.fps_base = 24, 1.0
    assert bpy.ops.firmament.rig_add() == {'FINISHED'}
    for stem in ("clear", "storm", "fog"):
        assert bpy.ops.firmament.weather_load(filepath=preset_path(stem)) == {'FINISHED'}
    names = [w.name for w in props.weathers]
    assert len(names) == 3
    for frame, name, transition in ((1, names[0], 0.0), (60, names[1], 30.0), (150, names[2], 48.0)):
        scene.frame_set(frame)
        assert bpy.ops.firmament.weather_key_add(weather=name, transition=transition) == {'FINISHED'}
    return scene


def expected_utc(props, frame, fps, frame_start):
    hours = props.time_of_day + props.hours_per_second * (frame - frame_start) / fps
    local_midnight = datetime.datetime(props.year, props.month, props.day, tzinfo=datetime.timezone.utc)
    offset = props.utc_offset + (1.0 if props.use_dst else 0.0)
    return local_midnight + datetime.timedelta(hours=hours - offset)


def expected_params(props, frame, hour):
    lib = {w.name: weather_file.parse_weather(w.source) for w in props.weathers}
    track = weather.WeatherTrack([weather.WeatherKey(k.frame, lib[k.weather], k.transition)
                                  for k in props.weather_keys])
    return weather.evaluate(track, frame, hour)


def test_rig_is_added_without_touching_user_data(scene):
    user_light = bpy.data.objects.new("My Lamp", bpy.data.lights.new("My Lamp", 'POINT'))
    scene.collection.objects.link(user_light)
    user_world = bpy.data.worlds.new("My World")
    scene.world = user_world
    before = {o.name for o in bpy.data.objects}
    assert bpy.ops.firmament.rig_add() == {'FINISHED'}
    props = scene.firmament
    assert props.sun_object.data.type == 'SUN' and props.moon_object.data.type == 'SUN'
    assert scene.world == props.world and props.previous_world == user_world
    # the lamps, and the clouds' shadow plane (the default weather has a few clouds)
    assert {o.name for o in bpy.data.objects} - before == {props.sun_object.name, props.moon_object.name,
                                                            "Firmament Cloud Shadow"}
    assert user_light.data.type == 'POINT' and user_light.name in scene.objects
    # adding again creates nothing new
    n_obj, n_world = len(bpy.data.objects), len(bpy.data.worlds)
    assert bpy.ops.firmament.rig_add() == {'FINISHED'}
    assert (len(bpy.data.objects), len(bpy.data.worlds)) == (n_obj, n_world)
    assert bpy.ops.firmament.rig_remove() == {'FINISHED'}
    assert scene.world == user_world and user_light.name in bpy.data.objects
    assert {o.name for o in bpy.data.objects} == before


def test_scrub_follows_astronomy_and_weather(rigged):
    scene = rigged
    props = scene.firmament
    sun, moon = props.sun_object, props.moon_object
    fps = scene.render.fps / scene.render.fps_base
    checked_sun_up = checked_moon_up = 0
    for frame in range(1, 242, 7):
        scene.frame_set(frame)
        utc = expected_utc(props, frame, fps, scene.frame_start)
        hour = (props.time_of_day + props.hours_per_second * (frame - scene.frame_start) / fps) % 24.0
        s_az, s_el = astronomy.sun_position(props.latitude, props.longitude, utc)
        m_az, m_el = astronomy.moon_position(props.latitude, props.longitude, utc)
        got = lamp_az_el(sun)
        assert separation_deg(*got, s_az, s_el) < 0.01, (frame, got, (s_az, s_el))
        assert separation_deg(*lamp_az_el(moon), m_az, m_el) < 0.01, frame
        checked_sun_up += s_el > 0
        checked_moon_up += m_el > 0
        assert props.state.sun_elevation == pytest.approx(s_el, abs=1e-4)
        want = expected_params(props, frame, hour)
        state = props.state.weather
        for spec in PARAMS:
            got_v = getattr(state, spec.prop)
            if spec.kind == 'ANGLE':
                diff = (math.degrees(got_v) - want[spec.key] + 180.0) % 360.0 - 180.0
                assert abs(diff) < 1e-3, (frame, spec.key)
            elif spec.kind in ('INT', 'BOOL'):
                assert int(got_v) == int(round(want[spec.key])), (frame, spec.key)
            else:
                assert got_v == pytest.approx(want[spec.key], rel=1e-5, abs=1e-5), (frame, spec.key)
        # lamps carry light only while their body is up
        if s_el < -2:
            assert sun.data.energy == 0.0
        if s_el > 10:
            assert sun.data.energy > 0.0
    assert checked_sun_up >= 5 and checked_moon_up >= 1


def test_weather_changes_across_keys(rigged):
    scene = rigged
    props = scene.firmament
    values = {}
    for frame in (30, 75, 100, 160, 230):
        scene.frame_set(frame)
        values[frame] = (props.state.weather_label, props.state.weather.rain_particle_emit_rate,
                         props.state.weather.vollight_farfog_extinction)
    clear, storm, fog = (w.name for w in props.weathers)
    assert values[30][0] == clear
    assert "->" in values[75][0]                 # mid-transition to the storm
    assert values[100][0] == storm and values[100][1] > values[30][1]
    assert values[230][0] == fog


def test_key_move_and_delete_follow_markers(rigged):
    scene = rigged
    props = scene.firmament
    names = sorted(m.name for m in scene.timeline_markers)
    assert len(names) == 3 and all("[" in n for n in names)
    # the user drags the storm marker from 60 to 90
    storm_key = props.weather_keys[1]
    marker = next(m for m in scene.timeline_markers if m.name.endswith(f"[{storm_key.uid}]"))
    marker.frame = 90
    scene.frame_set(80)
    assert props.weather_keys[1].frame == 90
    assert props.state.weather_label == props.weather_keys[0].weather
    # editing the key in the list moves its marker
    props.weather_keys[1].frame = 100
    assert marker.frame == 100
    assert bpy.ops.firmament.weather_key_move(index=1, frame=70) == {'FINISHED'}
    assert marker.frame == 70 and props.weather_keys[1].frame == 70
    # delete removes the key and its marker
    assert bpy.ops.firmament.weather_key_remove(index=1) == {'FINISHED'}
    assert len(props.weather_keys) == 2 and len(scene.timeline_markers) == 2
    # a marker deleted by hand comes back on the next frame change
    scene.timeline_markers.remove(scene.timeline_markers[0])
    scene.frame_set(10)
    assert len(scene.timeline_markers) == 2


def test_keyframed_override_and_time(rigged):
    scene = rigged
    props = scene.firmament
    ov = props.overrides
    ov.use_wetness = True
    ov.wetness = 0.1
    ov.keyframe_insert("wetness", frame=1)
    ov.wetness = 0.9
    ov.keyframe_insert("wetness", frame=101)
    props.time_mode = 'KEYED'
    props.time_of_day = 6.0
    props.keyframe_insert("time_of_day", frame=1)
    props.time_of_day = 18.0
    props.keyframe_insert("time_of_day", frame=101)
    scene.frame_set(51)
    assert props.state.weather.wetness == pytest.approx(0.5, abs=0.02)
    assert props.state.hour == pytest.approx(12.0, abs=0.2)
    scene.frame_set(101)
    assert props.state.weather.wetness == pytest.approx(0.9, abs=1e-4)
    assert props.state.hour == pytest.approx(18.0, abs=1e-3)
    ov.use_wetness = False
    scene.frame_set(101)
    hour = props.state.hour
    assert props.state.weather.wetness == pytest.approx(expected_params(props, 101, hour)["WETNESS"], abs=1e-5)


def test_property_edits_drive_the_rig_without_a_frame_change(rigged):
    scene = rigged
    props = scene.firmament
    scene.frame_set(100)
    before = lamp_az_el(props.sun_object)
    props.latitude = -40.0          # an edit, no frame change
    fps = scene.render.fps / scene.render.fps_base
    utc = expected_utc(props, 100, fps, scene.frame_start)
    s_az, s_el = astronomy.sun_position(props.latitude, props.longitude, utc)
    after = lamp_az_el(props.sun_object)
    assert separation_deg(*after, *before) > 1.0
    assert separation_deg(*after, s_az, s_el) < 0.01
    props.overrides.use_overcast_amount = True
    props.overrides.overcast_amount = 0.8
    assert props.state.weather.overcast_amount == pytest.approx(0.8, abs=1e-6)
    attr, index = sky_group.attribute_of("Overcast Amount")
    assert props.world[attr][index] == pytest.approx(0.8, abs=1e-6)
