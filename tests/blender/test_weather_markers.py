"""Weather keys' timeline markers with long and non-Latin weather names (issue 13, item 6).

Blender keeps a marker's name in 63 bytes of UTF-8 and cuts longer ones (on a character
boundary). A key's marker must stay one marker, found again on every frame change, whatever
the weather's name: long, Japanese, Arabic, emoji, cut anywhere inside a multibyte character.
"""
import bpy
import pytest

from bl_ext.user_default.firmament.addon import handlers
from bl_ext.user_default.firmament.core.weather import Curve, Weather
from bl_ext.user_default.firmament.core.weather_file import save_weather

MARKER_BYTES = 63   # Blender's marker name: char name[64], NUL included

NAMES = [
    "A" * 60,                                                        # the 60 bytes
    "Overcast with drizzle turning to heavy rain and a strong south-westerly gale by evening",
    "晴れのち曇り、ところにより雷雨を伴う激しい雨となるでしょう",           # Japanese, 3 bytes a character
    "سماء صافية مع رياح خفيفة من الشمال الغربي في الصباح الباكر",        # Arabic, 2 bytes a letter
    "⛈️🌧️🌩️⛈️🌧️🌩️⛈️🌧️🌩️⛈️🌧️🌩️ storm",                                # emoji and variation selectors
    "👨‍👩‍👧‍👦 family picnic weather 👨‍👩‍👧‍👦👨‍👩‍👧‍👦",                                   # ZWJ sequences
    "Clear",                                                         # short names keep their form
    "晴れ",
]
# every cut offset inside 2-, 3- and 4-byte characters
NAMES += [("x" * k) + ch * 20 for ch in ("é", "日", "🌧") for k in range(44, 52)]


def _weather_file(tmp_path, i, name):
    path = tmp_path / f"w{i}.tsv"
    # no clouds: the frame handler's cloud dome would cost seconds a frame on a CPU-only GPU module
    save_weather(Weather(name, {"SKY_HAZINESS": Curve((0.0,), (i / len(NAMES),)),
                                "CLOUD_COVERAGE": Curve((0.0,), (0.0,))}), path)
    return str(path)


@pytest.fixture
def keyed(scene, tmp_path):
    """Every name of NAMES in the library and keyed on the track, 5 frames apart."""
    scene.frame_start, scene.frame_end = 1, 400
    assert bpy.ops.firmament.rig_add() == {'FINISHED'}
    for i, name in enumerate(NAMES):
        assert bpy.ops.firmament.weather_load(filepath=_weather_file(tmp_path, i, name)) == {'FINISHED'}
        assert bpy.ops.firmament.weather_key_add(weather=name, frame=1 + 5 * i, transition=0.0) == {'FINISHED'}
    assert [k.weather for k in scene.firmament.weather_keys] == NAMES
    return scene


def markers_of(scene, key):
    return [m for m in scene.timeline_markers if m.name.endswith(f"[{key.uid}]")]


def check_one_marker_per_key(scene):
    keys = scene.firmament.weather_keys
    assert len(scene.timeline_markers) == len(keys), sorted(m.name for m in scene.timeline_markers)
    for key in keys:
        found = markers_of(scene, key)
        assert len(found) == 1, (key.weather, [m.name for m in found])
        m = found[0]
        assert m.name == handlers.marker_name(key)
        assert len(m.name.encode("utf-8")) <= MARKER_BYTES
        assert m.frame == key.frame


def test_long_and_multibyte_names_keep_one_marker_over_100_frame_changes(keyed):
    scene = keyed
    check_one_marker_per_key(scene)
    names = {k.uid: handlers.marker_name(k) for k in scene.firmament.weather_keys}
    labels = set()
    for step in range(100):
        scene.frame_set(1 + (step * 7) % 200)
        assert len(scene.timeline_markers) == len(NAMES)
        labels.add(scene.firmament.state.weather_label)
    check_one_marker_per_key(scene)
    assert {k.uid: m.name for k in scene.firmament.weather_keys for m in markers_of(scene, k)} == names
    assert labels <= set(NAMES) and len(labels) > len(NAMES) // 2   # the long names evaluate too


def test_marker_names_read_like_the_weather(keyed):
    for key in keyed.firmament.weather_keys:
        name = handlers.marker_name(key)
        tag = f" [{key.uid}]"
        assert name.endswith(tag)
        shown = name[:-len(tag)]
        if len((key.weather + tag).encode("utf-8")) <= MARKER_BYTES:
            assert shown == key.weather                              # fits: unchanged
        else:
            assert shown.endswith("…") and key.weather.startswith(shown[:-1])
            kept = shown[:-1]
            assert kept and not kept.endswith("\u200d")                # no half an emoji
            assert key.weather[len(kept)] not in ("\u200d", "\ufe0f", "\u0301")
            if "\u200d" not in key.weather:                            # uses the room it has
                assert len(name.encode("utf-8")) > MARKER_BYTES - 4 - 8


def test_dragging_a_long_named_marker_moves_its_key(keyed):
    scene = keyed
    key = scene.firmament.weather_keys[2]                           # the Japanese name
    (marker,) = markers_of(scene, key)
    marker.frame = 300
    scene.frame_set(301)
    key = next(k for k in scene.firmament.weather_keys if k.weather == NAMES[2])
    assert key.frame == 300
    check_one_marker_per_key(scene)
    assert scene.firmament.state.weather_label == NAMES[2]


def test_remove_and_move_find_long_named_markers(keyed):
    scene = keyed
    props = scene.firmament
    i = next(i for i, k in enumerate(props.weather_keys) if k.weather == NAMES[1])
    assert bpy.ops.firmament.weather_key_move(index=i, frame=333) == {'FINISHED'}
    check_one_marker_per_key(scene)
    i = next(i for i, k in enumerate(props.weather_keys) if k.weather == NAMES[1])
    assert bpy.ops.firmament.weather_key_remove(index=i) == {'FINISHED'}
    assert NAMES[1] not in [k.weather for k in props.weather_keys]
    check_one_marker_per_key(scene)


def test_large_key_ids_fit_too(scene, tmp_path):
    assert bpy.ops.firmament.rig_add() == {'FINISHED'}
    scene.firmament.next_key_uid = 2 ** 31 - 3                    # room for two keys before the int limit
    for i, name in enumerate((NAMES[0], NAMES[2])):
        bpy.ops.firmament.weather_load(filepath=_weather_file(tmp_path, i, name))
        assert bpy.ops.firmament.weather_key_add(weather=name, frame=10 * i + 1) == {'FINISHED'}
    for frame in range(1, 40):
        scene.frame_set(frame)
    check_one_marker_per_key(scene)


def test_markers_left_by_the_cut_names_are_tidied(keyed):
    """Files saved before the fix hold the cut names, one marker per frame change: the key adopts
    one of them and the rest go; markers of the user's own are left alone."""
    scene = keyed
    markers = scene.timeline_markers
    markers.clear()
    for key in scene.firmament.weather_keys:
        old = f"{key.weather} [{key.uid}]"
        for _ in range(3 if len(old.encode("utf-8")) > MARKER_BYTES else 1):
            markers.new(old, frame=key.frame)                       # Blender keeps what fits
    markers.new("Camera cut", frame=7)
    markers.new("A" * 70, frame=9)                                  # the user's, not a key's
    scene.frame_set(2)
    keys = scene.firmament.weather_keys
    assert sorted(m.name for m in markers if m.name in ("Camera cut", "A" * 63)) == ["A" * 63, "Camera cut"]
    markers.remove(next(m for m in markers if m.name == "Camera cut"))
    markers.remove(next(m for m in markers if m.name == "A" * 63))
    check_one_marker_per_key(scene)
    assert len(keys) == len(NAMES)
