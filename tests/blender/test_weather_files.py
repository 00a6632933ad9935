"""Weather files through the operators, as a user loads them: presets, user presets, bad files.

Every malformed file must be refused with its specific reason, naming file, line and parameter,
and leave the scene exactly as it was.
"""
import os

import bpy
import pytest

from bl_ext.user_default.firmament.addon import presets
from bl_ext.user_default.firmament.core.weather_file import dump_weather, load_weather
from snapshot import scene_snapshot
from test_rig_track import preset_path

SHIPPED = ("clear", "hazy", "partly_cloudy", "overcast", "light_rain", "storm", "fog", "clear_night")


def clear_text():
    with open(preset_path("clear"), encoding="utf-8") as fh:
        return fh.read()


def line_of(text, prefix):
    """1-based line number of the first line starting with prefix."""
    for i, line in enumerate(text.splitlines(), 1):
        if line.startswith(prefix):
            return i
    raise AssertionError(prefix)


def replace_row(text, key, new_row):
    lines = text.splitlines()
    i = line_of(text, key + "\t") - 1
    lines[i] = new_row
    return "\n".join(lines) + "\n"


def _hours_row(text):
    return next(l for l in text.splitlines() if l.startswith("TIME_OF_DAY\t"))


# name: (make bytes from the valid clear.tsv text, expected words in the reason, line prefix or None, parameter)
MALFORMED = {
    "unknown_parameter": (lambda t: (t + "SKY_HAZYNESS\tLINEAR\t0.8\n").encode(),
                          "unknown parameter", "SKY_HAZYNESS", "SKY_HAZYNESS"),
    "out_of_range": (lambda t: replace_row(t, "OVERCAST_AMOUNT", "OVERCAST_AMOUNT\tLINEAR\t1.5").encode(),
                     "outside the range [0, 1]", "OVERCAST_AMOUNT", "OVERCAST_AMOUNT"),
    "unparseable_number": (lambda t: replace_row(t, "OVERCAST_AMOUNT", "OVERCAST_AMOUNT\tLINEAR\tzero").encode(),
                           "as a number", "OVERCAST_AMOUNT", "OVERCAST_AMOUNT"),
    "decimal_comma": (lambda t: replace_row(t, "OVERCAST_AMOUNT", "OVERCAST_AMOUNT\tLINEAR\t0,5").encode(),
                      "decimal separator", "OVERCAST_AMOUNT", "OVERCAST_AMOUNT"),
    "nan": (lambda t: replace_row(t, "OVERCAST_AMOUNT", "OVERCAST_AMOUNT\tLINEAR\tnan").encode(),
            "finite", "OVERCAST_AMOUNT", "OVERCAST_AMOUNT"),
    "duplicate_hours": (lambda t: t.replace(_hours_row(t), "TIME_OF_DAY\tINTERPOLATION\t0\t6\t6\t12").encode(),
                        "duplicate hour 6", "TIME_OF_DAY", "TIME_OF_DAY"),
    "unordered_hours": (lambda t: t.replace(_hours_row(t), "TIME_OF_DAY\tINTERPOLATION\t0\t12\t6\t18").encode(),
                        "hours must increase", "TIME_OF_DAY", "TIME_OF_DAY"),
    "hour_outside_day": (lambda t: t.replace(_hours_row(t), "TIME_OF_DAY\tINTERPOLATION\t0\t6\t12\t24").encode(),
                         "outside [0, 24)", "TIME_OF_DAY", "TIME_OF_DAY"),
    "missing_name_row": (lambda t: "\n".join(l for l in t.splitlines() if not l.startswith("NAME\t")).encode(),
                         "missing required row", None, "NAME"),
    "missing_hours_row": (lambda t: "\n".join(l for l in t.splitlines() if not l.startswith("TIME_OF_DAY\t")).encode(),
                          "missing required row", None, "TIME_OF_DAY"),
    "duplicate_row": (lambda t: (t + "OVERCAST_AMOUNT\tLINEAR\t0.2\n").encode(),
                      "duplicate row", "OVERCAST_AMOUNT\tLINEAR\t0.2", "OVERCAST_AMOUNT"),
    "bad_interpolation": (lambda t: replace_row(t, "OVERCAST_AMOUNT", "OVERCAST_AMOUNT\tCUBIC\t0.2").encode(),
                          "unknown interpolation", "OVERCAST_AMOUNT", "OVERCAST_AMOUNT"),
    "too_many_values": (lambda t: replace_row(t, "OVERCAST_AMOUNT", "OVERCAST_AMOUNT\tLINEAR" + "\t0.1" * 40).encode(),
                        "has no hour", "OVERCAST_AMOUNT", "OVERCAST_AMOUNT"),
    "no_values": (lambda t: replace_row(t, "OVERCAST_AMOUNT", "OVERCAST_AMOUNT\tLINEAR").encode(),
                  "no values", "OVERCAST_AMOUNT", "OVERCAST_AMOUNT"),
    "bad_version": (lambda t: t.replace("FIRMAMENT_WEATHER\t1", "FIRMAMENT_WEATHER\t7", 1).encode(),
                    "unsupported format version", "FIRMAMENT_WEATHER", "FIRMAMENT_WEATHER"),
    "int_not_whole": (lambda t: replace_row(t, "RAIN_PARTICLE_EMIT_RATE", "RAIN_PARTICLE_EMIT_RATE\tSTEP\t10.5").encode(),
                      "whole number", "RAIN_PARTICLE_EMIT_RATE", "RAIN_PARTICLE_EMIT_RATE"),
    "bool_not_01": (lambda t: replace_row(t, "VOLLIGHT_FARFOG_PLAYER_RELATIVE",
                                          "VOLLIGHT_FARFOG_PLAYER_RELATIVE\tSTEP\t2").encode(),
                    "must be 0 or 1", "VOLLIGHT_FARFOG_PLAYER_RELATIVE", "VOLLIGHT_FARFOG_PLAYER_RELATIVE"),
    "tab_in_quoted_name": (lambda t: replace_row(t, "NAME", 'NAME\t"Clear\tsky"').encode(),
                           "the name contains a tab", "NAME", "NAME"),
    "huge_cell": (lambda t: replace_row(t, "DESCRIPTION", 'DESCRIPTION\t"' + "sky " * 40_000 + '"').encode(),
                  "a cell is longer than 131072 characters", "DESCRIPTION", "DESCRIPTION"),
    "latin1_encoding": (lambda t: t.replace("Blue sky", "Ciel bleu d\u00e9gag\u00e9", 1).encode("latin-1"),
                        "not valid UTF-8", "DESCRIPTION", None),
    "utf16_encoding": (lambda t: t.encode("utf-16"), "UTF-16", None, None),
    "empty_file": (lambda t: b"", "empty file", None, None),
    "binary_junk": (lambda t: b"FIRMAMENT_WEATHER\t1\nNAME\tJunk\n\x00\x01\x02\xff\xfe" * 8, "binary data", None, None),
}


@pytest.fixture
def loaded_scene(scene):
    bpy.ops.firmament.rig_add()
    bpy.ops.firmament.weather_load(filepath=preset_path("clear"))
    bpy.ops.firmament.weather_key_add(weather="Clear", transition=0.0, frame=1)
    scene.frame_set(5)
    return scene


@pytest.mark.parametrize("case", sorted(MALFORMED))
def test_malformed_file_is_refused_and_changes_nothing(loaded_scene, tmp_path, case):
    make, words, line_prefix, parameter = MALFORMED[case]
    text = clear_text()
    data = make(text)
    path = tmp_path / f"{case}.tsv"
    path.write_bytes(data)
    before = scene_snapshot()
    with pytest.raises(RuntimeError) as info:
        bpy.ops.firmament.weather_load(filepath=str(path))
    message = str(info.value)
    assert str(path) in message, message
    assert words in message, message
    if parameter:
        assert f": {parameter}:" in message, message
    if line_prefix is not None:
        decoded = data.decode("utf-8", errors="replace")
        assert f"{path}:{line_of(decoded, line_prefix)}:" in message, message
    assert scene_snapshot() == before


def test_missing_file_is_refused(loaded_scene, tmp_path):
    before = scene_snapshot()
    with pytest.raises(RuntimeError, match="file not found"):
        bpy.ops.firmament.weather_load(filepath=str(tmp_path / "nope.tsv"))
    assert scene_snapshot() == before


def test_preset_menu_lists_the_shipped_weathers():
    stems = [os.path.splitext(os.path.basename(p))[0] for _, p in presets.preset_files()]
    for stem in SHIPPED:
        assert stem in stems
    assert hasattr(bpy.types, "FIRMAMENT_MT_weather_presets")


@pytest.mark.parametrize("stem", SHIPPED)
def test_every_preset_loads_and_round_trips(scene, stem):
    assert bpy.ops.firmament.weather_load(filepath=preset_path(stem)) == {'FINISHED'}
    item = scene.firmament.weathers[scene.firmament.weather_index]
    with open(preset_path(stem), encoding="utf-8") as fh:
        assert item.source == fh.read()
    assert dump_weather(load_weather(preset_path(stem))) == item.source


def test_user_preset_is_saved_listed_and_removed(scene):
    bpy.ops.firmament.weather_load(filepath=preset_path("storm"))
    assert bpy.ops.firmament.weather_preset_add(name="My Storm") == {'FINISHED'}
    user_path = os.path.join(presets.user_dir(), "my_storm.tsv")
    assert os.path.isfile(user_path)
    listed = dict((os.path.basename(p), label) for label, p in presets.preset_files())
    assert "my_storm.tsv" in listed
    assert load_weather(user_path).name == "My Storm"
    bpy.ops.firmament.weather_load(filepath=user_path)
    assert "My Storm" in scene.firmament.weathers
    assert bpy.ops.firmament.weather_preset_add(name="My Storm", remove_active=True) == {'FINISHED'}
    assert not os.path.exists(user_path)


def test_invalid_text_edit_is_refused(scene):
    bpy.ops.firmament.weather_load(filepath=preset_path("fog"))
    bpy.ops.firmament.weather_edit_text()
    text = bpy.data.texts[0]
    text.from_string(text.as_string() + "NOT_A_PARAMETER\tLINEAR\t1\n")
    before = scene_snapshot()
    with pytest.raises(RuntimeError, match="unknown parameter"):
        bpy.ops.firmament.weather_apply_text(text=text.name)
    assert scene_snapshot() == before


def test_export_writes_a_file_that_loads_back(scene, tmp_path):
    bpy.ops.firmament.weather_load(filepath=preset_path("overcast"))
    out = tmp_path / "exported.tsv"
    assert bpy.ops.firmament.weather_export(filepath=str(out)) == {'FINISHED'}
    assert out.read_text(encoding="utf-8") == scene.firmament.weathers[scene.firmament.weather_index].source


# A Blender-relative "//" path (issue 13, item 7): resolved against the saved .blend with
# bpy.path.abspath, refused in words while the .blend is unsaved, and never a RuntimeWarning.

@pytest.mark.filterwarnings("error::RuntimeWarning")
def test_blend_relative_path_loads_next_to_the_saved_file(scene, tmp_path):
    (tmp_path / "weathers").mkdir()
    (tmp_path / "weathers" / "clear.tsv").write_text(clear_text(), encoding="utf-8")
    bpy.ops.wm.save_as_mainfile(filepath=str(tmp_path / "shot.blend"))
    assert bpy.ops.firmament.weather_load(filepath="//weathers/clear.tsv") == {'FINISHED'}
    item = scene.firmament.weathers[scene.firmament.weather_index]
    assert item.source == clear_text()
    assert os.path.samefile(item.filepath, tmp_path / "weathers" / "clear.tsv")


@pytest.mark.filterwarnings("error::RuntimeWarning")
def test_blend_relative_path_in_an_unsaved_file_is_refused_in_words(loaded_scene, tmp_path, monkeypatch):
    assert bpy.data.filepath == ""
    # a clear.tsv in the working directory must not be what "//clear.tsv" finds
    monkeypatch.chdir(tmp_path)
    (tmp_path / "clear.tsv").write_text(clear_text(), encoding="utf-8")
    before = scene_snapshot()
    with pytest.raises(RuntimeError) as info:
        bpy.ops.firmament.weather_load(filepath="//clear.tsv")
    message = str(info.value)
    assert "//clear.tsv" in message and "not saved" in message, message
    assert "Warning" not in message and "Traceback" not in message, message
    assert scene_snapshot() == before


@pytest.mark.filterwarnings("error::RuntimeWarning")
def test_export_to_a_blend_relative_path(scene, tmp_path):
    bpy.ops.firmament.weather_load(filepath=preset_path("overcast"))
    with pytest.raises(RuntimeError, match="not saved"):
        bpy.ops.firmament.weather_export(filepath="//overcast.tsv")
    bpy.ops.wm.save_as_mainfile(filepath=str(tmp_path / "shot.blend"))
    assert bpy.ops.firmament.weather_export(filepath="//overcast.tsv") == {'FINISHED'}
    assert (tmp_path / "overcast.tsv").read_text(encoding="utf-8") == \
        scene.firmament.weathers[scene.firmament.weather_index].source
