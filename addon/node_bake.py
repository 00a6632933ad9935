"""Node subgraphs the engine cannot compile, baked once with Cycles into textures over the mesh.

The engine's node compiler (engine/node_compiler.py) turns every node output it has no GLSL for
(procedural textures: Noise, Voronoi, Wave, Brick...; Blackbody, Ambient Occlusion, Geometry's
Pointiness...) into a `BakeSlot`: an image slot sampled at the mesh's bake UVs (its render-active UV
map; for a mesh without one, core.uv_atlas's polygon atlas). This module fills those slots:

- `bake_objects` (operator firmament.bake_node_textures) gives Cycles a temporary copy of each
  material whose active output is an Emission of the slot's socket (exposed through the node groups
  on its path by temporary copies of the groups), on a temporary object holding the evaluated mesh
  at the object's place, and bakes EMIT into a float image over the bake UVs; everything made is
  removed and the selection, render engine and samples restored, even when a bake fails;
- results are kept by a key: the hash of the material's whole node tree (values included), the
  slot's path and the mesh (positions and bake UVs), in memory and, for a saved file, in
  //firmament_cache/node_bakes/<key>.exr, so farm nodes and later sessions reuse them and any edit
  of the tree or the mesh makes the bake "not baked yet" instead of wrong;
- `material_variant` (engine sync) gives a material its baked images for one mesh, once per
  (material, mesh), with a line saying what was baked, over which UVs, and what is still to bake.

Baking cannot run inside a render: Cycles' bake inside a RenderEngine.render (or a render_pre
handler) frees the calling engine or swallows its render (measured in background Blender 5.3), so
bakes are an explicit step, like the probe bakes.
"""
import copy
import dataclasses
import hashlib
import os

import bpy
import numpy as np

from ..core import exr
from ..core import uv_atlas
from . import probes
from .nodes.builder import new_material

SUBDIR = "node_bakes"
_PREFIX = "firmament_node_bake"
_MEMORY = {}          # key -> (H, W, 3) float32
_DISK = {}            # path -> (stat, pixels)
_MEMORY_LIMIT = 64


@dataclasses.dataclass
class BakedImage:
    """A bake's texels for an image slot (gpu_scene uploads them as a float texture)."""
    name: str
    pixels: np.ndarray         # (H, W, 3) float32, row 0 at the bottom


# ------------------------------------------------------------------------------------------------
# Keys
# ------------------------------------------------------------------------------------------------

_BASE_PROPS = None


def _base_props():
    global _BASE_PROPS
    if _BASE_PROPS is None:
        _BASE_PROPS = {p.identifier for p in bpy.types.ShaderNode.bl_rna.properties} | {"rna_type"}
    return _BASE_PROPS


def _value(v):
    if isinstance(v, (int, float, str, bool)) or v is None:
        return repr(v)
    if isinstance(v, bpy.types.ID):
        return f"ID:{type(v).__name__}:{v.name}:{getattr(v, 'filepath', '')}"
    try:
        return repr(tuple(v))
    except TypeError:
        return type(v).__name__


def _struct(obj, depth=0):
    """Values of a node property struct (Color Ramp, curve mapping, image user) as text."""
    if depth > 3:
        return ""
    parts = []
    for p in obj.bl_rna.properties:
        if p.identifier == "rna_type":
            continue
        v = getattr(obj, p.identifier, None)
        if p.type == "POINTER" and v is not None and not isinstance(v, bpy.types.ID):
            parts.append(f"{p.identifier}({_struct(v, depth + 1)})")
        elif p.type == "COLLECTION":
            parts.append(f"{p.identifier}[" + ",".join(_struct(e, depth + 1) for e in v) + "]")
        else:
            parts.append(f"{p.identifier}={_value(v)}")
    return ";".join(parts)


def tree_digest(tree, seen=None):
    """A hash of a node tree with its values, links and the groups it uses (recursively)."""
    seen = set() if seen is None else seen
    h = hashlib.sha1()
    if tree is None or tree.name in seen:
        return ""
    seen.add(tree.name)
    base = _base_props()
    for node in sorted(tree.nodes, key=lambda n: n.name):
        h.update(f"N|{node.bl_idname}|{node.name}|{node.mute}|".encode())
        for p in node.bl_rna.properties:
            if p.identifier in base:
                continue
            v = getattr(node, p.identifier, None)
            if p.type == "POINTER" and v is not None and not isinstance(v, bpy.types.ID):
                h.update(f"{p.identifier}({_struct(v)})".encode())
            elif p.type != "COLLECTION":
                h.update(f"{p.identifier}={_value(v)}".encode())
        if node.bl_idname == "ShaderNodeGroup":
            h.update(tree_digest(node.node_tree, seen).encode())
        for s in node.inputs:
            dv = _value(s.default_value) if hasattr(s, "default_value") and not s.is_linked else "-"
            h.update(f"I|{s.identifier}|{s.enabled}|{dv}".encode())
    for lk in sorted(tree.links, key=lambda k: (k.to_node.name, k.to_socket.identifier)):
        h.update(f"L|{lk.from_node.name}|{lk.from_socket.identifier}|{lk.to_node.name}|{lk.to_socket.identifier}|"
                 f"{lk.is_muted}|{lk.is_valid}".encode())
    return h.hexdigest()


def mesh_digest(mesh):
    """A hash of an engine MeshData's geometry and bake UVs (sync.extract_mesh), kept on it."""
    from .engine.node_compiler import BAKE_UV
    if mesh.bake_digest is None:
        h = hashlib.sha1()
        h.update(np.ascontiguousarray(mesh.positions, np.float32).tobytes())
        uv = mesh.uv_maps.get(BAKE_UV)
        if uv is not None:
            h.update(np.ascontiguousarray(uv, np.float32).tobytes())
        mesh.bake_digest = h.hexdigest()[:20]
    return mesh.bake_digest


def bake_key(tree_hash, slot, mesh_hash):
    return hashlib.sha1(f"{tree_hash}|{slot.name}|{slot.socket_type}|{mesh_hash}".encode()).hexdigest()[:24]


# ------------------------------------------------------------------------------------------------
# The store: memory, then //firmament_cache/node_bakes/
# ------------------------------------------------------------------------------------------------

def _folder():
    try:
        return os.path.join(probes.cache_folder(), SUBDIR)
    except ValueError:
        return None                     # an unsaved file keeps its bakes in memory only


def lookup(key):
    """The bake's (H, W, 3) texels or None (never baked, or a damaged file: a bake repairs it)."""
    hit = _MEMORY.get(key)
    if hit is not None:
        return hit
    folder = _folder()
    if folder is None:
        return None
    path = os.path.join(folder, key + ".exr")
    try:
        st = os.stat(path)
    except OSError:
        return None
    stamp = (st.st_mtime_ns, st.st_size)
    cached = _DISK.get(path)
    if cached is not None and cached[0] == stamp:
        return cached[1]
    try:
        pixels = exr.read_rgb(path)
    except ValueError:
        return None
    if not np.isfinite(pixels).all():
        pixels = np.where(np.isfinite(pixels), pixels, 0.0).astype(np.float32)
    _DISK[path] = (stamp, pixels)
    return pixels


def store(key, pixels):
    """Keep a bake in memory and, for a saved file, on disk (atomic). Returns the path or ""."""
    pixels = np.ascontiguousarray(pixels, np.float32)
    if len(_MEMORY) >= _MEMORY_LIMIT:
        _MEMORY.pop(next(iter(_MEMORY)))
    _MEMORY[key] = pixels
    folder = _folder()
    if folder is None:
        return ""
    os.makedirs(folder, exist_ok=True)
    path = os.path.join(folder, key + ".exr")
    exr.write_rgb(path, pixels)
    return path


def forget_memory():
    """Drop the in-memory bakes (tests: what a new session sees)."""
    _MEMORY.clear()
    _DISK.clear()


# ------------------------------------------------------------------------------------------------
# The engine's side
# ------------------------------------------------------------------------------------------------

def _uv_description(mesh):
    from .engine.node_compiler import BAKE_UV
    if mesh.bake_uv_name:
        return f"over UV map '{mesh.bake_uv_name}'"
    return "over a polygon atlas (the mesh has no UV map: approximated, " \
           f"{uv_atlas.texels_per_cell(mesh.polygon_count, 512):.0f} texels per polygon at 512 px)" \
        if BAKE_UV in mesh.uv_maps else "without UVs"


def material_variant(materials, base, mat, mesh, obj_name, warnings):
    """The name in `materials` of `base` (a material with BakeSlots) for one mesh, made once per
    (material, mesh): its images with the bakes of this (tree, mesh) filled in, or black (reads as
    0) where none is baked yet, with a line for the object that first uses it."""
    from .engine.node_compiler import BakeSlot
    m_hash = mesh_digest(mesh)
    name = f"{base.name}\x1f{m_hash}"
    if name in materials:
        return name
    t_hash = tree_digest(mat.node_tree)
    prog = copy.copy(base.program)       # the same source, shader and values; its own images
    prog.images = list(prog.images)
    baked, missing = [], []
    for i, im in enumerate(prog.images):
        if not isinstance(im, BakeSlot):
            continue
        key = bake_key(t_hash, im, m_hash)
        px = lookup(key)
        if px is None:
            prog.images[i] = None
            missing.append(im)
        else:
            prog.images[i] = BakedImage(name=f"{_PREFIX}:{key}", pixels=px)
            baked.append(im)
    def what(slots):
        return ", ".join(f"'{s.node_name}'" + (f" (into {s.into})" if s.into else "") for s in slots)

    where = f"object '{obj_name}', material '{mat.name}'"
    if baked:
        warnings.append(f"{where}: {what(baked)} drawn from a Cycles bake {_uv_description(mesh)}")
    if missing:
        warnings.append(f"{where}: {what(missing)} not baked for this mesh yet (or the tree or mesh changed "
                        "since): Render Properties > Firmament > Bake Node Textures; reads as 0 until then")
    materials[name] = dataclasses.replace(base, name=name, program=prog)
    return name


# ------------------------------------------------------------------------------------------------
# Cycles bakes
# ------------------------------------------------------------------------------------------------

_SOCKET_TYPES = {"VALUE": "NodeSocketFloat", "INT": "NodeSocketFloat", "BOOLEAN": "NodeSocketFloat",
                 "RGBA": "NodeSocketColor", "VECTOR": "NodeSocketVector"}


def _expose(tree, slot, path, made):
    """The output socket of `tree` carrying the slot's value: the node's own output at the top
    level; through node groups, a new output on temporary copies of the groups on the path."""
    if not path:
        node = tree.nodes.get(slot.node_name)
        if node is None:
            raise ValueError(f"node '{slot.node_name}' not found")
        for out in node.outputs:
            if out.identifier == slot.output:
                return out
        raise ValueError(f"output '{slot.output}' of '{slot.node_name}' not found")
    gnode = tree.nodes.get(path[0])
    if gnode is None or gnode.node_tree is None:
        raise ValueError(f"node group '{path[0]}' not found")
    sub = gnode.node_tree.copy()
    made.append(sub)
    gnode.node_tree = sub
    inner = _expose(sub, slot, path[1:], made)
    item = sub.interface.new_socket(name="firmament_bake", in_out='OUTPUT',
                                    socket_type=_SOCKET_TYPES.get(slot.socket_type, "NodeSocketColor"))
    outs = [n for n in sub.nodes if n.bl_idname == "NodeGroupOutput"]
    gout = next((n for n in outs if n.is_active_output), None) or (outs[0] if outs else sub.nodes.new("NodeGroupOutput"))
    target = next(s for s in gout.inputs if s.identifier == item.identifier)
    sub.links.new(inner, target)
    return next(s for s in gnode.outputs if s.identifier == item.identifier)


def _bake_material(mat, slot, image, made):
    """A temporary copy of `mat` whose active output emits the slot's value, with `image` the
    active Image Texture node (the bake's target)."""
    dup = mat.copy()
    made.append(dup)
    tree = dup.node_tree
    sock = _expose(tree, slot, slot.path, made)
    em = tree.nodes.new("ShaderNodeEmission")
    em.inputs["Strength"].default_value = 1.0
    tree.links.new(sock, em.inputs["Color"])
    out = tree.nodes.new("ShaderNodeOutputMaterial")
    out.target = 'ALL'
    tree.links.new(em.outputs[0], out.inputs["Surface"])
    for n in tree.nodes:
        if n.bl_idname == "ShaderNodeOutputMaterial" and n != out:
            n.is_active_output = False
    out.is_active_output = True
    tex = tree.nodes.new("ShaderNodeTexImage")
    tex.image = image
    tree.nodes.active = tex
    return dup


def _filler_material(image, made):
    """The material of the faces a bake does not target: writes into a scratch image."""
    mat, tree = new_material(_PREFIX + "_other")
    made.append(mat)
    tex = tree.nodes.new("ShaderNodeTexImage")
    tex.image = image
    tree.nodes.active = tex
    return mat


def objects_to_bake(scene, scope, context=None):
    """Mesh-like objects of the scene (or the selected ones) whose materials have BakeSlots."""
    from .engine import node_compiler
    objs = list(context.selected_objects) if scope == 'SELECTED' and context is not None else list(scene.objects)
    out = []
    for obj in objs:
        if obj.type not in {'MESH', 'CURVE', 'SURFACE', 'META', 'FONT'} or obj.hide_render:
            continue
        for slot in obj.material_slots:
            mat = slot.material
            if mat is not None and mat.node_tree is not None and node_compiler.compile_material(mat).bakes:
                out.append(obj)
                break
    return out


class NodeBakeJob:
    """The bakes of the objects' BakeSlots that are not baked yet (all with force), one Cycles
    bake per `step` (the operator's modal steps: progress and Esc between them). Each step sets the
    scene up and restores it (render engine, samples, selection, active object) and removes what it
    made, even when the bake fails, so between steps and after a cancel the scene is the user's."""

    def __init__(self, scene, objects, size=512, samples=16, margin=8, force=False):
        from .engine import node_compiler, sync
        self.scene, self.size, self.samples, self.margin = scene, int(size), int(samples), int(margin)
        self.skipped, self.finished, self.messages, self.todo = 0, 0, [], []
        depsgraph = bpy.context.evaluated_depsgraph_get()
        for obj in objects:
            ob_eval = obj.evaluated_get(depsgraph)
            mesh = sync.mesh_of_object(ob_eval)
            if mesh is None:
                self.messages.append(f"{obj.name}: no faces to bake on")
                continue
            m_hash = mesh_digest(mesh)
            for index, mslot in enumerate(ob_eval.material_slots):
                mat = mslot.material
                if mat is None or mat.node_tree is None:
                    continue
                prog = node_compiler.compile_material(mat.original)
                t_hash = tree_digest(mat.original.node_tree)
                for bslot in prog.bakes:
                    key = bake_key(t_hash, bslot, m_hash)
                    if not force and lookup(key) is not None:
                        self.skipped += 1
                        continue
                    self.todo.append((obj.name, index, mat.original.name, bslot, key))

    @property
    def total(self):
        return len(self.todo)

    @property
    def done(self):
        return self.finished >= len(self.todo)

    def status(self):
        return f"Baking node textures: {self.finished} of {self.total}"

    def step(self):
        """Bake the next slot; returns the fraction done."""
        if self.done:
            return 1.0
        obj_name, index, mat_name, bslot, key = self.todo[self.finished]
        obj, mat = bpy.data.objects.get(obj_name), bpy.data.materials.get(mat_name)
        if obj is None or mat is None:
            self.messages.append(f"{obj_name}: removed before its bake")
        else:
            store(key, self._bake(obj, index, mat, bslot))
        self.finished += 1
        return self.finished / max(self.total, 1)

    def run(self, progress=None):
        while not self.done:
            if progress is not None:
                progress(self.finished, self.total)
            self.step()
        return self

    def _bake(self, obj, index, mat, bslot):
        scene, size = self.scene, self.size
        saved = {"engine": scene.render.engine, "samples": scene.cycles.samples,
                 "denoise": scene.cycles.use_denoising,
                 "selection": [o for o in scene.objects if o.select_get()],
                 "active": bpy.context.view_layer.objects.active if bpy.context.view_layer else None}
        made = []
        try:
            scene.render.engine = 'CYCLES'
            scene.cycles.samples = self.samples
            scene.cycles.use_denoising = False
            depsgraph = bpy.context.evaluated_depsgraph_get()
            scratch = bpy.data.images.new(_PREFIX + "_scratch", 4, 4, float_buffer=True)
            made.append(scratch)
            filler = _filler_material(scratch, made)
            image = bpy.data.images.new(_PREFIX, size, size, alpha=False, float_buffer=True)
            made.append(image)
            image.colorspace_settings.is_data = True
            bake_mat = _bake_material(mat, bslot, image, made)
            tmp_obj = _bake_object(scene, obj, depsgraph, index, bake_mat, filler, made)
            for o in scene.objects:
                if o.select_get():
                    o.select_set(False)
            tmp_obj.select_set(True)
            bpy.context.view_layer.objects.active = tmp_obj
            result = bpy.ops.object.bake(type='EMIT', margin=self.margin, margin_type='EXTEND',
                                         use_clear=True, target='IMAGE_TEXTURES')
            if result != {'FINISHED'}:
                raise RuntimeError(f"Cycles bake returned {result}")
            px = np.empty(size * size * 4, np.float32)
            image.pixels.foreach_get(px)
            return px.reshape(size, size, 4)[..., :3]
        finally:
            scene.render.engine = saved["engine"]
            scene.cycles.samples = saved["samples"]
            scene.cycles.use_denoising = saved["denoise"]
            _remove(made)
            for o in scene.objects:
                if o.select_get() and o not in saved["selection"]:
                    o.select_set(False)
            for o in saved["selection"]:
                if o.name in scene.objects:
                    o.select_set(True)
            if bpy.context.view_layer is not None:
                bpy.context.view_layer.objects.active = saved["active"]


def bake_objects(scene, objects, size=512, samples=16, margin=8, force=False, progress=None):
    """Bake every BakeSlot of the objects' materials that is not baked yet (all with force), at
    once. Returns (baked, skipped, messages)."""
    job = NodeBakeJob(scene, objects, size, samples, margin, force).run(progress)
    return job.finished, job.skipped, job.messages


def _bake_object(scene, obj, depsgraph, index, bake_mat, filler, made):
    """A temporary object with the evaluated mesh of `obj` at its place, `bake_mat` on slot
    `index` and the filler on the others, the bake UVs its active UV map."""
    from .engine.sync import atlas_loop_uvs
    ob_eval = obj.evaluated_get(depsgraph)
    mesh = bpy.data.meshes.new_from_object(ob_eval, preserve_all_data_layers=True, depsgraph=depsgraph)
    made.append(mesh)
    render = next((layer for layer in mesh.uv_layers if layer.active_render), None) or \
        (mesh.uv_layers[0] if len(mesh.uv_layers) else None)
    if render is None:
        layer = mesh.uv_layers.new(name=_PREFIX)
        layer.uv.foreach_set("vector", atlas_loop_uvs(mesh).ravel())
        render = layer
    mesh.uv_layers.active = render
    tmp = bpy.data.objects.new(_PREFIX, mesh)
    made.append(tmp)
    tmp.matrix_world = obj.matrix_world
    scene.collection.objects.link(tmp)
    n_slots = max(len(mesh.materials), len(ob_eval.material_slots), index + 1)
    mesh.materials.clear()
    for i in range(n_slots):
        mesh.materials.append(bake_mat if i == index else filler)
    return tmp


def _remove(ids):
    for id_ in reversed(list(ids)):
        try:
            coll = {bpy.types.Object: bpy.data.objects, bpy.types.Mesh: bpy.data.meshes,
                    bpy.types.Material: bpy.data.materials, bpy.types.Image: bpy.data.images}
            for t, c in coll.items():
                if isinstance(id_, t):
                    c.remove(id_)
                    break
            else:
                if isinstance(id_, bpy.types.NodeTree):
                    bpy.data.node_groups.remove(id_)
        except ReferenceError:
            pass
