"""core.probe_cache: atomic EXR + manifest, and every way a cache can be bad reported, never raised."""
import json
import os

import numpy as np
import pytest

from core import probe_cache


def arrays(n, seed=0):
    rng = np.random.default_rng(seed)
    return rng.normal(size=(n, 9, 9)), rng.normal(size=(n, 9, 3))


def test_round_trip_is_float32_exact(tmp_path):
    t, l = arrays(7)
    probe_cache.write_grid(str(tmp_path), "g1", t, l, 7, 7, "S", "G", info={"mode": "BOTH"})
    e = probe_cache.read_grid(str(tmp_path), "g1", 7, "S", "G")
    assert e.status == "ok" and e.usable and e.message == ""
    np.testing.assert_array_equal(e.transfer, t.astype(np.float32))
    np.testing.assert_array_equal(e.local, l.astype(np.float32))
    m = json.loads((tmp_path / "manifest.json").read_text())
    assert m["grids"]["g1"]["mode"] == "BOTH" and m["grids"]["g1"]["done"] == 7
    assert not [p for p in os.listdir(tmp_path) if p.startswith(".tmp-")]     # no temporaries left


def test_partial_bake_is_reported_for_resuming(tmp_path):
    t, l = arrays(5)
    probe_cache.write_grid(str(tmp_path), "g", t, l, 5, 3, "S", "G")
    e = probe_cache.read_grid(str(tmp_path), "g", 5, "S", "G")
    assert e.status == "partial" and e.done == 3 and not e.usable
    assert "3 of 5" in e.message


def test_missing_stale_and_corrupt(tmp_path):
    folder = str(tmp_path)
    assert probe_cache.read_grid(folder, "nope", 4).status == "missing"
    t, l = arrays(4)
    probe_cache.write_grid(folder, "g", t, l, 4, 4, "S", "G")
    assert probe_cache.read_grid(folder, "g", 4, "S2", "G").status == "stale"
    assert "scene changed" in probe_cache.read_grid(folder, "g", 4, "S2", "G").message
    assert "grid changed" in probe_cache.read_grid(folder, "g", 4, "S", "G2").message
    assert probe_cache.read_grid(folder, "g", 5, "S", "G").status == "stale"      # resolution changed
    # a damaged EXR: checksum mismatch, named
    path = tmp_path / os.path.basename(probe_cache.entry_path(folder, "g"))
    assert path.name.startswith("g.") and path.suffix == ".exr"
    data = bytearray(path.read_bytes())
    data[len(data) // 2] ^= 0xFF
    path.write_bytes(bytes(data))
    e = probe_cache.read_grid(folder, "g", 4, "S", "G")
    assert e.status == "corrupt" and path.name in e.message and e.transfer is None
    # the file deleted
    path.unlink()
    assert probe_cache.read_grid(folder, "g", 4, "S", "G").status == "missing"
    # a manifest that is not JSON
    (tmp_path / "manifest.json").write_text("{not json")
    e = probe_cache.read_grid(folder, "g", 4, "S", "G")
    assert e.status == "corrupt" and "manifest" in e.message
    # ... and the next bake rebuilds it
    probe_cache.write_grid(folder, "g", t, l, 4, 4, "S", "G")
    assert probe_cache.read_grid(folder, "g", 4, "S", "G").status == "ok"


def test_garbage_with_a_matching_checksum_is_still_corrupt(tmp_path):
    folder = str(tmp_path)
    t, l = arrays(2)
    probe_cache.write_grid(folder, "g", t, l, 2, 2, "S", "G")
    path = tmp_path / os.path.basename(probe_cache.entry_path(folder, "g"))
    path.write_bytes(b"\x00junk" * 10)
    m = json.loads((tmp_path / "manifest.json").read_text())
    m["grids"]["g"]["sha256"] = probe_cache.file_digest(str(path))
    (tmp_path / "manifest.json").write_text(json.dumps(m))
    e = probe_cache.read_grid(folder, "g", 2, "S", "G")
    assert e.status == "corrupt" and path.name in e.message


def test_a_failed_write_leaves_the_old_bake(tmp_path, monkeypatch):
    folder = str(tmp_path)
    t, l = arrays(3)
    probe_cache.write_grid(folder, "g", t, l, 3, 3, "S", "G")
    from core import exr

    def boom(*a, **k):
        raise OSError("disk full")
    monkeypatch.setattr(exr, "write_rgb", boom)
    with pytest.raises(OSError, match="disk full"):
        probe_cache.write_grid(folder, "g", t * 2, l, 3, 3, "S", "G")
    monkeypatch.undo()
    e = probe_cache.read_grid(folder, "g", 3, "S", "G")
    assert e.status == "ok"
    np.testing.assert_array_equal(e.transfer, t.astype(np.float32))
    assert not [p for p in os.listdir(tmp_path) if p.startswith(".tmp-")]


def test_chunk_ranges_cover_exactly_once():
    for count, chunks in [(10, 3), (7, 7), (5, 9), (4096, 16), (1, 1)]:
        r = probe_cache.chunk_ranges(count, chunks)
        assert r[0][0] == 0 and r[-1][1] == count
        assert all(a < b for a, b in r) and all(r[i][1] == r[i + 1][0] for i in range(len(r) - 1))
        assert max(b - a for a, b in r) - min(b - a for a, b in r) <= 1


def test_merge_checks_coverage_signatures_and_damage(tmp_path):
    folder = str(tmp_path)
    t, l = arrays(6)
    for a, b in probe_cache.chunk_ranges(6, 3)[:2]:
        probe_cache.write_chunk(folder, "g", a, b, t[a:b], l[a:b], 6, "S", "G")
    try:
        probe_cache.merge_chunks(folder, "g", 6, "S", "G")
        raise AssertionError("merged a grid with a missing chunk")
    except ValueError as exc:
        assert "cover 4 of 6" in str(exc)
    probe_cache.write_chunk(folder, "g", 4, 6, t[4:], l[4:], 6, "S-other", "G")
    try:
        probe_cache.merge_chunks(folder, "g", 6, "S", "G")
        raise AssertionError("merged chunks of another scene")
    except ValueError as exc:
        assert "another version" in str(exc)
    probe_cache.write_chunk(folder, "g", 4, 6, t[4:], l[4:], 6, "S", "G")
    assert probe_cache.merge_chunks(folder, "g", 6, "S", "G") == 6
    e = probe_cache.read_grid(folder, "g", 6, "S", "G")
    assert e.status == "ok"
    np.testing.assert_array_equal(e.transfer, t.astype(np.float32))
    assert not [n for n in os.listdir(folder) if ".chunk-" in n]


def test_reflection_probe_round_trip_and_damage(tmp_path):
    folder = str(tmp_path)
    rng = np.random.default_rng(9)
    key = rng.uniform(0, 5, (6, 4, 4, 3))
    ratio = rng.uniform(0, 2, (6, 4, 4))
    mask = (rng.uniform(size=(6, 4, 4)) > 0.5).astype(float)
    t, l = arrays(2)
    probe_cache.write_grid(folder, "g", t, l, 2, 2, "S", "G")          # grids and reflections share the manifest
    probe_cache.write_reflection(folder, "r", key, ratio, mask, (0.5, 0.6, 0.7), (0, 0, 1), (-2, -2, 0), (2, 2, 3))
    got, msg = probe_cache.read_reflection(folder, "r")
    assert msg == ""
    np.testing.assert_array_equal(got["key"], key.astype(np.float32))
    np.testing.assert_array_equal(got["ratio"], ratio.astype(np.float32))
    np.testing.assert_array_equal(got["mask"], mask)
    np.testing.assert_allclose(got["box_max"], (2, 2, 3))
    assert probe_cache.read_grid(folder, "g", 2, "S", "G").status == "ok"
    path = tmp_path / os.path.basename(probe_cache.entry_path(folder, "r", "reflections"))
    data = bytearray(path.read_bytes())
    data[-10] ^= 0xFF
    path.write_bytes(bytes(data))
    got, msg = probe_cache.read_reflection(folder, "r")
    assert got is None and "checksum" in msg
    got, msg = probe_cache.read_reflection(folder, "nope")
    assert got is None and "not baked" in msg


def test_validity_round_trip_and_format_1_files(tmp_path):
    folder = str(tmp_path)
    t, l = arrays(4)
    valid = np.array([True, False, True, False])
    probe_cache.write_grid(folder, "g", t, l, 4, 4, "S", "G", validity=valid)
    e = probe_cache.read_grid(folder, "g", 4, "S", "G")
    np.testing.assert_array_equal(e.validity, valid)
    # a format-1 image (36 texels, no validity) still reads, as all valid
    old = probe_cache.pack(t, l, 4)[:, :36]
    t2, l2 = probe_cache.unpack(old)
    np.testing.assert_array_equal(t2, t.astype(np.float32))
    assert probe_cache.unpack_validity(old).all()
    # chunks carry it through the merge
    for a, b in probe_cache.chunk_ranges(4, 2):
        probe_cache.write_chunk(folder, "c", a, b, t[a:b], l[a:b], 4, "S", "G", validity=valid[a:b])
    probe_cache.merge_chunks(folder, "c", 4, "S", "G")
    np.testing.assert_array_equal(probe_cache.read_grid(folder, "c", 4, "S", "G").validity, valid)


def test_earlier_layouts_read_and_the_next_write_removes_what_they_left(tmp_path):
    folder = str(tmp_path)
    t, l = arrays(3)
    probe_cache.write_grid(folder, "g", t, l, 3, 3, "S", "G")
    probe_cache.write_grid(folder, "other", t, l, 3, 3, "S", "G")
    probe_cache.write_chunk(folder, "other", 0, 2, t[:2], l[:2], 3, "S", "G")
    # the layout before versioned names: <uid>.exr, and the temporaries killed writes left then
    m = json.loads((tmp_path / "manifest.json").read_text())
    os.replace(os.path.join(folder, m["grids"]["g"]["file"]), tmp_path / "g.exr")
    m["grids"]["g"]["file"] = "g.exr"
    (tmp_path / "manifest.json").write_text(json.dumps(m))
    for junk in (".tmp-ab_cd123", ".tmp-x1y2z3w4.exr", "tmpq9w8e7r6.exr"):
        (tmp_path / junk).write_bytes(b"half a write")
    e = probe_cache.read_grid(folder, "g", 3, "S", "G")
    assert e.status == "ok" and e.path == str(tmp_path / "g.exr")
    kept = {m["grids"]["other"]["file"], "other.chunk-000000-000002.exr", "other.chunk-000000-000002.json"}
    probe_cache.write_grid(folder, "g", t * 2, l, 3, 3, "S", "G")
    assert set(os.listdir(folder)) == kept | {"manifest.json", os.path.basename(probe_cache.entry_path(folder, "g"))}
    np.testing.assert_array_equal(probe_cache.read_grid(folder, "g", 3, "S", "G").transfer, (t * 2).astype(np.float32))
    assert probe_cache.read_grid(folder, "other", 3, "S", "G").status == "ok"


def test_a_cache_id_that_cannot_name_a_file_is_refused_before_writing(tmp_path):
    t, l = arrays(2)
    for uid in ("../up", "a/b", ".hidden", "", "c:d"):
        with pytest.raises(probe_cache.CacheError, match="cannot name a file"):
            probe_cache.write_grid(str(tmp_path), uid, t, l, 2, 2, "S", "G")
        with pytest.raises(probe_cache.CacheError, match="cannot name a file"):
            probe_cache.check_writable(str(tmp_path), uid)
    assert os.listdir(tmp_path) == []


def test_the_next_write_of_any_grid_removes_what_another_grids_killed_write_left(tmp_path):
    folder = str(tmp_path)
    t, l = arrays(3)
    probe_cache.write_grid(folder, "a", t, l, 3, 3, "S", "G")
    a_file = os.path.basename(probe_cache.entry_path(folder, "a"))
    # what kills of writes of "a" (a re-bake) and of "new" (a first bake) leave before their manifests
    left = ["a.0123456789abcdef.exr", "new.fedcba9876543210.exr", ".tmp-a.exr-k1ll3d_x", ".tmp-manifest.json-abcdefgh"]
    chunk = ["b.chunk-000000-000002.exr", ".tmp-b.chunk-000000-000002.exr-abcdefgh"]     # a farm's: not ours
    for name in left + chunk:
        (tmp_path / name).write_bytes(b"partial")
    probe_cache.write_grid(folder, "b", t, l, 3, 3, "S", "G")
    b_file = os.path.basename(probe_cache.entry_path(folder, "b"))
    assert set(os.listdir(folder)) == {"manifest.json", a_file, b_file, *chunk}
    # with an entry whose file cannot be told, only the writer's own leftovers go: nothing is lost
    m = json.loads((tmp_path / "manifest.json").read_text())
    m["grids"]["a"]["file"] = None
    (tmp_path / "manifest.json").write_text(json.dumps(m))
    for name in left:
        (tmp_path / name).write_bytes(b"partial")
    probe_cache.write_grid(folder, "b", t * 2, l, 3, 3, "S", "G")
    assert set(os.listdir(folder)) == {"manifest.json", a_file, os.path.basename(probe_cache.entry_path(folder, "b")),
                                       "a.0123456789abcdef.exr", "new.fedcba9876543210.exr", *chunk}


def test_sun_transfer_round_trip_and_format_2_files(tmp_path):
    folder = str(tmp_path)
    t, l = arrays(4)
    sun = np.random.default_rng(3).normal(size=(4, 9, 9))
    probe_cache.write_grid(folder, "g", t, l, 4, 4, "S", "G", sun=sun)
    e = probe_cache.read_grid(folder, "g", 4, "S", "G")
    assert e.status == "ok"
    np.testing.assert_array_equal(e.sun, sun.astype(np.float32))
    np.testing.assert_array_equal(e.transfer, t.astype(np.float32))
    # a format-2 image (37 texels: no sun transfer) reads, without one, its validity intact
    old = probe_cache.pack(t, l, 4, validity=[True, False, True, True], sun=sun)[:, :37]
    assert probe_cache.unpack_sun(old) is None
    assert list(probe_cache.unpack_validity(old)) == [True, False, True, True]
    # chunks carry it through the merge
    for a, b in probe_cache.chunk_ranges(4, 2):
        probe_cache.write_chunk(folder, "c", a, b, t[a:b], l[a:b], 4, "S", "G", sun=sun[a:b])
    probe_cache.merge_chunks(folder, "c", 4, "S", "G")
    np.testing.assert_array_equal(probe_cache.read_grid(folder, "c", 4, "S", "G").sun, sun.astype(np.float32))
    # a non-finite sun transfer is damage
    bad = sun.copy()
    bad[1, 2, 3] = np.nan
    probe_cache.write_grid(folder, "n", t, l, 4, 4, "S", "G", sun=bad)
    assert probe_cache.read_grid(folder, "n", 4, "S", "G").status == "corrupt"
