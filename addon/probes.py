"""Light-probe grid objects: their properties, the resumable bake job and loading bakes for run time.

A probe grid is an Empty (display: cube, so its box is the grid's [-1, 1]^3) with
``object.firmament_probe.is_grid`` set; its lattice and settings live in that property group, so
a grid can be parented (a train wagon) and moved like any object. Bakes run through
``BakeJob``: the grid's probes are split into chunks; each chunk is one set of Cycles bakes
(addon.probe_bake), converted into the grid's local frame and written to the cache
(core.probe_cache) at once, so a cancelled bake keeps what it finished and a new bake resumes
from there when neither the scene nor the grid changed. The operators (operators/probe_ops.py)
drive a BakeJob from a modal timer (progress bar, Esc) or run it to the end in background mode.
"""
import hashlib
import os
import uuid

import bpy
import numpy as np
from bpy.props import BoolProperty, EnumProperty, FloatProperty, FloatVectorProperty, IntProperty, \
    IntVectorProperty, PointerProperty, StringProperty

from ..core import probe_cache, probe_grid, sh
from . import probe_bake

MODES = (('SKY', "Sky Occlusion", "PRT transfer from the sky (outdoor)"),
         ('LOCAL', "Local Lights", "Irradiance volume of the scene's own lamps and emitters (indoor)"),
         ('BOTH', "Both", "Sky transfer and local lights (rooms with windows)"))


class FirmamentProbeGrid(bpy.types.PropertyGroup):
    is_grid: BoolProperty(name="Probe Grid", default=False, options=set())
    uid: StringProperty(name="Cache ID", description="Name of this grid's files in //firmament_cache/")
    resolution: IntVectorProperty(name="Resolution", size=3, min=2, max=64, default=(4, 4, 2),
                                  description="Probes along the grid's X, Y and Z")
    mode: EnumProperty(name="Mode", items=MODES, default='BOTH')
    priority: IntProperty(name="Priority", default=0, description="Higher priority grids blend over lower ones")
    fade: FloatVectorProperty(name="Fade", size=3, min=0.0, max=1.0, default=(0.1, 0.1, 0.1),
                              description="Fade-out margin on each axis, a fraction of the half extent")
    samples: IntProperty(name="Samples", min=1, max=65536, default=128, description="Cycles samples per bake")
    use_sun_bounce: BoolProperty(
        name="Sun Bounce", default=True, options=set(),
        description="Light the probes with the sun's and moon's bounced light through the baked sun transfer "
                    "(9 coefficients of the sun's direction: close outdoors, too bright in a room whose "
                    "window lets the sun in over a narrow range of directions; no re-bake to switch)")
    status: StringProperty(name="Status", default="")
    height_bottom: FloatProperty(name="Lowest", default=0.5, min=-100.0, max=1000.0, unit='LENGTH',
                                 description="Height of the lowest probe layer above the terrain (Fit to Terrain)")
    height_top: FloatProperty(name="Highest", default=4.0, min=-100.0, max=1000.0, unit='LENGTH',
                              description="Height of the highest probe layer above the terrain (Fit to Terrain)")


COLUMN_HEIGHTS_KEY = "firmament_column_heights"   # object custom property: (nx * ny) grid-local z offsets


def column_heights(obj):
    """The (nx, ny) terrain-following column offsets of a grid object (Fit to Terrain), or None."""
    raw = obj.get(COLUMN_HEIGHTS_KEY)
    if raw is None:
        return None
    r = obj.firmament_probe.resolution
    h = np.asarray(list(raw), float)
    if h.size != r[0] * r[1]:
        return None                       # the resolution changed since the fit: a flat grid again
    return h.reshape(r[0], r[1])


def set_from_core_grid(obj, grid):
    """Place a grid object like a core ProbeGrid (box, lattice, column heights)."""
    from mathutils import Matrix
    obj.matrix_world = Matrix([list(row) for row in grid.matrix_world])
    p = obj.firmament_probe
    p.resolution = grid.resolution
    p.priority = int(grid.priority)
    p.fade = tuple(grid.fade)
    if grid.column_heights is not None:
        obj[COLUMN_HEIGHTS_KEY] = [float(x) for x in np.asarray(grid.column_heights).ravel()]
    elif COLUMN_HEIGHTS_KEY in obj:
        del obj[COLUMN_HEIGHTS_KEY]


def probe_count(obj):
    r = obj.firmament_probe.resolution
    return int(r[0]) * int(r[1]) * int(r[2])


def ensure_uid(obj):
    p = obj.firmament_probe
    if not p.uid:
        p.uid = "grid_" + uuid.uuid4().hex[:12]
    return p.uid


def cache_folder():
    """//firmament_cache/ next to the saved .blend; ValueError when the file is not saved."""
    if not bpy.data.filepath:
        raise ValueError("Save the .blend first: probe bakes are stored in //firmament_cache/ next to it")
    return os.path.join(os.path.dirname(bpy.path.abspath(bpy.data.filepath)), probe_cache.CACHE_DIRNAME)


def _matrix(obj):
    return np.array([list(row) for row in obj.matrix_world], float)


def environment(obj):
    """The objects a grid's bake sees: everything (None) for a static grid; for a moving grid (one
    with a parent: a train wagon, an airship) only its parent's hierarchy, the talk's "bake probes
    with local environment"."""
    if obj.parent is None:
        return None
    root = obj.parent
    return {root, *root.children_recursive}


def _quantized(values, step=1e-4):
    """Values on a 0.1 mm grid, -0.0 folded into 0.0: float32 noise must not change a signature."""
    return np.round(np.asarray(values, float) / step).astype(np.int64)


def _relative(obj, grid):
    m = _matrix(obj)
    if grid is not None and grid.parent is not None:
        m = np.linalg.inv(_matrix(grid)) @ m          # a moving grid: placement relative to the grid
    return _quantized(m)


def grid_signature(obj):
    """What a bake depends on in the grid itself: lattice, mode, samples and, for a static grid, its
    placement (a moving grid keeps its bake wherever it goes)."""
    p = obj.firmament_probe
    heights = column_heights(obj)
    parts = [tuple(p.resolution), p.mode, p.samples,
             None if heights is None else tuple(_quantized(heights).ravel())]
    if obj.parent is None:
        parts.append(tuple(_quantized(_matrix(obj)).ravel()))
    return hashlib.sha1(repr(parts).encode()).hexdigest()


def _in_rig(obj):
    """An object of the rig's own collection (the sun, the moon, the clouds' shadow plane)."""
    from .rig import COLLECTION
    return any(c.name == COLLECTION for c in obj.users_collection)


def scene_signature(scene, exclude=(), grid=None):
    """A digest of what lights the probes: renderable meshes (transform, vertex positions, material
    names) and lamps (type, colour, energy, transform), restricted to a moving grid's environment
    and taken relative to it. Changing any of them makes a bake stale. The rig's sun and moon are
    not in it, nor anything else of the rig's collection that follows them (the clouds' shadow
    plane): the bake leaves the sun and moon out (the sky transfer and the sun transfer relight
    with them), so the hour changing is what the bake is for, not a reason to re-bake."""
    h = hashlib.sha1()
    env = environment(grid) if grid is not None else None
    for obj in sorted(scene.objects, key=lambda o: o.name):
        if obj in exclude or obj.hide_render or obj.name.startswith(probe_bake._PREFIX):
            continue
        if probe_bake.is_firmament_lamp(scene, obj) or _in_rig(obj):
            continue
        if env is not None and obj not in env:
            continue
        if obj.type == 'MESH':
            me = obj.data
            co = np.empty(len(me.vertices) * 3, np.float32)
            me.vertices.foreach_get("co", co)
            h.update(obj.name.encode())
            h.update(_relative(obj, grid).tobytes())
            h.update(_quantized(co).tobytes())
            h.update(repr([m.name if m else None for m in me.materials]).encode())
        elif obj.type == 'LIGHT':
            li = obj.data
            h.update(obj.name.encode())
            h.update(_relative(obj, grid).tobytes())
            h.update(repr((li.type, tuple(round(c, 5) for c in li.color), round(li.energy, 5))).encode())
    return h.hexdigest()


def _grid_rotation(obj):
    m = _matrix(obj)[:3, :3]
    u, _, vt = np.linalg.svd(m)
    return u @ vt


def probe_world_positions(obj):
    return probe_grid.probe_positions(probe_grid.ProbeGrid(resolution=tuple(obj.firmament_probe.resolution),
                                                           matrix_world=_matrix(obj),
                                                           column_heights=column_heights(obj))).reshape(-1, 3)


def bake_range(scene, obj, start, stop):
    """Bake probes [start, stop) of a grid: (transfer (n, 9, 9), local (n, 9, 3), sun transfer
    (n, 9, 9)) in the grid's LOCAL frame (zeros for a pass its mode leaves out: the sun's bounce
    comes with the sky), and validity (n,) bool (False: inside geometry,
    probe_bake.probe_validity; load_grid replaces those by their neighbours)."""
    p = obj.firmament_probe
    pts = probe_world_positions(obj)[start:stop]
    transfer, local = probe_bake.bake_probes(scene, pts, samples=p.samples,
                                             local=p.mode in ('LOCAL', 'BOTH'), sky=p.mode in ('SKY', 'BOTH'),
                                             only=environment(obj))
    sun = probe_bake.bake_sun_transfer(scene, pts, samples=p.samples, only=environment(obj)) \
        if p.mode in ('SKY', 'BOTH') else None
    n = stop - start
    # world frame -> the grid's local frame (core.probe_grid stores local-frame SH)
    m = sh.sh9_rotation_matrix(_grid_rotation(obj).T)
    t = m @ transfer @ m.T if transfer is not None else np.zeros((n, 9, 9))
    s = m @ sun @ m.T if sun is not None else np.zeros((n, 9, 9))
    loc = np.einsum("ij,pjc->pic", m, local) if local is not None else np.zeros((n, 9, 3))
    return t, loc, s, probe_bake.probe_validity(scene, pts, environment(obj))


def signatures(scene, obj):
    """(scene signature, grid signature) of a grid as a bake records them."""
    others = {o for o in scene.objects if o.type == 'EMPTY' and o.firmament_probe.is_grid}
    return scene_signature(scene, others, obj), grid_signature(obj)


class BakeJob:
    """Bake grids chunk by chunk. ``step()`` bakes one chunk and saves it; ``done`` says when all are;
    ``cancel()`` stops (finished chunks stay on disk). Resumes partial bakes whose signatures match;
    a damaged cache is baked again from the start and replaced. Raises probe_cache.CacheError (a
    ValueError) at once for a cache it could not write (a newer Firmament's, an unusable cache ID)."""

    def __init__(self, scene, objects, chunk=64, folder=None):
        self.scene = scene
        self.folder = folder or cache_folder()
        view_layer = bpy.context.view_layer
        if view_layer is not None and bpy.context.scene == scene:
            view_layer.update()          # placements as the bake will see them (signatures)
        self.chunk = max(1, int(chunk))
        self.cancelled = False
        self.grids = []
        for obj in objects:
            ensure_uid(obj)
            # a newer Firmament's cache, or a cache ID that cannot name a file: refused before baking
            probe_cache.check_writable(self.folder, obj.firmament_probe.uid)
            n = probe_count(obj)
            scene_sig, sig = signatures(scene, obj)
            entry = probe_cache.read_grid(self.folder, obj.firmament_probe.uid, n, scene_sig, sig)
            sun = entry.sun if entry.sun is not None else np.zeros((n, 9, 9))
            if entry.status in ("partial", "ok") and entry.sun is None and obj.firmament_probe.mode != 'LOCAL':
                entry.status = "stale"            # a bake from before the sun transfer: bake it again
            if entry.status == "partial":
                transfer, local, start = entry.transfer, entry.local, entry.done
            elif entry.status == "ok":
                transfer, local, start = entry.transfer, entry.local, n          # nothing to do
            else:
                transfer, local, start = np.zeros((n, 9, 9)), np.zeros((n, 9, 3)), 0
            valid = entry.validity.copy() if entry.validity is not None and start else np.ones(n, bool)
            self.grids.append({"obj": obj, "n": n, "sig": sig, "scene_sig": scene_sig, "transfer": transfer,
                               "local": local, "sun": sun, "valid": valid,
                               "next": start, "resumed_from": start if entry.status == "partial" else 0})
        self.total = sum(g["n"] for g in self.grids)
        self.chunks_baked = 0

    @property
    def finished(self):
        return sum(g["next"] for g in self.grids)

    @property
    def done(self):
        return self.cancelled or all(g["next"] >= g["n"] for g in self.grids)

    def cancel(self):
        self.cancelled = True

    def status(self):
        return f"Baking probes: {self.finished} of {self.total}"

    def step(self):
        """Bake the next chunk of the first unfinished grid; returns the fraction done."""
        for g in self.grids:
            if g["next"] < g["n"]:
                self._bake_chunk(g)
                break
        return self.finished / max(self.total, 1)

    def _bake_chunk(self, g):
        obj, p = g["obj"], g["obj"].firmament_probe
        start, stop = g["next"], min(g["next"] + self.chunk, g["n"])
        g["transfer"][start:stop], g["local"][start:stop], g["sun"][start:stop], g["valid"][start:stop] = \
            bake_range(self.scene, obj, start, stop)
        g["next"] = stop
        probe_cache.write_grid(self.folder, p.uid, g["transfer"], g["local"], g["n"], stop, g["scene_sig"],
                               g["sig"], info={"mode": p.mode, "samples": p.samples, "object": obj.name},
                               validity=g["valid"], sun=g["sun"])
        self.chunks_baked += 1
        p.status = "" if stop >= g["n"] else f"{stop} of {g['n']} probes baked"

    def run(self):
        while not self.done:
            self.step()


def load_grid(obj, scene=None, folder=None):
    """(core.probe_grid.ProbeGrid or None, message) for a grid object: None with the reason when it is
    not baked, stale, partial or its cache is damaged (callers fall back to sky-only lighting)."""
    p = obj.firmament_probe
    n = probe_count(obj)
    if not p.uid:
        return None, f"{obj.name}: not baked yet"
    try:
        folder = folder or cache_folder()
    except ValueError as exc:
        return None, f"{obj.name}: {exc}"
    scene = scene or bpy.context.scene
    entry = _read_cached(folder, p.uid, n, *signatures(scene, obj))
    if entry.status != "ok":
        return None, f"{obj.name}: {entry.message}"
    res = tuple(p.resolution)
    transfer, local = entry.transfer.reshape(*res, 9, 9), entry.local.reshape(*res, 9, 3)
    sun = entry.sun.reshape(*res, 9, 9) if entry.sun is not None else None
    if entry.validity is not None and not entry.validity.all():
        valid = entry.validity.reshape(res)       # probes inside geometry take their neighbours' light
        transfer, local = probe_grid.dilate_invalid(transfer, valid), probe_grid.dilate_invalid(local, valid)
        sun = probe_grid.dilate_invalid(sun, valid) if sun is not None else None
    grid = probe_grid.ProbeGrid(resolution=res, matrix_world=_matrix(obj), priority=p.priority,
                                fade=tuple(p.fade), name=obj.name, column_heights=column_heights(obj),
                                transfer=transfer if p.mode in ('SKY', 'BOTH') else None,
                                sun_transfer=sun if p.mode in ('SKY', 'BOTH') and p.use_sun_bounce else None,
                                local=local if p.mode in ('LOCAL', 'BOTH') else None)
    return grid, ""


_read_memo = {}


def _stamp(path):
    try:
        st = os.stat(path)
        return st.st_mtime_ns, st.st_size
    except OSError:
        return None


def _read_cached(folder, uid, n, scene_sig, grid_sig):
    """probe_cache.read_grid, memoised by the modification times of the manifest and of the file it
    names (panels and the viewport ask every redraw; the checksum of a large bake is not free)."""
    key = (folder, uid, n, scene_sig, grid_sig, _stamp(os.path.join(folder, probe_cache.MANIFEST)))
    hit = _read_memo.get(key)
    if hit is not None and (hit[0].path is None or _stamp(hit[0].path) == hit[1]):
        return hit[0]
    if len(_read_memo) > 64:
        _read_memo.clear()
    entry = probe_cache.read_grid(folder, uid, n, scene_sig, grid_sig)
    _read_memo[key] = (entry, _stamp(entry.path) if entry.path else None)
    return entry


def grid_objects(scene, which='ALL', context=None):
    objs = [o for o in scene.objects if o.type == 'EMPTY' and o.firmament_probe.is_grid]
    if which == 'ACTIVE':
        active = context.active_object if context else None
        return [active] if active in objs else []
    if which == 'SELECTED':
        return [o for o in objs if o.select_get()]
    return objs


classes = (FirmamentProbeGrid,)
_register, _unregister = bpy.utils.register_classes_factory(classes)


def register():
    _register()
    bpy.types.Object.firmament_probe = PointerProperty(type=FirmamentProbeGrid)


def unregister():
    del bpy.types.Object.firmament_probe
    _unregister()
