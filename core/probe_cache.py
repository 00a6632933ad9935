"""The on-disk cache of baked probe grids: one EXR per grid and a JSON manifest, written atomically.

Layout (next to the .blend, ``//firmament_cache/``): ``<uid>.exr`` holds one row per probe, 37 RGB
texels: the 9x9 PRT transfer (81 floats, texels 0-26), the local-light radiance SH (9 x RGB,
texels 27-35), then the probe's validity (texel 36, R: 0 inside geometry; format 1 files without
it read as all valid), float32, in the grid's LOCAL frame (core.probe_grid). ``manifest.json`` maps each
grid's uid to its file, the file's SHA-256, the probe count and how many probes are baked (a
cancelled bake keeps its finished probes: ``done`` < ``probes`` and a resumed bake goes on from
there), and the signatures of the scene and of the grid at bake time (a change makes it STALE).

Every write goes to a temporary file in the same folder and is moved into place with os.replace,
so a crash or a cancel never leaves half a file. ``read_grid`` never raises for a bad cache: it
returns a CacheEntry whose status is "ok", "partial", "missing", "stale" or "corrupt" with a
message saying what is wrong and which file, so the caller can fall back to sky-only lighting.
"""
import hashlib
import json
import os
import tempfile
from dataclasses import dataclass

import numpy as np

__all__ = ["CACHE_DIRNAME", "MANIFEST", "FORMAT_VERSION", "TEXELS_PER_PROBE", "pack", "unpack",
           "write_grid", "read_grid", "CacheEntry", "read_manifest", "file_digest", "write_chunk",
           "merge_chunks", "chunk_ranges", "unpack_validity"]

CACHE_DIRNAME = "firmament_cache"
MANIFEST = "manifest.json"
FORMAT_VERSION = 2
TEXELS_PER_PROBE = 37          # 27 for the 81 transfer floats + 9 for the local SH + 1: validity (R)


def pack(transfer, local, count, validity=None):
    """(count, 37, 3) float32 image of a grid's probes (missing parts are zeros; validity: 1 for a
    probe in free space, 0 for one inside geometry, default all valid)."""
    img = np.zeros((count, TEXELS_PER_PROBE, 3), np.float32)
    img[:, 36, 0] = 1.0 if validity is None else np.asarray(validity, np.float32).reshape(count)
    if transfer is not None:
        img[:, :27, :] = np.asarray(transfer, np.float32).reshape(count, 81).reshape(count, 27, 3)
    if local is not None:
        img[:, 27:36, :] = np.asarray(local, np.float32).reshape(count, 9, 3)
    return img


def unpack(image):
    """(transfer (P, 9, 9), local (P, 9, 3)) float64 from a pack() image."""
    img = np.asarray(image, float)
    if img.ndim != 3 or img.shape[1:] not in ((TEXELS_PER_PROBE, 3), (36, 3)):
        raise ValueError(f"probe cache image has shape {img.shape}, expected (probes, {TEXELS_PER_PROBE}, 3)")
    p = img.shape[0]
    return img[:, :27, :].reshape(p, 81).reshape(p, 9, 9), img[:, 27:36, :].reshape(p, 9, 3)


def unpack_validity(image):
    """(P,) bool: which probes of a pack() image are in free space (format 1 files: all)."""
    img = np.asarray(image, float)
    if img.shape[1] < TEXELS_PER_PROBE:
        return np.ones(img.shape[0], bool)
    return img[:, 36, 0] > 0.5


def file_digest(path):
    h = hashlib.sha256()
    with open(path, "rb") as f:
        for block in iter(lambda: f.read(1 << 20), b""):
            h.update(block)
    return h.hexdigest()


def _atomic_write_bytes(path, data):
    folder = os.path.dirname(path)
    fd, tmp = tempfile.mkstemp(prefix=".tmp-", dir=folder)
    try:
        with os.fdopen(fd, "wb") as f:
            f.write(data)
            f.flush()
            os.fsync(f.fileno())
        os.replace(tmp, path)
    except BaseException:
        if os.path.exists(tmp):
            os.remove(tmp)
        raise


def _atomic_write_exr(path, image):
    """Write an (H, W, 3) image (row 0 at the TOP) as EXR via a temporary file in the same folder and
    os.replace; returns the file's SHA-256. Nothing is left behind when the write fails."""
    from . import exr
    folder = os.path.dirname(path)
    os.makedirs(folder, exist_ok=True)
    fd, tmp = tempfile.mkstemp(prefix=".tmp-", suffix=".exr", dir=folder)
    os.close(fd)
    try:
        exr.write_rgb(tmp, np.asarray(image)[::-1])       # exr rows are bottom-up
        digest = file_digest(tmp)
        os.replace(tmp, path)
    except BaseException:
        if os.path.exists(tmp):
            os.remove(tmp)
        raise
    return digest


def read_manifest(folder):
    """The manifest dict ({"version": 1, "grids": {uid: entry}}); an empty one when missing.
    Raises ValueError naming the file when it is not valid JSON of that shape."""
    path = os.path.join(folder, MANIFEST)
    if not os.path.exists(path):
        return {"version": FORMAT_VERSION, "grids": {}}
    try:
        with open(path, "r", encoding="utf-8") as f:
            data = json.load(f)
    except (OSError, UnicodeDecodeError, json.JSONDecodeError) as exc:
        raise ValueError(f"{path}: the probe cache manifest is unreadable ({exc})") from None
    if not isinstance(data, dict) or not isinstance(data.get("grids"), dict):
        raise ValueError(f"{path}: the probe cache manifest has no 'grids' table")
    return data


def write_grid(folder, uid, transfer, local, count, done, scene_signature, grid_signature, info=None,
               validity=None):
    """Write a grid's EXR and its manifest entry (both atomically). ``done``: probes baked so far."""
    path = os.path.join(folder, f"{uid}.exr")
    digest = _atomic_write_exr(path, pack(transfer, local, count, validity))
    try:
        manifest = read_manifest(folder)
    except ValueError:
        manifest = {"version": FORMAT_VERSION, "grids": {}}          # a broken manifest is rebuilt
    manifest["version"] = FORMAT_VERSION
    manifest["grids"][uid] = {"file": f"{uid}.exr", "sha256": digest, "probes": int(count), "done": int(done),
                              "scene": scene_signature, "grid": grid_signature, **(info or {})}
    _atomic_write_bytes(os.path.join(folder, MANIFEST),
                        json.dumps(manifest, indent=1, sort_keys=True).encode("utf-8"))
    return path


@dataclass
class CacheEntry:
    status: str                    # "ok", "partial", "missing", "stale", "corrupt"
    message: str = ""
    transfer: np.ndarray = None
    local: np.ndarray = None
    done: int = 0
    probes: int = 0
    validity: np.ndarray = None    # (P,) bool, False for probes found inside geometry

    @property
    def usable(self):
        return self.status == "ok"


def read_grid(folder, uid, count, scene_signature=None, grid_signature=None):
    """Load a grid's bake; never raises for a bad cache (see the module docstring).

    scene_signature / grid_signature: the current ones (None: not checked). A partial bake whose
    signatures match comes back as "partial" with its arrays and ``done``, for resuming."""
    try:
        manifest = read_manifest(folder)
    except ValueError as exc:
        return CacheEntry("corrupt", str(exc))
    entry = manifest["grids"].get(uid)
    if entry is None:
        return CacheEntry("missing", f"grid not baked yet (no entry in {os.path.join(folder, MANIFEST)})")
    path = os.path.join(folder, str(entry.get("file", "")))
    if not os.path.isfile(path):
        return CacheEntry("missing", f"{path}: the baked file is missing")
    try:
        if file_digest(path) != entry.get("sha256"):
            return CacheEntry("corrupt", f"{path}: the file does not match its checksum (changed or damaged)")
        from . import exr
        image = exr.read_rgb(path)[::-1]
        transfer, local = unpack(image)
        validity = unpack_validity(image)
    except (OSError, ValueError) as exc:
        return CacheEntry("corrupt", f"{path}: {exc}")
    probes, done = int(entry.get("probes", -1)), int(entry.get("done", -1))
    if probes != count or len(transfer) != count:
        return CacheEntry("stale", f"{path}: baked for {probes} probes, the grid now has {count}", done=0, probes=count)
    if not np.all(np.isfinite(transfer)) or not np.all(np.isfinite(local)):
        return CacheEntry("corrupt", f"{path}: non-finite values in the bake")
    if (scene_signature is not None and entry.get("scene") != scene_signature) or \
            (grid_signature is not None and entry.get("grid") != grid_signature):
        what = "scene" if entry.get("scene") != scene_signature else "grid"
        return CacheEntry("stale", f"the {what} changed since the bake ({path}): bake again",
                          transfer, local, done, probes, validity)
    status = "ok" if done >= probes else "partial"
    msg = "" if status == "ok" else f"{done} of {probes} probes baked (cancelled): bake again to resume"
    return CacheEntry(status, msg, transfer, local, done, probes, validity)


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
                validity=None):
    """One process's share: probes [start, stop) as ``<uid>.chunk-<start>-<stop>.exr`` plus a JSON
    sidecar with the signatures it was baked under (both written atomically)."""
    n = stop - start
    base = os.path.join(folder, _chunk_name(uid, start, stop))
    digest = _atomic_write_exr(base + ".exr", pack(transfer, local, n, validity))
    meta = {"uid": uid, "start": int(start), "stop": int(stop), "probes": int(count), "sha256": digest,
            "scene": scene_signature, "grid": grid_signature}
    _atomic_write_bytes(base + ".json", json.dumps(meta, sort_keys=True).encode("utf-8"))
    return base + ".exr"


def merge_chunks(folder, uid, count, scene_signature=None, grid_signature=None, info=None, remove=True):
    """Assemble a grid from its chunk files into the regular cache (write_grid). Returns the number of
    probes merged; raises ValueError naming what is missing, damaged, overlapping or from another
    bake (other signatures) - nothing is written then."""
    from . import exr
    metas = []
    for name in sorted(os.listdir(folder)):
        if name.startswith(uid + ".chunk-") and name.endswith(".json"):
            with open(os.path.join(folder, name), "r", encoding="utf-8") as f:
                metas.append(json.load(f))
    if not metas:
        raise ValueError(f"{folder}: no chunk of grid {uid} to merge")
    metas.sort(key=lambda m: m["start"])
    transfer, local = np.zeros((count, 9, 9)), np.zeros((count, 9, 3))
    validity = np.ones(count, bool)
    covered = 0
    for m in metas:
        base = os.path.join(folder, _chunk_name(uid, m["start"], m["stop"]))
        if m["probes"] != count:
            raise ValueError(f"{base}.exr: baked for {m['probes']} probes, the grid has {count}")
        if m["start"] != covered:
            raise ValueError(f"{folder}: chunks of {uid} leave probes {covered}..{m['start']} unbaked or overlap")
        if (scene_signature is not None and m["scene"] != scene_signature) or \
                (grid_signature is not None and m["grid"] != grid_signature):
            raise ValueError(f"{base}.exr: baked from another version of the scene or grid")
        if not os.path.isfile(base + ".exr") or file_digest(base + ".exr") != m["sha256"]:
            raise ValueError(f"{base}.exr: missing or damaged")
        image = exr.read_rgb(base + ".exr")[::-1]
        t, l = unpack(image)
        transfer[m["start"]:m["stop"]], local[m["start"]:m["stop"]] = t, l
        validity[m["start"]:m["stop"]] = unpack_validity(image)
        covered = m["stop"]
    if covered != count:
        raise ValueError(f"{folder}: chunks of {uid} cover {covered} of {count} probes")
    sig_scene = scene_signature if scene_signature is not None else metas[0]["scene"]
    sig_grid = grid_signature if grid_signature is not None else metas[0]["grid"]
    write_grid(folder, uid, transfer, local, count, count, sig_scene, sig_grid, info, validity)
    if remove:
        for m in metas:
            base = os.path.join(folder, _chunk_name(uid, m["start"], m["stop"]))
            for ext in (".exr", ".json"):
                if os.path.exists(base + ext):
                    os.remove(base + ext)
    return covered


# ---------------------------------------------------------------------------------------------
# reflection probes: key colour + (ratio, mask) cube maps (core.reflection_probe), one EXR each
# ---------------------------------------------------------------------------------------------

def write_reflection(folder, uid, key, ratio, mask, sky_colour, centre, box_min, box_max, scene_signature=""):
    """Store a baked reflection probe: ``<uid>.exr`` is (6 S) x (2 S) RGB, the left half the key colour
    of the 6 faces stacked, the right half (ratio, mask, 0); the manifest entry keeps the bake's sky
    colour, the probe centre and its box (for the box projection). Atomic like write_grid."""
    key = np.asarray(key, np.float32)
    faces, size = key.shape[0], key.shape[1]
    if key.shape != (6, size, size, 3):
        raise ValueError(f"reflection probe key has shape {key.shape}, expected (6, S, S, 3)")
    img = np.zeros((6 * size, 2 * size, 3), np.float32)
    img[:, :size] = key.reshape(6 * size, size, 3)
    img[:, size:, 0] = np.asarray(ratio, np.float32).reshape(6 * size, size)
    img[:, size:, 1] = np.asarray(mask, np.float32).reshape(6 * size, size)
    path = os.path.join(folder, f"{uid}.exr")
    digest = _atomic_write_exr(path, img)
    try:
        manifest = read_manifest(folder)
    except ValueError:
        manifest = {"version": FORMAT_VERSION, "grids": {}}
    manifest.setdefault("reflections", {})[uid] = {
        "file": f"{uid}.exr", "sha256": digest, "size": int(size), "scene": scene_signature,
        "sky_colour": [float(x) for x in np.asarray(sky_colour).ravel()],
        "centre": [float(x) for x in centre], "box_min": [float(x) for x in box_min],
        "box_max": [float(x) for x in box_max]}
    _atomic_write_bytes(os.path.join(folder, MANIFEST), json.dumps(manifest, indent=1, sort_keys=True).encode("utf-8"))
    return path


def read_reflection(folder, uid):
    """(dict with key, ratio, mask, sky_colour, centre, box_min, box_max) or (None, message); never
    raises for a missing or damaged probe."""
    from . import exr
    try:
        manifest = read_manifest(folder)
    except ValueError as exc:
        return None, str(exc)
    entry = manifest.get("reflections", {}).get(uid)
    if entry is None:
        return None, f"reflection probe not baked yet (no entry in {os.path.join(folder, MANIFEST)})"
    path = os.path.join(folder, entry["file"])
    if not os.path.isfile(path):
        return None, f"{path}: the baked file is missing"
    if file_digest(path) != entry.get("sha256"):
        return None, f"{path}: the file does not match its checksum (changed or damaged)"
    try:
        img = exr.read_rgb(path)[::-1].astype(float)
    except ValueError as exc:
        return None, str(exc)
    s = int(entry["size"])
    if img.shape != (6 * s, 2 * s, 3):
        return None, f"{path}: unexpected size {img.shape[1]}x{img.shape[0]}"
    return {"key": img[:, :s].reshape(6, s, s, 3), "ratio": img[:, s:, 0].reshape(6, s, s),
            "mask": img[:, s:, 1].reshape(6, s, s), "sky_colour": np.array(entry["sky_colour"]),
            "centre": np.array(entry["centre"]), "box_min": np.array(entry["box_min"]),
            "box_max": np.array(entry["box_max"])}, ""
