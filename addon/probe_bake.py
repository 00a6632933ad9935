"""Baking light-probe irradiance with Cycles: many probes and directions in ONE bake call.

Recipe (../shared/docs/blender-5.3-notes.md, "Cycles for probe baking"): a temporary mesh holds,
for every probe and every direction of core.probe_fit.fit_directions(), a tiny quad at the probe's
position facing that direction; each quad's UVs cover exactly one texel of a float image, which is
the active Image Texture node of the quads' white diffuse material. One
``bpy.ops.object.bake(type='DIFFUSE', pass_filter={'DIRECT', 'INDIRECT'})`` then writes E(n) / pi
into every texel. The quads are invisible to every ray type but the camera's (otherwise they
occlude one another), so they see the scene as if they were not there.

Passes (the talk's split, "Indirect Diffuse: Local probe"):
  - local lights (irradiance volume): the world black, the Firmament sun and moon off, the scene's
    own lamps and emitters on;
  - sky transfer (PRT): every lamp off, the world replaced by BASIS_OFFSET + Y_j (core.probe_fit),
    four bakes, plus a dark one (world black, lamps off) that takes the light of emissive surfaces
    back out: emitters belong to the local pass.
  - sun transfer (bake_sun_transfer): the same basis worlds, Cycles' INDIRECT pass alone: what
    a directional lamp gives a probe after one bounce or more, for any sun direction.
Everything made here is removed afterwards, and the scene's world, lamp visibility and
selection are restored, even when a bake fails or is cancelled.
"""
import contextlib
import math

import bpy
import numpy as np

from ..core import probe_fit, sh
from .nodes.builder import new_material, new_world

_PREFIX = "firmament_probe_bake"


def _texture_size(count):
    side = max(4, int(math.ceil(math.sqrt(count))))
    return side, side


def _bake_mesh(points, directions, size, quad=1e-4):
    """Object with one tiny quad per (point, direction), UV on its own texel; returns the object."""
    p = np.asarray(points, float).reshape(-1, 3)
    d = np.asarray(directions, float).reshape(-1, 3)
    n_p, n_d = len(p), len(d)
    w, h = size
    # an orthonormal frame (t, b, n) per direction
    helper = np.where(np.abs(d[:, 2:3]) < 0.9, np.array([[0.0, 0.0, 1.0]]), np.array([[1.0, 0.0, 0.0]]))
    t = np.cross(helper, d)
    t /= np.linalg.norm(t, axis=1, keepdims=True)
    b = np.cross(d, t)
    corners = np.array([[-1, -1], [1, -1], [1, 1], [-1, 1]], float) * (0.5 * quad)
    # vertices (P, D, 4, 3): counter-clockwise seen from the normal's side
    offs = corners[None, :, 0:1] * t[:, None, :] + corners[None, :, 1:2] * b[:, None, :]     # (D, 4, 3)
    verts = (p[:, None, None, :] + offs[None]).reshape(-1, 3)
    faces = np.arange(n_p * n_d * 4).reshape(-1, 4)
    mesh = bpy.data.meshes.new(_PREFIX)
    mesh.vertices.add(len(verts))
    mesh.vertices.foreach_set("co", verts.astype(np.float32).ravel())
    mesh.loops.add(len(faces) * 4)
    mesh.loops.foreach_set("vertex_index", faces.astype(np.int32).ravel())
    mesh.polygons.add(len(faces))
    mesh.polygons.foreach_set("loop_start", (np.arange(len(faces)) * 4).astype(np.int32))
    mesh.polygons.foreach_set("loop_total", np.full(len(faces), 4, np.int32))
    uv = mesh.uv_layers.new(name="UVMap")
    k = np.arange(len(faces))
    tx, ty = k % w, k // w
    u0, v0 = tx / w, ty / h
    du, dv = 1.0 / w, 1.0 / h
    uvs = np.stack([np.stack([u0, v0], -1), np.stack([u0 + du, v0], -1),
                    np.stack([u0 + du, v0 + dv], -1), np.stack([u0, v0 + dv], -1)], 1)
    uv.data.foreach_set("uv", uvs.astype(np.float32).ravel())
    mesh.update()
    mesh.validate()
    obj = bpy.data.objects.new(_PREFIX, mesh)
    for attr in ("visible_diffuse", "visible_glossy", "visible_transmission", "visible_volume_scatter",
                 "visible_shadow"):
        setattr(obj, attr, False)
    obj.visible_camera = True
    return obj


def _bake_material(image):
    mat, nt = new_material(_PREFIX)
    diffuse = nt.nodes.new("ShaderNodeBsdfDiffuse")
    diffuse.inputs["Color"].default_value = (1.0, 1.0, 1.0, 1.0)
    out = nt.nodes.new("ShaderNodeOutputMaterial")
    nt.links.new(diffuse.outputs[0], out.inputs["Surface"])
    tex = nt.nodes.new("ShaderNodeTexImage")
    tex.image = image
    nt.nodes.active = tex
    return mat


def _basis_world(channels):
    """A world emitting BASIS_OFFSET + Y_j(direction) in each colour channel (j from `channels`, None:
    the offset alone)."""
    world, nt = new_world(_PREFIX)
    texco = nt.nodes.new("ShaderNodeTexCoord")
    norm = nt.nodes.new("ShaderNodeVectorMath")
    norm.operation = 'NORMALIZE'
    nt.links.new(texco.outputs["Generated"], norm.inputs[0])
    sep = nt.nodes.new("ShaderNodeSeparateXYZ")
    nt.links.new(norm.outputs["Vector"], sep.inputs[0])
    x, y, z = sep.outputs[0], sep.outputs[1], sep.outputs[2]

    def math(op, a, b):
        m = nt.nodes.new("ShaderNodeMath")
        m.operation = op
        for i, v in enumerate((a, b)):
            if isinstance(v, (int, float)):
                m.inputs[i].default_value = float(v)
            else:
                nt.links.new(v, m.inputs[i])
        return m.outputs[0]

    def mul(a, b):
        return math('MULTIPLY', a, b)

    def add(a, b):
        return math('ADD', a, b)

    c0, c1, c2, c3, c4 = sh.SH9_C0, sh.SH9_C1, sh.SH9_C2, sh.SH9_C3, sh.SH9_C4

    def basis(j):
        if j == 0:
            return c0
        if j == 1:
            return mul(y, c1)
        if j == 2:
            return mul(z, c1)
        if j == 3:
            return mul(x, c1)
        if j == 4:
            return mul(mul(x, y), c2)
        if j == 5:
            return mul(mul(y, z), c2)
        if j == 6:
            return mul(add(mul(mul(z, z), 3.0), -1.0), c3)
        if j == 7:
            return mul(mul(x, z), c2)
        if j == 8:
            return mul(add(mul(x, x), mul(mul(y, y), -1.0)), c4)
        raise ValueError(j)

    comb = nt.nodes.new("ShaderNodeCombineColor")
    for c in range(3):
        if channels is None:
            comb.inputs[c].default_value = probe_fit.BASIS_OFFSET
        else:
            v = basis(channels[c])
            if isinstance(v, float):
                comb.inputs[c].default_value = probe_fit.BASIS_OFFSET + v
            else:
                nt.links.new(add(v, probe_fit.BASIS_OFFSET), comb.inputs[c])
    bg = nt.nodes.new("ShaderNodeBackground")
    bg.inputs["Strength"].default_value = 1.0
    nt.links.new(comb.outputs[0], bg.inputs["Color"])
    out = nt.nodes.new("ShaderNodeOutputWorld")
    nt.links.new(bg.outputs[0], out.inputs["Surface"])
    return world


def _black_world():
    world, nt = new_world(_PREFIX, clear=False)
    bg = nt.nodes.get("Background") or nt.nodes.new("ShaderNodeBackground")
    bg.inputs["Strength"].default_value = 0.0
    bg.inputs["Color"].default_value = (0.0, 0.0, 0.0, 1.0)
    return world


@contextlib.contextmanager
def bake_rig(scene, points, directions, samples, only=None):
    """A temporary bake set-up: yields bake(world, lamps_on) -> (P, D, 3) irradiance (W/m2 units of
    the scene's radiance), restoring everything on exit. only: the objects to keep renderable (a
    moving grid's environment; None: all)."""
    context_scene = scene
    made = {}
    saved = {"world": scene.world, "engine": scene.render.engine,
             "samples": scene.cycles.samples, "use_denoising": scene.cycles.use_denoising,
             "selection": [o for o in scene.objects if o.select_get()],
             "active": bpy.context.view_layer.objects.active if bpy.context.view_layer else None}
    lamps = [o for o in scene.objects if o.type == 'LIGHT']
    saved["lamps"] = [(o, o.hide_render) for o in lamps]
    hidden = [o for o in scene.objects if only is not None and o not in only and o.type != 'LIGHT' and not o.hide_render]
    n_p, n_d = len(points), len(directions)
    size = _texture_size(n_p * n_d)
    try:
        made["image"] = image = bpy.data.images.new(_PREFIX, size[0], size[1], alpha=False, float_buffer=True)
        image.colorspace_settings.is_data = True
        made["material"] = mat = _bake_material(image)
        made["object"] = obj = _bake_mesh(points, directions, size)
        made["mesh"] = obj.data
        obj.data.materials.append(mat)
        scene.collection.objects.link(obj)
        for o in hidden:
            o.hide_render = True
        scene.render.engine = 'CYCLES'
        scene.cycles.samples = int(samples)
        scene.cycles.use_denoising = False
        made["worlds"] = []

        def bake(world, lamps_on, pass_filter=frozenset({'DIRECT', 'INDIRECT'})):
            for o, _hidden in saved["lamps"]:
                o.hide_render = not lamps_on(o) or (only is not None and o not in only)
            scene.world = world
            vl = bpy.context.view_layer
            for o in scene.objects:
                if o.select_get():
                    o.select_set(False)
            obj.select_set(True)
            vl.objects.active = obj
            result = bpy.ops.object.bake(type='DIFFUSE', pass_filter=set(pass_filter), margin=0,
                                         use_clear=True, target='IMAGE_TEXTURES')
            if result != {'FINISHED'}:
                raise RuntimeError(f"Cycles bake returned {result}")
            px = np.empty(size[0] * size[1] * 4, np.float32)
            image.pixels.foreach_get(px)
            texels = px.reshape(-1, 4)[: n_p * n_d, :3].astype(float)
            return texels.reshape(n_p, n_d, 3) * math.pi

        yield bake, made
    finally:
        scene.world = saved["world"]
        scene.render.engine = saved["engine"]
        scene.cycles.samples = saved["samples"]
        scene.cycles.use_denoising = saved["use_denoising"]
        for o, was_hidden in saved["lamps"]:
            o.hide_render = was_hidden
        for o in hidden:
            o.hide_render = False
        if "object" in made:
            bpy.data.objects.remove(made["object"])
        if "mesh" in made:
            bpy.data.meshes.remove(made["mesh"])
        if "material" in made:
            bpy.data.materials.remove(made["material"])
        if "image" in made:
            bpy.data.images.remove(made["image"])
        for w in made.get("worlds", []):
            bpy.data.worlds.remove(w)
        for o in saved["selection"]:
            if o.name in context_scene.objects:
                o.select_set(True)
        if bpy.context.view_layer is not None:
            bpy.context.view_layer.objects.active = saved["active"]


def is_firmament_lamp(scene, obj):
    props = getattr(scene, "firmament", None)
    return props is not None and obj in (props.sun_object, props.moon_object)


def bake_probes(scene, points, samples=64, local=True, sky=True, progress=None, only=None):
    """Bake probes at world points: (transfer (P, 9, 9) or None, local radiance SH (P, 9, 3) or None).

    progress(done, total) is called after each Cycles bake (6 for both passes)."""
    dirs = probe_fit.fit_directions()
    steps = (1 if local else 0) + (5 if sky else 0)
    done = 0
    transfer = local_sh = None
    with bake_rig(scene, points, dirs, samples, only) as (bake, made):
        if local:
            w = _black_world()
            made["worlds"].append(w)
            e = bake(w, lambda o: not is_firmament_lamp(scene, o))
            local_sh = probe_fit.radiance_sh_from_irradiance(e, dirs)
            done += 1
            if progress:
                progress(done, steps)
        if sky:
            results = []
            for channels in (None,) + probe_fit.BASIS_BAKES:
                w = _basis_world(channels)
                made["worlds"].append(w)
                results.append(bake(w, lambda o: False))
                done += 1
                if progress:
                    progress(done, steps)
            # emissive surfaces shine in every one of these bakes: the differences cancel them, the
            # offset bake (the constant column) needs them taken out with a dark bake
            w = _black_world()
            made["worlds"].append(w)
            dark = bake(w, lambda o: False)
            done += 1
            if progress:
                progress(done, steps)
            transfer = probe_fit.transfer_from_bakes(results[0] - dark, [r - dark for r in results[1:]], dirs)
    return transfer, local_sh


def bake_sun_transfer(scene, points, samples=64, progress=None, only=None):
    """The sun transfer (P, 9, 9) at world points: like the sky transfer, but of the light that
    reaches a probe after at least one bounce (Cycles' INDIRECT pass alone), every lamp off. A
    directional lamp of irradiance E from direction s then gives the probe E T_sun Y(s)
    (core.probe_grid.probe_sh): its bounce off a sunlit floor, the ground, a wall, while its direct
    light stays the lit passes' own (shadowed by their cascades, not blurred into the probe).
    Five bakes (the offset world and four basis worlds) plus a dark one for emitters' bounces."""
    dirs = probe_fit.fit_directions()
    indirect = frozenset({'INDIRECT'})
    results = []
    with bake_rig(scene, points, dirs, samples, only) as (bake, made):
        for k, channels in enumerate((None,) + probe_fit.BASIS_BAKES + ("dark",)):
            w = _black_world() if channels == "dark" else _basis_world(channels)
            made["worlds"].append(w)
            results.append(bake(w, lambda o: False, indirect))
            if progress:
                progress(k + 1, len(probe_fit.BASIS_BAKES) + 2)
    dark = results[-1]
    return probe_fit.transfer_from_bakes(results[0] - dark, [r - dark for r in results[1:-1]], dirs)


INVALID_BACKFACE_FRACTION = 0.25     # a probe whose rays hit back faces this often is inside geometry


def probe_validity(scene, points, only=None, directions=None):
    """(P,) bool: False for probes inside geometry - more than INVALID_BACKFACE_FRACTION of the rays
    along the fit directions hit a back face first (scene.ray_cast on the evaluated scene). Hits on
    objects outside `only` (a moving grid's environment) are ignored."""
    dirs = probe_fit.fit_directions() if directions is None else np.asarray(directions, float)
    dg = bpy.context.evaluated_depsgraph_get()
    valid = np.ones(len(points), bool)
    for i, p in enumerate(np.asarray(points, float)):
        back = 0
        for d in dirs:
            hit, _loc, normal, _index, obj, _matrix = scene.ray_cast(dg, tuple(p), tuple(d))
            if hit and (only is None or obj in only or getattr(obj, "original", None) in only) \
                    and float(np.dot(normal, d)) > 0.0:
                back += 1
        valid[i] = back <= INVALID_BACKFACE_FRACTION * len(dirs)
    return valid


def bake_irradiance(scene, points, normals_world=None, samples=64, world=None, lamps=True):
    """Reference irradiance (P, D, 3) at points for the fit directions (or given normals), with the
    scene's current world (or `world`) and lamps: what a probe should reproduce."""
    dirs = probe_fit.fit_directions() if normals_world is None else np.asarray(normals_world, float)
    with bake_rig(scene, points, dirs, samples) as (bake, _made):
        return bake(world if world is not None else scene.world, lambda o: lamps)
