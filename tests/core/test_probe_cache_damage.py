"""core.probe_cache and damaged files: every damaged manifest (wrong types, null, a number or a list
where an object belongs, deeply nested or truncated JSON, a newer format) comes back from read_grid /
read_reflection as a status with a message that says what was found, never as an exception; the
next write repairs it; a chunk sidecar's damage is a CacheError naming the file."""
import json
import os
import tempfile

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from core import probe_cache
from core.probe_cache import CacheError

STATUSES = {"ok", "partial", "missing", "stale", "corrupt", "newer"}


def arrays(n, seed=0):
    rng = np.random.default_rng(seed)
    return rng.normal(size=(n, 9, 9)), rng.normal(size=(n, 9, 3))


def baked(folder, n=4):
    t, l = arrays(n)
    probe_cache.write_grid(folder, "g", t, l, n, n, "S", "G")
    with open(os.path.join(folder, probe_cache.MANIFEST), encoding="utf-8") as f:
        return json.load(f)


def put(folder, text):
    with open(os.path.join(folder, probe_cache.MANIFEST), "wb") as f:
        f.write(text if isinstance(text, bytes) else text.encode("utf-8"))


def entry_edit(field, value):
    def edit(m):
        if value is _DELETE:
            del m["grids"]["g"][field]
        else:
            m["grids"]["g"][field] = value
        return json.dumps(m)
    return edit


def top_edit(field, value):
    def edit(m):
        if value is _DELETE:
            del m[field]
        else:
            m[field] = value
        return json.dumps(m)
    return edit


_DELETE = object()
DEEP = 100000

# name -> (edit of the baked manifest dict -> the file's text, what the message must say)
CASES = {
    "truncated": (lambda m: json.dumps(m)[:len(json.dumps(m)) // 2], "not valid JSON"),
    "empty file": (lambda m: "", "not valid JSON"),
    "not utf-8": (lambda m: b"\xff\xfe{\x00", "cannot be read"),
    "null": (lambda m: "null", "is null, expected an object"),
    "a number": (lambda m: "3", "is a number (3), expected an object"),
    "a list": (lambda m: "[]", "is a list, expected an object"),
    "a string": (lambda m: '"grids"', "is a string ('grids'), expected an object"),
    "deep list": (lambda m: "[" * DEEP, "nested too deeply"),
    "deep object": (lambda m: '{"grids": ' + '{"a": ' * DEEP, "nested too deeply"),
    "deep closed list": (lambda m: "[" * DEEP + "]" * DEEP, "nested too deeply"),
    "no version": (top_edit("version", _DELETE), "has no 'version'"),
    "version null": (top_edit("version", None), "'version' is null, expected a whole number"),
    "version string": (top_edit("version", "2"), "'version' is a string ('2'), expected a whole number"),
    "version float": (top_edit("version", 2.5), "'version' is a number (2.5), expected a whole number"),
    "version bool": (top_edit("version", True), "'version' is true, expected a whole number"),
    "version zero": (top_edit("version", 0), "'version' is 0, expected a format from 1 to"),
    "no grids": (top_edit("grids", _DELETE), "has no 'grids' table"),
    "grids null": (top_edit("grids", None), "'grids' is null, expected an object"),
    "grids a number": (top_edit("grids", 7), "'grids' is a number (7), expected an object"),
    "grids a list": (top_edit("grids", [{"g": 1}]), "'grids' is a list, expected an object"),
    "reflections a list": (top_edit("reflections", []), "'reflections' is a list, expected an object"),
    "entry null": (lambda m: json.dumps({**m, "grids": {"g": None}}), "grid 'g' is null, expected an object"),
    "entry a number": (lambda m: json.dumps({**m, "grids": {"g": 3}}), "grid 'g' is a number (3), expected an object"),
    "entry a list": (lambda m: json.dumps({**m, "grids": {"g": [1, 2]}}), "grid 'g' is a list, expected an object"),
    "entry a string": (lambda m: json.dumps({**m, "grids": {"g": "g.exr"}}), "grid 'g' is a string ('g.exr')"),
    "file missing": (entry_edit("file", _DELETE), "grid 'g' has no 'file'"),
    "file null": (entry_edit("file", None), "'file' is null, expected a file name"),
    "file a number": (entry_edit("file", 5), "'file' is a number (5), expected a file name"),
    "file an object": (entry_edit("file", {"name": "g.exr"}), "'file' is an object, expected a file name"),
    "file outside": (entry_edit("file", "../g.exr"), "'file' is '../g.exr', expected a file name in"),
    "file absolute": (entry_edit("file", os.path.abspath("/g.exr")), "expected a file name in"),
    "file empty": (entry_edit("file", ""), "'file' is '', expected a file name in"),
    "sha256 null": (entry_edit("sha256", None), "'sha256' is null, expected a SHA-256"),
    "sha256 a number": (entry_edit("sha256", 12), "'sha256' is a number (12), expected a SHA-256"),
    "sha256 short": (entry_edit("sha256", "abc"), "'sha256' is 'abc', expected a SHA-256"),
    "probes missing": (entry_edit("probes", _DELETE), "grid 'g' has no 'probes'"),
    "probes a string": (entry_edit("probes", "four"), "'probes' is a string ('four'), expected a whole number"),
    "probes null": (entry_edit("probes", None), "'probes' is null, expected a whole number"),
    "probes an object": (entry_edit("probes", {}), "'probes' is an object, expected a whole number"),
    "probes a list": (entry_edit("probes", [4]), "'probes' is a list, expected a whole number"),
    "probes a float": (entry_edit("probes", 4.0), "'probes' is a number (4.0), expected a whole number"),
    "probes a bool": (entry_edit("probes", True), "'probes' is true, expected a whole number"),
    "probes negative": (entry_edit("probes", -4), "'probes' is -4, expected a whole number >= 0"),
    "probes deep": (entry_edit("probes", json.loads("[" * 400 + "]" * 400)), "'probes' is a list"),
    "done null": (entry_edit("done", None), "'done' is null, expected a whole number"),
    "done a string": (entry_edit("done", "4"), "'done' is a string ('4'), expected a whole number"),
    "done above probes": (entry_edit("done", 9), "'done' is 9 but 'probes' is 4"),
    "done negative": (entry_edit("done", -1), "'done' is -1, expected a whole number >= 0"),
    "scene null": (entry_edit("scene", None), "'scene' is null, expected a signature"),
    "scene a number": (entry_edit("scene", 1), "'scene' is a number (1), expected a signature"),
    "grid an object": (entry_edit("grid", {"a": 1}), "'grid' is an object, expected a signature"),
}


@pytest.mark.parametrize("case", sorted(CASES))
def test_damaged_manifest_is_reported_not_raised_and_a_bake_repairs_it(tmp_path, case):
    folder = str(tmp_path)
    edit, says = CASES[case]
    put(folder, edit(baked(folder)))
    e = probe_cache.read_grid(folder, "g", 4, "S", "G")
    assert e.status == "corrupt", (e.status, e.message)
    assert probe_cache.MANIFEST in e.message and says in e.message, e.message
    assert e.transfer is None and e.local is None
    got, msg = probe_cache.read_reflection(folder, "g")        # the shared manifest: no exception either
    assert got is None and msg
    # the next write (a bake) repairs it
    t, l = arrays(4, seed=1)
    probe_cache.write_grid(folder, "g", t, l, 4, 4, "S", "G")
    e = probe_cache.read_grid(folder, "g", 4, "S", "G")
    assert e.status == "ok", e.message
    np.testing.assert_array_equal(e.transfer, t.astype(np.float32))


def test_an_unreadable_manifest_is_kept_aside_when_a_bake_replaces_it(tmp_path):
    folder = str(tmp_path)
    baked(folder)
    put(folder, '{"version": 2, "grids": {"other": {"file": "oth')
    t, l = arrays(4)
    probe_cache.write_grid(folder, "g", t, l, 4, 4, "S", "G")
    with open(os.path.join(folder, probe_cache.DAMAGED_MANIFEST), encoding="utf-8") as f:
        assert f.read() == '{"version": 2, "grids": {"other": {"file": "oth'
    assert probe_cache.read_grid(folder, "g", 4, "S", "G").status == "ok"


def test_one_damaged_entry_leaves_the_other_grids_readable_and_kept(tmp_path):
    folder = str(tmp_path)
    t, l = arrays(4)
    probe_cache.write_grid(folder, "a", t, l, 4, 4, "S", "G")
    probe_cache.write_grid(folder, "b", t, l, 4, 4, "S", "G")
    m = json.loads((tmp_path / probe_cache.MANIFEST).read_text())
    m["grids"]["b"]["probes"] = "lots"
    put(folder, json.dumps(m))
    assert probe_cache.read_grid(folder, "a", 4, "S", "G").status == "ok"
    assert probe_cache.read_grid(folder, "b", 4, "S", "G").status == "corrupt"
    probe_cache.write_grid(folder, "a", t * 2, l, 4, 4, "S", "G")     # b's damaged entry is not dropped
    assert json.loads((tmp_path / probe_cache.MANIFEST).read_text())["grids"]["b"]["probes"] == "lots"
    probe_cache.write_grid(folder, "b", t, l, 4, 4, "S", "G")         # its own bake repairs it
    assert probe_cache.read_grid(folder, "b", 4, "S", "G").status == "ok"


def test_a_newer_format_is_refused_with_a_message_and_left_alone(tmp_path):
    folder = str(tmp_path)
    m = baked(folder)
    m["version"] = probe_cache.FORMAT_VERSION + 1
    put(folder, json.dumps(m))
    before = (tmp_path / probe_cache.MANIFEST).read_bytes()
    e = probe_cache.read_grid(folder, "g", 4, "S", "G")
    assert e.status == "newer" and not e.usable
    assert f"format {probe_cache.FORMAT_VERSION + 1}" in e.message and "newer Firmament" in e.message
    got, msg = probe_cache.read_reflection(folder, "g")
    assert got is None and "newer Firmament" in msg
    t, l = arrays(4)
    with pytest.raises(CacheError, match="newer Firmament"):
        probe_cache.write_grid(folder, "g", t, l, 4, 4, "S", "G")
    with pytest.raises(CacheError, match="newer Firmament"):
        probe_cache.check_writable(folder)
    assert (tmp_path / probe_cache.MANIFEST).read_bytes() == before         # nothing lost
    assert sorted(os.listdir(folder)) == sorted([probe_cache.MANIFEST, m["grids"]["g"]["file"]])


def test_row_count_mismatches_say_what_they_found(tmp_path):
    folder = str(tmp_path)
    m = baked(folder, n=4)
    # the grid now has 6 probes: stale, both counts named
    e = probe_cache.read_grid(folder, "g", 6, "S", "G")
    assert e.status == "stale" and "baked for 4 probes, the grid now has 6" in e.message
    # the EXR has 5 rows but its manifest entry says 4 (a file swapped under the manifest): damaged
    t, l = arrays(5)
    probe_cache.write_grid(folder, "five", t, l, 5, 5, "S", "G")
    five = json.loads((tmp_path / probe_cache.MANIFEST).read_text())["grids"]["five"]
    m["grids"]["g"]["file"], m["grids"]["g"]["sha256"] = five["file"], five["sha256"]
    m["grids"]["five"] = five
    put(folder, json.dumps(m))
    e = probe_cache.read_grid(folder, "g", 4, "S", "G")
    assert e.status == "corrupt" and "5 probe rows" in e.message and "says 4" in e.message, e.message
    # an image of the wrong width: its shape is named
    from core import exr
    path = os.path.join(folder, five["file"])
    exr.write_rgb(path, np.zeros((4, 20, 3), np.float32))
    m["grids"]["g"]["sha256"] = probe_cache.file_digest(path)
    put(folder, json.dumps(m))
    e = probe_cache.read_grid(folder, "g", 4, "S", "G")
    assert e.status == "corrupt" and "(4, 20, 3)" in e.message, e.message


REFLECTION_CASES = {
    "entry null": (None, "reflection probe 'r' is null, expected an object"),
    "size a string": ({"size": "4"}, "'size' is a string ('4'), expected a whole number"),
    "size zero": ({"size": 0}, "'size' is 0, expected a whole number >= 1"),
    "file a list": ({"file": []}, "'file' is a list, expected a file name"),
    "centre short": ({"centre": [0, 0]}, "'centre' is a list of 2, expected 3 numbers"),
    "box_min null": ({"box_min": None}, "'box_min' is null, expected 3 numbers"),
    "sky_colour strings": ({"sky_colour": ["a", "b", "c"]}, "'sky_colour' holds a string ('a'), expected 3 numbers"),
    "box_max missing": ({"box_max": _DELETE}, "reflection probe 'r' has no 'box_max'"),
}


@pytest.mark.parametrize("case", sorted(REFLECTION_CASES))
def test_damaged_reflection_entries_are_reported_not_raised(tmp_path, case):
    folder = str(tmp_path)
    key = np.ones((6, 2, 2, 3))
    probe_cache.write_reflection(folder, "r", key, np.ones((6, 2, 2)), np.ones((6, 2, 2)), (1, 1, 1), (0, 0, 0),
                                 (-1, -1, -1), (1, 1, 1))
    m = json.loads((tmp_path / probe_cache.MANIFEST).read_text())
    change, says = REFLECTION_CASES[case]
    if change is None:
        m["reflections"]["r"] = None
    else:
        for k, v in change.items():
            if v is _DELETE:
                del m["reflections"]["r"][k]
            else:
                m["reflections"]["r"][k] = v
    put(folder, json.dumps(m))
    got, msg = probe_cache.read_reflection(folder, "r")
    assert got is None and says in msg, msg
    probe_cache.write_reflection(folder, "r", key, np.ones((6, 2, 2)), np.ones((6, 2, 2)), (1, 1, 1), (0, 0, 0),
                                 (-1, -1, -1), (1, 1, 1))
    got, msg = probe_cache.read_reflection(folder, "r")
    assert msg == "" and got["key"].shape == (6, 2, 2, 3)


SIDECAR_CASES = {
    "not JSON": ("{", "not valid JSON"),
    "a list": ("[]", "is a list, expected an object"),
    "deep": ("[" * DEEP, "nested too deeply"),
    "start null": ({"start": None}, "'start' is null, expected a whole number"),
    "probes a string": ({"probes": "6"}, "'probes' is a string ('6'), expected a whole number"),
    "sha256 missing": ({"sha256": _DELETE}, "has no 'sha256'"),
    "stop past the grid": ({"stop": 60}, "covers probes 3..60 of a grid of 6"),
}


@pytest.mark.parametrize("case", sorted(SIDECAR_CASES))
def test_damaged_chunk_sidecars_are_a_cache_error_naming_the_file(tmp_path, case):
    folder = str(tmp_path)
    t, l = arrays(6)
    for a, b in probe_cache.chunk_ranges(6, 2):
        probe_cache.write_chunk(folder, "g", a, b, t[a:b], l[a:b], 6, "S", "G")
    side = tmp_path / "g.chunk-000003-000006.json"
    change, says = SIDECAR_CASES[case]
    if isinstance(change, str):
        side.write_text(change)
    else:
        meta = json.loads(side.read_text())
        for k, v in change.items():
            if v is _DELETE:
                del meta[k]
            else:
                meta[k] = v
        side.write_text(json.dumps(meta))
    with pytest.raises(CacheError) as info:
        probe_cache.merge_chunks(folder, "g", 6, "S", "G")
    assert "g.chunk-000003-000006" in str(info.value) and says in str(info.value), str(info.value)
    assert "g" not in probe_cache.read_manifest(folder)["grids"]             # nothing merged


def test_a_chunk_with_the_wrong_row_count_says_what_it_found(tmp_path):
    folder = str(tmp_path)
    t, l = arrays(6)
    probe_cache.write_chunk(folder, "g", 0, 3, t[:3], l[:3], 6, "S", "G")
    probe_cache.write_chunk(folder, "g", 3, 6, t[3:], l[3:], 6, "S", "G")
    from core import exr                                         # then 2 rows for the range of 3
    exr.write_rgb(str(tmp_path / "g.chunk-000003-000006.exr"), probe_cache.pack(t[3:5], l[3:5], 2)[::-1])
    side = tmp_path / "g.chunk-000003-000006.json"
    meta = json.loads(side.read_text())
    meta["sha256"] = probe_cache.file_digest(str(tmp_path / "g.chunk-000003-000006.exr"))
    side.write_text(json.dumps(meta))
    with pytest.raises(CacheError, match="2 probe rows, its range 3..6 needs 3"):
        probe_cache.merge_chunks(folder, "g", 6, "S", "G")


# any JSON value, anywhere in the manifest: read_grid answers with a status, a write repairs
_json = st.recursive(
    st.none() | st.booleans() | st.integers(-10, 10) | st.floats(allow_nan=False) | st.text(max_size=8),
    lambda inner: st.lists(inner, max_size=3) | st.dictionaries(st.sampled_from(
        ["version", "grids", "g", "file", "sha256", "probes", "done", "scene", "grid", "reflections", "x"]),
        inner, max_size=4),
    max_leaves=12)
_where = st.sampled_from(["whole", "version", "grids", "entry", "file", "sha256", "probes", "done", "scene", "grid"])


@settings(max_examples=150, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(where=_where, value=_json)
def test_any_json_anywhere_in_the_manifest_never_raises(where, value):
    with tempfile.TemporaryDirectory() as folder:
        m = baked(folder)
        if where == "whole":
            m = value
        elif where in ("version", "grids"):
            m[where] = value
        elif where == "entry":
            m["grids"]["g"] = value
        else:
            m["grids"]["g"][where] = value
        put(folder, json.dumps(m))
        e = probe_cache.read_grid(folder, "g", 4, "S", "G")
        assert e.status in STATUSES and (e.status == "ok" or e.message)
        got, msg = probe_cache.read_reflection(folder, "g")
        assert got is None and msg
        t, l = arrays(4)
        try:
            probe_cache.write_grid(folder, "g", t, l, 4, 4, "S", "G")
        except CacheError as exc:
            assert e.status == "newer" and "newer Firmament" in str(exc)
            return
        assert probe_cache.read_grid(folder, "g", 4, "S", "G").status == "ok"
