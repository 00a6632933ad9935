"""Reflection-probe objects: an Empty (display: sphere) whose location is the capture point and whose
scaled unit cube is the box of the parallax correction (core.reflection_probe.box_projected_direction).

``object.firmament_reflection`` holds the settings; the bake (operators/probe_ops.py) runs
addon.reflection_bake at the probe with the scene's current Firmament sky and stores the packed
cube map in //firmament_cache/ (core.probe_cache.write_reflection); ``load_probe`` reads it back
(or says why not) for run time, where core.reflection_probe.recombine relights it with the sky of
the current frame.
"""
import uuid

import bpy
import numpy as np
from bpy.props import BoolProperty, IntProperty, PointerProperty, StringProperty

from ..core import probe_cache, probe_fit, sky
from . import probes, reflection_bake


class FirmamentReflectionProbe(bpy.types.PropertyGroup):
    is_probe: BoolProperty(name="Reflection Probe", default=False, options=set())
    uid: StringProperty(name="Cache ID")
    size: IntProperty(name="Face Size", default=32, min=4, max=1024, description="Cube-map face resolution")
    samples: IntProperty(name="Samples", default=128, min=1, max=65536)


def box(obj):
    """(centre, box_min, box_max) in world space: the object's location and its scaled unit cube
    (axis-aligned: the object's rotation is ignored, as box projection wants)."""
    m = np.array([list(r) for r in obj.matrix_world], float)
    centre = m[:3, 3]
    half = np.abs(np.linalg.norm(m[:3, :3], axis=0))
    return centre, centre - half, centre + half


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
        c = np.zeros((9, 3))
        c[0] = np.sqrt(4 * np.pi)
        return c
    frame = ev.lighting.frame
    return probe_fit.sky_sh(lambda d: sky.sky_radiance(d, frame, luts, camera=False), 24, horizon="none")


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


def load_probe(obj):
    """(dict from core.probe_cache.read_reflection, "") or (None, why)."""
    p = obj.firmament_reflection
    if not p.uid:
        return None, f"{obj.name}: not baked yet"
    try:
        folder = probes.cache_folder()
    except ValueError as exc:
        return None, f"{obj.name}: {exc}"
    data, msg = probe_cache.read_reflection(folder, p.uid)
    return data, (f"{obj.name}: {msg}" if msg else "")


classes = (FirmamentReflectionProbe,)
_register, _unregister = bpy.utils.register_classes_factory(classes)


def register():
    _register()
    bpy.types.Object.firmament_reflection = PointerProperty(type=FirmamentReflectionProbe)


def unregister():
    del bpy.types.Object.firmament_reflection
    _unregister()
