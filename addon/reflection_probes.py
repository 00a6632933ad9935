"""Reflection-probe objects: an Empty (display: sphere) whose location is the capture point and whose
scaled unit cube is the box of the parallax correction (core.reflection_probe.box_projected_direction).

``object.firmament_reflection`` holds the settings; the bake (operators/probe_ops.py) runs
addon.reflection_bake at the probe with the scene's current Firmament sky and stores the packed
cube map in //firmament_cache/ (core.probe_cache.write_reflection); ``load_probe`` reads it back
(or says why not) for run time, where core.reflection_probe.recombine relights it with the sky of
the current frame.
"""
import hashlib
import os
import uuid

import bpy
import numpy as np
from bpy.props import BoolProperty, FloatProperty, IntProperty, PointerProperty, StringProperty

from ..core import probe_cache, probe_fit, reflection_probe, sky
from . import probes, reflection_bake


class FirmamentReflectionProbe(bpy.types.PropertyGroup):
    is_probe: BoolProperty(name="Reflection Probe", default=False, options=set())
    uid: StringProperty(name="Cache ID")
    size: IntProperty(name="Face Size", default=32, min=4, max=1024, description="Cube-map face resolution")
    samples: IntProperty(name="Samples", default=128, min=1, max=65536)
    fade: FloatProperty(name="Fade", default=0.3, min=0.0, soft_max=5.0, subtype='DISTANCE', unit='LENGTH',
                        description="Distance outside the box over which the probe fades "
                                    "into the probes around it and the sky (the Firmament engine)")


def box(obj):
    """(centre, box_min, box_max) in world space: the object's location and its scaled unit cube
    (axis-aligned: the object's rotation is ignored, as box projection wants)."""
    m = np.array([list(r) for r in obj.matrix_world], float)
    centre = m[:3, 3]
    half = np.abs(np.linalg.norm(m[:3, :3], axis=0))
    return centre, centre - half, centre + half


def sky_coeffs_of_frame(frame, luts):
    """The radiance SH of a core.sky.SkyFrame as the bake and the engine both take it (the sky
    colour D of the talk is its constant term); a grey unit sky for frame None."""
    if frame is None:
        c = np.zeros((9, 3))
        c[0] = np.sqrt(4 * np.pi)
        return c
    return probe_fit.sky_sh(lambda d: sky.sky_radiance(d, frame, luts, camera=False), 24, horizon="none")


def current_sky_coeffs(scene):
    """The scene's current Firmament sky as radiance SH (the bake's sky colour D comes from it);
    a grey unit sky when the scene has no Firmament sky."""
    from . import evaluation
    try:
        ev = evaluation.evaluate_scene(scene)
        luts, _ap = evaluation.sky_luts()
    except Exception:
        ev = None
    if ev is None or ev.lighting is None:
        return sky_coeffs_of_frame(None, None)
    return sky_coeffs_of_frame(ev.lighting.frame, luts)


def bake(scene, obj):
    """Bake one reflection probe and store it; returns the cache path."""
    p = obj.firmament_reflection
    if not p.uid:
        p.uid = "refl_" + uuid.uuid4().hex[:12]
    folder = probes.cache_folder()
    probe_cache.check_writable(folder, p.uid)          # a newer Firmament's cache: refused before the bake
    centre, lo, hi = box(obj)
    data = reflection_bake.bake_reflection_probe(scene, centre, current_sky_coeffs(scene), size=p.size,
                                                 samples=p.samples)
    return probe_cache.write_reflection(folder, p.uid, data["key"], data["ratio"], data["mask"],
                                        data["sky_colour"], centre, lo, hi)


def _cache_folder(obj):
    """(the cache folder, "") of a baked probe or (None, why not)."""
    if not obj.firmament_reflection.uid:
        return None, f"{obj.name}: not baked yet"
    try:
        return probes.cache_folder(), ""
    except ValueError as exc:
        return None, f"{obj.name}: {exc}"


def load_probe(obj):
    """(dict from core.probe_cache.read_reflection, "") or (None, why)."""
    folder, why = _cache_folder(obj)
    if folder is None:
        return None, why
    data, msg = probe_cache.read_reflection(folder, obj.firmament_reflection.uid)
    return data, (f"{obj.name}: {msg}" if msg else "")


_LOADED = {}      # (folder, uid) -> (the manifest's and file's stat, load_probe's data)
_ATLASES = {}     # digest of a bake's texels -> core.reflection_probe.engine_atlas (a few MB each)
_ATLAS_LIMIT = 32


def _stamp(folder, data):
    """What says a cached probe is still the one on disk: the manifest's and the texel file's stat."""
    out = []
    for path in (os.path.join(folder, probe_cache.MANIFEST), data.get("path") if data else None):
        try:
            st = os.stat(path) if path else None
        except OSError:
            st = None
        out.append((st.st_mtime_ns, st.st_size) if st else None)
    return tuple(out)


def engine_atlas_of(data):
    """The engine's prefiltered atlas of a loaded bake, memoised by the bake's texels (a re-bake of
    another probe, or a reload of the same file, does not prefilter again: ~1 s in numpy)."""
    h = hashlib.sha1()
    for k in ("key", "ratio", "mask"):
        h.update(np.ascontiguousarray(data[k], np.float64).tobytes())
    digest = h.hexdigest()
    atlas = _ATLASES.get(digest)
    if atlas is None:
        atlas = reflection_probe.engine_atlas(data["key"], data["ratio"], data["mask"])
        if len(_ATLASES) >= _ATLAS_LIMIT:
            _ATLASES.pop(next(iter(_ATLASES)))
        _ATLASES[digest] = atlas
    return atlas


def engine_probe(obj):
    """(probe dict for core.reflection_probe.engine_reflection, warning or "") or (None, why): the
    bake's prefiltered atlas and capture point, the object's box now (a box scaled after the bake
    only changes the parallax proxy) and its fade. A probe moved since its bake still draws, from
    where it was baked, with a warning. Never raises for a missing or damaged bake."""
    p = obj.firmament_reflection
    folder, why = _cache_folder(obj)
    if folder is None:
        return None, why
    memo = _LOADED.get((folder, p.uid))
    if memo is not None and memo[0] == _stamp(folder, memo[1]):
        data = memo[1]
    else:
        data, msg = load_probe(obj)
        if data is None:
            _LOADED.pop((folder, p.uid), None)
            return None, msg
        _LOADED[(folder, p.uid)] = (_stamp(folder, data), data)
    centre, lo, hi = box(obj)
    capture = np.asarray(data["centre"], float)
    warning = ""
    if np.max(np.abs(capture - centre)) > 1e-3:
        warning = f"{obj.name}: moved since its bake; the reflection is the one seen from where it was baked"
    if np.any(capture < lo) or np.any(capture > hi):
        capture = np.clip(capture, lo, hi)
    return {"atlas": engine_atlas_of(data), "box_min": lo, "box_max": hi, "fade": float(p.fade),
            "centre": capture, "name": obj.name}, warning


classes = (FirmamentReflectionProbe,)
_register, _unregister = bpy.utils.register_classes_factory(classes)


def register():
    _register()
    bpy.types.Object.firmament_reflection = PointerProperty(type=FirmamentReflectionProbe)


def unregister():
    del bpy.types.Object.firmament_reflection
    _unregister()
