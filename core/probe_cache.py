"""The on-disk cache of baked probe grids: one EXR per grid and a JSON manifest, written so that a
crash at any moment leaves either the old bake or the new one, never a mismatched pair.

Layout (next to the .blend, ``//firmament_cache/``): ``<uid>.<sha16>.exr`` (the first 16 hex digits
of the file's SHA-256: a new bake is a new file) holds one row per probe, 64 RGB texels: the 9x9 PRT
transfer (81 floats, texels 0-26), the local-light radiance SH (9 x RGB, texels 27-35), the
probe's validity (texel 36, R: 0 inside geometry; format 1 files without it read as all valid),
then the 9x9 sun transfer (texels 37-63: the light of a directional lamp that reaches the probe
after at least one bounce, core.probe_grid; format 2 files without it read as none), float32, in
the grid's LOCAL frame (core.probe_grid). ``manifest.json`` ({"version": 3, "grids":
{uid: entry}, "reflections": {uid: entry}}) names each grid's file, its SHA-256, the probe count and
how many probes are baked (a cancelled bake keeps its finished probes: ``done`` < ``probes`` and a
resumed bake goes on from there), and the signatures of the scene and of the grid at bake time (a
change makes it STALE). Caches of earlier versions (``<uid>.exr``) read as they are.

A write puts the EXR under its new name first (temporary file, fsync, os.replace), then replaces the
manifest (the same way) and only then deletes what the manifest does not name: that grid's older
EXRs, the EXRs and temporaries (``.tmp-*``) killed writes left (farm chunks excepted). A kill
before the manifest lands leaves the old manifest naming the old, untouched EXR. One process
writes a folder's manifest at a time (Blender's bake, or a farm's merge); farm chunks
(``write_chunk``) may be written side by side.

``read_grid`` / ``read_reflection`` never raise for a bad cache: read_grid returns a CacheEntry whose
status is "ok", "partial", "missing", "stale", "corrupt" (a damaged manifest, entry or file: the
message names the file and says what it found) or "newer" (a manifest from a newer Firmament: not
read, not overwritten), so the caller can fall back to sky-only lighting; the next bake replaces a
damaged manifest (an unreadable one is kept as ``manifest.damaged.json``). Errors that are raised
(a write refused, a farm merge) are CacheError, a ValueError that names the file.
"""
import hashlib
import json
import math
import os
import re
import tempfile
from dataclasses import dataclass

import numpy as np

__all__ = ["CACHE_DIRNAME", "MANIFEST", "DAMAGED_MANIFEST", "FORMAT_VERSION", "TEXELS_PER_PROBE", "STATUSES",
           "CacheError", "NewerFormatError", "pack", "unpack", "write_grid", "read_grid", "CacheEntry",
           "read_manifest", "check_writable", "entry_path", "file_digest", "write_chunk", "merge_chunks",
           "chunk_ranges", "unpack_validity", "unpack_sun", "write_reflection", "read_reflection"]

CACHE_DIRNAME = "firmament_cache"
MANIFEST = "manifest.json"
DAMAGED_MANIFEST = "manifest.damaged.json"   # an unreadable manifest, kept when a bake replaces it
FORMAT_VERSION = 3
TEXELS_PER_PROBE = 64          # 27 transfer + 9 local SH + 1 validity (R) + 27 sun transfer
_V2_TEXELS = 37                # format 2: no sun transfer
STATUSES = ("ok", "partial", "missing", "stale", "corrupt", "newer")


class CacheError(ValueError):
    """A probe cache that cannot be read or written; the message names the file and what was found."""


class NewerFormatError(CacheError):
    """A manifest written by a newer Firmament (a format version above FORMAT_VERSION)."""


def pack(transfer, local, count, validity=None, sun=None):
    """(count, 64, 3) float32 image of a grid's probes (missing parts are zeros; validity: 1 for a
    probe in free space, 0 for one inside geometry, default all valid; sun: the sun transfer)."""
    img = np.zeros((count, TEXELS_PER_PROBE, 3), np.float32)
    if sun is not None:
        img[:, 37:64, :] = np.asarray(sun, np.float32).reshape(count, 81).reshape(count, 27, 3)
    img[:, 36, 0] = 1.0 if validity is None else np.asarray(validity, np.float32).reshape(count)
    if transfer is not None:
        img[:, :27, :] = np.asarray(transfer, np.float32).reshape(count, 81).reshape(count, 27, 3)
    if local is not None:
        img[:, 27:36, :] = np.asarray(local, np.float32).reshape(count, 9, 3)
    return img


def unpack(image):
    """(transfer (P, 9, 9), local (P, 9, 3)) float64 from a pack() image."""
    img = np.asarray(image, float)
    if img.ndim != 3 or img.shape[1:] not in ((TEXELS_PER_PROBE, 3), (_V2_TEXELS, 3), (36, 3)):
        raise ValueError(f"probe cache image has shape {img.shape}, expected (probes, {TEXELS_PER_PROBE}, 3)")
    p = img.shape[0]
    return img[:, :27, :].reshape(p, 81).reshape(p, 9, 9), img[:, 27:36, :].reshape(p, 9, 3)


def unpack_validity(image):
    """(P,) bool: which probes of a pack() image are in free space (format 1 files: all)."""
    img = np.asarray(image, float)
    if img.shape[1] < _V2_TEXELS:
        return np.ones(img.shape[0], bool)
    return img[:, 36, 0] > 0.5


def unpack_sun(image):
    """(P, 9, 9) float64 sun transfer of a pack() image, or None for a file from before it (format 2)."""
    img = np.asarray(image, float)
    if img.shape[1] < TEXELS_PER_PROBE:
        return None
    p = img.shape[0]
    return img[:, 37:64, :].reshape(p, 81).reshape(p, 9, 9)


def file_digest(path):
    h = hashlib.sha256()
    with open(path, "rb") as f:
        for block in iter(lambda: f.read(1 << 20), b""):
            h.update(block)
    return h.hexdigest()


# ---------------------------------------------------------------------------------------------
# what a damaged file holds, said in words; field checks that raise CacheError
# ---------------------------------------------------------------------------------------------

def _what(value):
    """A JSON value as a message names it: null, true, a number (3), a string ('x'), a list, an object."""
    if value is None:
        return "null"
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, (int, float)):
        return f"a number ({value!r})" if len(repr(value)) <= 24 else "a very long number"
    if isinstance(value, str):
        return f"a string ({_short(value)})"
    if isinstance(value, list):
        return "a list"
    if isinstance(value, dict):
        return "an object"
    return type(value).__name__


def _short(text, limit=40):
    r = repr(text)
    return r if len(r) <= limit else r[:limit - 4] + "...'"


def _is_int(value):
    return isinstance(value, int) and not isinstance(value, bool)


def _field(entry, key, where):
    if key not in entry:
        raise CacheError(f"{where} has no {key!r}")
    return entry[key]


def _int_field(entry, key, where, minimum=0):
    v = _field(entry, key, where)
    if not _is_int(v):
        raise CacheError(f"{where}: {key!r} is {_what(v)}, expected a whole number")
    if v < minimum:
        raise CacheError(f"{where}: {key!r} is {v}, expected a whole number >= {minimum}")
    return v


def _plain_name(name):
    return (isinstance(name, str) and name not in ("", ".", "..") and not name.startswith(".")
            and name == os.path.basename(name) and not any(c in name for c in "/\\\0:"))


def _file_field(entry, where, folder):
    v = _field(entry, "file", where)
    if not isinstance(v, str):
        raise CacheError(f"{where}: 'file' is {_what(v)}, expected a file name")
    if not _plain_name(v):
        raise CacheError(f"{where}: 'file' is {_short(v)}, expected a file name in {folder}")
    return v


def _sha_field(entry, where):
    v = _field(entry, "sha256", where)
    if not isinstance(v, str):
        raise CacheError(f"{where}: 'sha256' is {_what(v)}, expected a SHA-256 (64 hex digits)")
    if not re.fullmatch(r"[0-9a-f]{64}", v):
        raise CacheError(f"{where}: 'sha256' is {_short(v)}, expected a SHA-256 (64 hex digits)")
    return v


def _str_field(entry, key, where):
    v = _field(entry, key, where)
    if not isinstance(v, str):
        raise CacheError(f"{where}: {key!r} is {_what(v)}, expected a signature (a string)")
    return v


def _vector_field(entry, key, where, n=3):
    v = _field(entry, key, where)
    if not isinstance(v, list):
        raise CacheError(f"{where}: {key!r} is {_what(v)}, expected {n} numbers")
    if len(v) != n:
        raise CacheError(f"{where}: {key!r} is a list of {len(v)}, expected {n} numbers")
    for x in v:
        if not isinstance(x, (int, float)) or isinstance(x, bool) or not math.isfinite(x):
            raise CacheError(f"{where}: {key!r} holds {_what(x)}, expected {n} numbers")
    return np.array(v, float)


def _object(value, where):
    if not isinstance(value, dict):
        raise CacheError(f"{where} is {_what(value)}, expected an object")
    return value


def _load_json(path, what):
    """The JSON value of a file; CacheError naming it when it cannot be read or parsed."""
    try:
        with open(path, "rb") as f:
            text = f.read().decode("utf-8")
    except (OSError, UnicodeDecodeError) as exc:
        raise CacheError(f"{path}: {what} cannot be read ({exc})") from None
    try:
        return json.loads(text)
    except RecursionError:
        raise CacheError(f"{path}: {what} is nested too deeply to be read (damaged)") from None
    except ValueError as exc:              # json.JSONDecodeError, or an integer too long to convert
        raise CacheError(f"{path}: {what} is not valid JSON ({exc})") from None


def _newer_message(path, version):
    return (f"{path}: the probe cache was written by a newer Firmament (format {version}; this one reads "
            f"formats 1 to {FORMAT_VERSION}): update Firmament, or delete the manifest to bake again here")


def _empty_manifest():
    return {"version": FORMAT_VERSION, "grids": {}}


def read_manifest(folder):
    """The manifest dict ({"version": 2, "grids": {uid: entry}, "reflections": ...}); an empty one when
    missing. Raises CacheError naming the file when it is not valid JSON of that shape (NewerFormatError
    for a newer format); the entries themselves are checked by read_grid / read_reflection."""
    path = os.path.join(folder, MANIFEST)
    if not os.path.exists(path):
        return _empty_manifest()
    data = _object(_load_json(path, "the probe cache manifest"), f"{path}: the probe cache manifest")
    where = f"{path}: the probe cache manifest"
    if "version" not in data:
        raise CacheError(f"{where} has no 'version'")
    version = data["version"]
    if not _is_int(version):
        raise CacheError(f"{where}'s 'version' is {_what(version)}, expected a whole number")
    if version > FORMAT_VERSION:
        raise NewerFormatError(_newer_message(path, version))
    if version < 1:
        raise CacheError(f"{where}'s 'version' is {version}, expected a format from 1 to {FORMAT_VERSION}")
    if "grids" not in data:
        raise CacheError(f"{where} has no 'grids' table")
    _object(data["grids"], f"{where}'s 'grids'")
    if "reflections" in data:
        _object(data["reflections"], f"{where}'s 'reflections'")
    return data


def _manifest_for_update(folder, keep_damaged=True):
    """(manifest, intact) a write starts from. Damage is repaired: what cannot be read is dropped (the
    file kept as DAMAGED_MANIFEST when anything is, unless keep_damaged is False); one damaged entry
    stays as it is for its own bake to replace. ``intact``: every entry names its file, so a file no
    entry names is a leftover. Raises NewerFormatError for a newer format (nothing is written then)."""
    path = os.path.join(folder, MANIFEST)
    if not os.path.exists(path):
        return _empty_manifest(), True
    try:
        data = _load_json(path, "the probe cache manifest")
    except CacheError:
        data = None
    if isinstance(data, dict) and _is_int(data.get("version")) and data["version"] > FORMAT_VERSION:
        raise NewerFormatError(_newer_message(path, data["version"]))
    grids = data.get("grids") if isinstance(data, dict) else None
    reflections = data.get("reflections", {}) if isinstance(data, dict) else {}
    manifest = {"version": FORMAT_VERSION, "grids": grids if isinstance(grids, dict) else {}}
    if isinstance(reflections, dict) and reflections:
        manifest["reflections"] = reflections
    dropped = not isinstance(grids, dict) or not isinstance(reflections, dict)
    if dropped and keep_damaged:
        try:
            with open(path, "rb") as f:
                damaged = f.read()
            _atomic_write_bytes(folder, DAMAGED_MANIFEST, damaged)
        except OSError:
            pass                         # keeping a copy is a courtesy; the repair goes on
    intact = not dropped and all(isinstance(e, dict) and isinstance(e.get("file"), str)
                                 for table in (grids, reflections) for e in table.values())
    return manifest, intact


def check_writable(folder, uid=None):
    """Raise CacheError when a bake could not be stored: a manifest from a newer Firmament, or a cache
    ID that cannot name a file. Call it before a long bake, not after; it changes nothing."""
    if uid is not None:
        _check_uid(uid)
    _manifest_for_update(folder, keep_damaged=False)


def _check_uid(uid):
    if not _plain_name(uid):
        raise CacheError(f"the cache ID {_short(uid) if isinstance(uid, str) else _what(uid)} cannot name a "
                         "file (use letters, digits, '_' and '-')")


def entry_path(folder, uid, table="grids"):
    """The file the manifest names for ``uid`` ("grids" or "reflections"), or None; never raises."""
    try:
        entry = read_manifest(folder).get(table, {}).get(uid)
        return os.path.join(folder, _file_field(_object(entry, "entry"), "entry", folder))
    except CacheError:
        return None


# ---------------------------------------------------------------------------------------------
# writing: the EXR under a new name, then the manifest, then what is left over
# ---------------------------------------------------------------------------------------------

def _fsync_dir(folder):
    """Make the renames in ``folder`` durable (POSIX; Windows cannot open a folder: nothing to do)."""
    try:
        fd = os.open(folder, os.O_RDONLY)
    except OSError:
        return
    try:
        os.fsync(fd)
    except OSError:
        pass
    finally:
        os.close(fd)


def _fsync_file(path):
    with open(path, "rb") as f:
        os.fsync(f.fileno())


def _temporary(folder, name):
    """A new temporary file ``.tmp-<name>-XXXXXXXX`` in ``folder`` (closed); its path."""
    fd, tmp = tempfile.mkstemp(prefix=f".tmp-{name}-", dir=folder)
    os.close(fd)
    os.chmod(tmp, 0o644)
    return tmp


def _atomic_write_bytes(folder, name, data):
    os.makedirs(folder, exist_ok=True)
    tmp = _temporary(folder, name)
    try:
        with open(tmp, "wb") as f:
            f.write(data)
            f.flush()
            os.fsync(f.fileno())
        os.replace(tmp, os.path.join(folder, name))
    except BaseException:
        if os.path.exists(tmp):
            os.remove(tmp)
        raise
    _fsync_dir(folder)


def _write_exr_temporary(folder, name, image):
    """An (H, W, 3) image (row 0 at the TOP) as EXR in a synced temporary file; (tmp path, SHA-256)."""
    from . import exr
    os.makedirs(folder, exist_ok=True)
    tmp = _temporary(folder, name)
    try:
        exr.write_rgb(tmp, np.asarray(image)[::-1], atomic=False)       # exr rows are bottom-up
        _fsync_file(tmp)
        return tmp, file_digest(tmp)
    except BaseException:
        if os.path.exists(tmp):
            os.remove(tmp)
        raise


def _write_exr_versioned(folder, uid, image):
    """Write a grid's or reflection's image as ``<uid>.<sha16>.exr``; (file name, SHA-256). An existing
    file of that name holds the same bytes; the manifest does not name it yet."""
    tmp, digest = _write_exr_temporary(folder, f"{uid}.exr", image)
    name = f"{uid}.{digest[:16]}.exr"
    try:
        os.replace(tmp, os.path.join(folder, name))
    except BaseException:
        if os.path.exists(tmp):
            os.remove(tmp)
        raise
    _fsync_dir(folder)
    return name, digest


def _atomic_write_exr(path, image):
    """Write an image to ``path`` via a synced temporary file and os.replace; returns its SHA-256."""
    folder, name = os.path.split(path)
    tmp, digest = _write_exr_temporary(folder, name, image)
    try:
        os.replace(tmp, path)
    except BaseException:
        if os.path.exists(tmp):
            os.remove(tmp)
        raise
    _fsync_dir(folder)
    return digest


_LEGACY_TEMPORARY = re.compile(r"\.tmp-[a-z0-9_]{8}(\.exr)?|tmp[a-z0-9_]{8}\.exr")   # before the named ones
_VERSIONED = re.compile(r"(?P<uid>.+)\.[0-9a-f]{16}\.exr")
_IMAGE_TEMPORARY = re.compile(r"\.tmp-(?P<uid>.+)\.exr-[a-z0-9_]{8}")      # a grid's or reflection's
_CHUNK = re.compile(r".*\.chunk-\d{6}-\d{6}")


def _commit(folder, uid, manifest, intact):
    """Replace the manifest, then delete what killed or earlier writes left: EXRs of ``uid`` the
    manifest no longer names, the temporaries of grid, reflection and manifest writes and, when every
    entry of the manifest named its file (``intact``), any grid's or reflection's EXR it does not name
    (another grid's write killed before its manifest landed). Farm chunks and their temporaries are
    merge_chunks' to delete."""
    _atomic_write_bytes(folder, MANIFEST, json.dumps(manifest, indent=1, sort_keys=True).encode("utf-8"))
    tables = [manifest.get(t, {}) for t in ("grids", "reflections")]
    named = {e.get("file") for table in tables if isinstance(table, dict) for e in table.values()
             if isinstance(e, dict) and isinstance(e.get("file"), str)}
    for name in os.listdir(folder):
        if name in named:
            continue
        versioned, temporary = _VERSIONED.fullmatch(name), _IMAGE_TEMPORARY.fullmatch(name)
        leftover = (name == f"{uid}.exr" or name.startswith((f".tmp-{MANIFEST}-", f".tmp-{DAMAGED_MANIFEST}-"))
                    or _LEGACY_TEMPORARY.fullmatch(name)
                    or (temporary is not None and not _CHUNK.fullmatch(temporary["uid"]))
                    or (versioned is not None and (intact or versioned["uid"] == uid)))
        if leftover:
            try:
                os.remove(os.path.join(folder, name))
            except OSError:
                pass                     # gone already, or locked: the next write tries again


def write_grid(folder, uid, transfer, local, count, done, scene_signature, grid_signature, info=None,
               validity=None, sun=None):
    """Store a grid's bake (``done``: probes baked so far): its EXR, then its manifest entry; returns
    the EXR's path. Raises CacheError, before writing anything, for a manifest from a newer Firmament
    or a cache ID that cannot name a file."""
    _check_uid(uid)
    os.makedirs(folder, exist_ok=True)
    manifest, intact = _manifest_for_update(folder)
    name, digest = _write_exr_versioned(folder, uid, pack(transfer, local, count, validity, sun))
    manifest["grids"][uid] = {**(info or {}), "file": name, "sha256": digest, "probes": int(count),
                              "done": int(done), "scene": scene_signature, "grid": grid_signature}
    _commit(folder, uid, manifest, intact)
    return os.path.join(folder, name)


@dataclass
class CacheEntry:
    status: str                    # one of STATUSES
    message: str = ""
    transfer: np.ndarray = None
    local: np.ndarray = None
    done: int = 0
    probes: int = 0
    validity: np.ndarray = None    # (P,) bool, False for probes found inside geometry
    path: str = None               # the EXR the manifest names (None when it names none)
    sun: np.ndarray = None         # (P, 9, 9) sun transfer (None: a bake from before it)

    @property
    def usable(self):
        return self.status == "ok"


def _grid_entry(entry, where, folder):
    """A manifest's grid entry (an object), checked: {file, sha256, probes, done, scene, grid}; CacheError."""
    out = {"file": _file_field(entry, where, folder), "sha256": _sha_field(entry, where),
           "probes": _int_field(entry, "probes", where), "done": _int_field(entry, "done", where),
           "scene": _str_field(entry, "scene", where), "grid": _str_field(entry, "grid", where)}
    if out["done"] > out["probes"]:
        raise CacheError(f"{where}: 'done' is {out['done']} but 'probes' is {out['probes']}")
    return out


def read_grid(folder, uid, count, scene_signature=None, grid_signature=None):
    """Load a grid's bake; never raises for a bad cache (see the module docstring).

    scene_signature / grid_signature: the current ones (None: not checked). A partial bake whose
    signatures match comes back as "partial" with its arrays and ``done``, for resuming."""
    manifest_path = os.path.join(folder, MANIFEST)
    try:
        manifest = read_manifest(folder)
    except NewerFormatError as exc:
        return CacheEntry("newer", str(exc))
    except CacheError as exc:
        return CacheEntry("corrupt", f"{exc}: bake again to replace it")
    if uid not in manifest["grids"]:
        return CacheEntry("missing", f"grid not baked yet (no entry in {manifest_path})")
    try:
        entry = _object(manifest["grids"][uid], f"{manifest_path}: the entry of grid {uid!r}")
        entry = _grid_entry(entry, f"{manifest_path}: grid {uid!r}", folder)
    except CacheError as exc:
        return CacheEntry("corrupt", f"{exc}: bake again to replace it")
    path = os.path.join(folder, entry["file"])
    if not os.path.isfile(path):
        return CacheEntry("missing", f"{path}: the baked file is missing", path=path)
    try:
        if file_digest(path) != entry["sha256"]:
            return CacheEntry("corrupt", f"{path}: the file does not match its checksum (changed or damaged)",
                              path=path)
        from . import exr
        image = exr.read_rgb(path)[::-1]
        transfer, local = unpack(image)
        validity = unpack_validity(image)
        sun = unpack_sun(image)
    except (OSError, ValueError) as exc:
        return CacheEntry("corrupt", f"{path}: {exc}", path=path)
    probes, done = entry["probes"], entry["done"]
    if len(transfer) != probes:
        return CacheEntry("corrupt", f"{path}: the file has {len(transfer)} probe rows, its manifest entry says "
                                     f"{probes}", path=path)
    if probes != count:
        return CacheEntry("stale", f"{path}: baked for {probes} probes, the grid now has {count}", done=0,
                          probes=count, path=path)
    if not np.all(np.isfinite(transfer)) or not np.all(np.isfinite(local)) or \
            (sun is not None and not np.all(np.isfinite(sun))):
        return CacheEntry("corrupt", f"{path}: non-finite values in the bake", path=path)
    if (scene_signature is not None and entry["scene"] != scene_signature) or \
            (grid_signature is not None and entry["grid"] != grid_signature):
        what = "scene" if scene_signature is not None and entry["scene"] != scene_signature else "grid"
        return CacheEntry("stale", f"the {what} changed since the bake ({path}): bake again",
                          transfer, local, done, probes, validity, path, sun)
    status = "ok" if done >= probes else "partial"
    msg = "" if status == "ok" else f"{done} of {probes} probes baked (cancelled): bake again to resume"
    return CacheEntry(status, msg, transfer, local, done, probes, validity, path, sun)


# ---------------------------------------------------------------------------------------------
# scale-out: a bake split into chunks baked by separate processes (a render farm), then merged
# ---------------------------------------------------------------------------------------------

def chunk_ranges(count, chunks):
    """[(start, stop)] splitting ``count`` probes into ``chunks`` contiguous, near-equal ranges."""
    chunks = max(1, min(int(chunks), int(count)))
    edges = np.linspace(0, count, chunks + 1).round().astype(int)
    return [(int(a), int(b)) for a, b in zip(edges[:-1], edges[1:]) if b > a]


def _chunk_name(uid, start, stop):
    return f"{uid}.chunk-{start:06d}-{stop:06d}"


def write_chunk(folder, uid, start, stop, transfer, local, count, scene_signature, grid_signature,
                validity=None, sun=None):
    """One process's share: probes [start, stop) as ``<uid>.chunk-<start>-<stop>.exr`` plus a JSON
    sidecar with the signatures it was baked under and the EXR's SHA-256, written after the EXR (a
    kill between the two leaves a chunk that merge_chunks calls damaged: bake it again)."""
    _check_uid(uid)
    n = stop - start
    name = _chunk_name(uid, start, stop)
    digest = _atomic_write_exr(os.path.join(folder, name + ".exr"), pack(transfer, local, n, validity, sun))
    meta = {"uid": uid, "start": int(start), "stop": int(stop), "probes": int(count), "sha256": digest,
            "scene": scene_signature, "grid": grid_signature}
    _atomic_write_bytes(folder, name + ".json", json.dumps(meta, sort_keys=True).encode("utf-8"))
    return os.path.join(folder, name + ".exr")


def _chunk_meta(folder, name, uid):
    """A chunk sidecar, checked against its own name; CacheError naming it."""
    path = os.path.join(folder, name)
    where = f"{path}: the chunk's sidecar"
    meta = _object(_load_json(path, "the chunk's sidecar"), where)
    out = {"start": _int_field(meta, "start", where), "stop": _int_field(meta, "stop", where),
           "probes": _int_field(meta, "probes", where), "sha256": _sha_field(meta, where),
           "scene": _str_field(meta, "scene", where), "grid": _str_field(meta, "grid", where)}
    if not out["start"] < out["stop"] <= out["probes"]:
        raise CacheError(f"{where} covers probes {out['start']}..{out['stop']} of a grid of {out['probes']}")
    if name != _chunk_name(uid, out["start"], out["stop"]) + ".json":
        raise CacheError(f"{where} says probes {out['start']}..{out['stop']}, its file name says otherwise")
    return out


def merge_chunks(folder, uid, count, scene_signature=None, grid_signature=None, info=None, remove=True):
    """Assemble a grid from its chunk files into the regular cache (write_grid). Returns the number of
    probes merged; raises CacheError naming what is missing, damaged, overlapping or from another
    bake (other signatures) - nothing is written then. Run it once every chunk's process has ended:
    it deletes the chunks and their temporaries."""
    from . import exr
    metas = []
    for name in sorted(os.listdir(folder)):
        if name.startswith(uid + ".chunk-") and name.endswith(".json"):
            metas.append(_chunk_meta(folder, name, uid))
    if not metas:
        raise CacheError(f"{folder}: no chunk of grid {uid} to merge")
    metas.sort(key=lambda m: m["start"])
    transfer, local, sun = np.zeros((count, 9, 9)), np.zeros((count, 9, 3)), np.zeros((count, 9, 9))
    validity = np.ones(count, bool)
    covered = 0
    for m in metas:
        base = os.path.join(folder, _chunk_name(uid, m["start"], m["stop"]))
        if m["probes"] != count:
            raise CacheError(f"{base}.exr: baked for {m['probes']} probes, the grid has {count}")
        if m["start"] != covered:
            raise CacheError(f"{folder}: chunks of {uid} leave probes {covered}..{m['start']} unbaked or overlap")
        if (scene_signature is not None and m["scene"] != scene_signature) or \
                (grid_signature is not None and m["grid"] != grid_signature):
            raise CacheError(f"{base}.exr: baked from another version of the scene or grid")
        try:
            if not os.path.isfile(base + ".exr") or file_digest(base + ".exr") != m["sha256"]:
                raise CacheError(f"{base}.exr: missing or damaged")
            image = exr.read_rgb(base + ".exr")[::-1]
            t, l = unpack(image)
            s = unpack_sun(image)
        except CacheError:
            raise
        except (OSError, ValueError) as exc:
            raise CacheError(f"{base}.exr: {exc}") from None
        need = m["stop"] - m["start"]
        if len(t) != need:
            raise CacheError(f"{base}.exr: {len(t)} probe rows, its range {m['start']}..{m['stop']} needs {need}")
        transfer[m["start"]:m["stop"]], local[m["start"]:m["stop"]] = t, l
        if s is not None:
            sun[m["start"]:m["stop"]] = s
        validity[m["start"]:m["stop"]] = unpack_validity(image)
        covered = m["stop"]
    if covered != count:
        raise CacheError(f"{folder}: chunks of {uid} cover {covered} of {count} probes")
    sig_scene = scene_signature if scene_signature is not None else metas[0]["scene"]
    sig_grid = grid_signature if grid_signature is not None else metas[0]["grid"]
    write_grid(folder, uid, transfer, local, count, count, sig_scene, sig_grid, info, validity, sun)
    if remove:
        for name in os.listdir(folder):
            if name.startswith((uid + ".chunk-", f".tmp-{uid}.chunk-")):
                try:
                    os.remove(os.path.join(folder, name))
                except OSError:
                    pass
    return covered


# ---------------------------------------------------------------------------------------------
# reflection probes: key colour + (ratio, mask) cube maps (core.reflection_probe), one EXR each
# ---------------------------------------------------------------------------------------------

def write_reflection(folder, uid, key, ratio, mask, sky_colour, centre, box_min, box_max, scene_signature=""):
    """Store a baked reflection probe: ``<uid>.<sha16>.exr`` is (6 S) x (2 S) RGB, the left half the key
    colour of the 6 faces stacked, the right half (ratio, mask, 0); the manifest entry keeps the bake's
    sky colour, the probe centre and its box (for the box projection). Written like write_grid."""
    key = np.asarray(key, np.float32)
    faces, size = key.shape[0], key.shape[1]
    if key.shape != (6, size, size, 3):
        raise ValueError(f"reflection probe key has shape {key.shape}, expected (6, S, S, 3)")
    _check_uid(uid)
    img = np.zeros((6 * size, 2 * size, 3), np.float32)
    img[:, :size] = key.reshape(6 * size, size, 3)
    img[:, size:, 0] = np.asarray(ratio, np.float32).reshape(6 * size, size)
    img[:, size:, 1] = np.asarray(mask, np.float32).reshape(6 * size, size)
    os.makedirs(folder, exist_ok=True)
    manifest, intact = _manifest_for_update(folder)
    name, digest = _write_exr_versioned(folder, uid, img)
    manifest.setdefault("reflections", {})[uid] = {
        "file": name, "sha256": digest, "size": int(size), "scene": scene_signature,
        "sky_colour": [float(x) for x in np.asarray(sky_colour).ravel()],
        "centre": [float(x) for x in centre], "box_min": [float(x) for x in box_min],
        "box_max": [float(x) for x in box_max]}
    _commit(folder, uid, manifest, intact)
    return os.path.join(folder, name)


def read_reflection(folder, uid):
    """(dict with key, ratio, mask, sky_colour, centre, box_min, box_max, path: the texel file) or
    (None, message); never raises for a missing or damaged probe."""
    from . import exr
    manifest_path = os.path.join(folder, MANIFEST)
    try:
        manifest = read_manifest(folder)
        table = manifest.get("reflections", {})
        if uid not in table:
            return None, f"reflection probe not baked yet (no entry in {manifest_path})"
        where = f"{manifest_path}: reflection probe {uid!r}"
        entry = _object(table[uid], f"{manifest_path}: the entry of reflection probe {uid!r}")
        name, sha, s = _file_field(entry, where, folder), _sha_field(entry, where), _int_field(entry, "size", where, 1)
        vectors = {k: _vector_field(entry, k, where) for k in ("sky_colour", "centre", "box_min", "box_max")}
    except CacheError as exc:
        return None, str(exc)
    path = os.path.join(folder, name)
    if not os.path.isfile(path):
        return None, f"{path}: the baked file is missing"
    try:
        if file_digest(path) != sha:
            return None, f"{path}: the file does not match its checksum (changed or damaged)"
        img = exr.read_rgb(path)[::-1].astype(float)
    except (OSError, ValueError) as exc:
        return None, str(exc)
    if img.shape != (6 * s, 2 * s, 3):
        return None, f"{path}: unexpected size {img.shape[1]}x{img.shape[0]} (the manifest says faces of {s})"
    return {"key": img[:, :s].reshape(6, s, s, 3), "ratio": img[:, s:, 0].reshape(6, s, s),
            "mask": img[:, s:, 1].reshape(6, s, s), "path": path, **vectors}, ""
