"""The GPU side of a synced scene, kept across frames: vertex buffers, image textures, material
bindings, render targets; and the helpers every pass shares (float textures, drawing the instances).

Everything the GPU sees is in scene-linear Rec.709, Cycles' units (addon/engine/sync.py).
"""
import numpy as np

from . import shaders
from . import sync as sync_mod

def float_texture(array, fmt="RGBA32F"):
    """(H, W, C) float array -> a GPUTexture (C = 1 for R32F, 4 for RGBA*)."""
    import gpu
    a = np.ascontiguousarray(array, np.float32)
    if a.ndim == 2:
        a = a[..., None]
    h, w = a.shape[:2]
    buf = gpu.types.Buffer("FLOAT", a.size, a.ravel())
    return gpu.types.GPUTexture((w, h), format=fmt, data=buf)


def sync_point(fb, x=0, y=0):
    """Wait for the GPU to finish the work queued on `fb` (a one-texel read)."""
    with fb.bind():
        fb.read_color(x, y, 1, 1, 4, 0, "FLOAT")



class GPUScene:
    """Vertex buffers per (mesh, material slot) and image textures, rebuilt only for what changed."""

    def __init__(self):
        self.batches = {}            # mesh key -> (MeshData identity, {slot: batch})
        self.images = {}             # image name -> (update tag, GPUTexture)
        self._white = self._black = None
        self._sky_tables = None      # (SkyLuts, {sampler: texture})
        self._dfg = None
        self.material_bindings = {}  # material name -> (samplers, push constants), for bindings_version
        self.bindings_version = None

    def dfg_lut(self):
        """The BRDF's split-sum table (core.brdf.dfg_table) as an RGBA32F texture."""
        if self._dfg is None:
            from ...core import brdf
            t = brdf.dfg_table()
            self._dfg = float_texture(np.concatenate([t, np.zeros(t.shape[:2] + (2,), np.float32)], -1))
        return self._dfg

    def sky_textures(self, env):
        """The SKY group's samplers (resources.SKY) for a sync.Environment: the sky tables, uploaded
        once per SkyLuts, and the star map."""
        if self._sky_tables is None or self._sky_tables[0] is not env.luts:
            def rgba(table):
                t = np.asarray(table, np.float32)
                return float_texture(np.concatenate([t, np.ones(t.shape[:2] + (1,), np.float32)], -1))
            luts = env.luts
            self._sky_tables = (luts, {"lut_r": rgba(luts.rayleigh), "lut_m": rgba(luts.mie),
                                       "lut_t": rgba(luts.twilight)})
        star = self.image_texture(env.star_image) if env.star_image is not None else self.black()
        return dict(self._sky_tables[1], star_map=star)

    def black(self):
        if self._black is None:
            self._black = float_texture(np.zeros((1, 1, 4)), "RGBA16F")
        return self._black

    def white(self):
        if self._white is None:
            self._white = float_texture(np.ones((1, 1, 4)), "RGBA16F")
        return self._white

    def mesh_batches(self, key, mesh, layout=((), (), None)):
        """{slot: GPUBatch} of a mesh with the vertex data a program's `layout` names: uv0..3 the
        UV maps by name ("" the render-active one), col0..1 the attributes, tan the tangents of one
        UV map (zeros: the shader's cotangent frame), gen the generated coordinates."""
        import gpu
        entry = self.batches.get((key, layout))
        if entry is not None and entry[0] is mesh:
            return entry[1]
        uv_names, attr_names, tangent_uv = layout
        n = len(mesh.positions)
        zeros2 = np.zeros((n, 2), np.float32)
        uvs = [mesh.uvs if not name else mesh.uv_maps.get(name, zeros2) for name in uv_names]
        uvs += [mesh.uvs] * (4 - len(uvs))
        black = np.zeros((n, 4), np.float32)
        cols = [mesh.attributes.get(name) if mesh.attributes.get(name) is not None else black for name in attr_names]
        cols += [black] * (2 - len(cols))
        tan = mesh.tangents.get(tangent_uv) if tangent_uv is not None else None
        tan = tan if tan is not None else black
        gen = mesh.generated if mesh.generated is not None else np.zeros((n, 3), np.float32)
        fmt = gpu.types.GPUVertFormat()
        for name, comps in (("pos", 3), ("nor", 3), ("uv0", 2), ("uv1", 2), ("uv2", 2), ("uv3", 2),
                            ("col0", 4), ("col1", 4), ("tan", 4), ("gen", 3)):
            fmt.attr_add(id=name, comp_type="F32", len=comps, fetch_mode="FLOAT")
        out = {}
        for slot, (first, count) in mesh.ranges.items():
            sl = slice(first, first + count)
            vbo = gpu.types.GPUVertBuf(fmt, count)
            vbo.attr_fill("pos", mesh.positions[sl])
            vbo.attr_fill("nor", mesh.normals[sl])
            for i in range(4):
                vbo.attr_fill(f"uv{i}", np.ascontiguousarray(uvs[i][sl]))
            for i in range(2):
                vbo.attr_fill(f"col{i}", np.ascontiguousarray(cols[i][sl]))
            vbo.attr_fill("tan", np.ascontiguousarray(tan[sl]))
            vbo.attr_fill("gen", np.ascontiguousarray(gen[sl]))
            out[slot] = gpu.types.GPUBatch(type="TRIS", buf=vbo)
        self.batches[(key, layout)] = (mesh, out)
        return out

    def prune(self, keys):
        for k in list(self.batches):
            if k[0] not in keys:
                del self.batches[k]

    def image_texture(self, image):
        import gpu
        tag = (image.name, tuple(image.size), image.filepath, getattr(image, "is_dirty", False))
        entry = self.images.get(image.name)
        if entry is not None and entry[0] == tag:
            return entry[1]
        tex = gpu.texture.from_image(image)
        self.images[image.name] = (tag, tex)
        return tex

    def baked_texture(self, baked):
        """The texture of a node bake (addon/node_bake.BakedImage: its name is its key)."""
        entry = self.images.get(baked.name)
        if entry is not None:
            return entry[1]
        rgba = np.ones(baked.pixels.shape[:2] + (4,), np.float32)
        rgba[..., :3] = baked.pixels
        tex = float_texture(rgba)
        self.images[baked.name] = (None, tex)
        return tex


_DEFAULT = []


def default_material():
    """The material of an empty slot (Blender's default grey), compiled once."""
    if not _DEFAULT:
        from .node_compiler import default_program
        _DEFAULT.append(sync_mod.MaterialData(name="(default)", program=default_program()))
    return _DEFAULT[0]


class Targets:
    """The render targets of one resolution."""

    def __init__(self, width, height):
        import gpu
        self.size = (width, height)
        self.depth = gpu.types.GPUTexture((width, height), format="DEPTH_COMPONENT32F")
        self.gb = [gpu.types.GPUTexture((width, height), format="RGBA16F") for _ in range(3)]
        # float32: the exposed sun and moon disks reach 1e5, above half-float's 65504 (Cycles does not clip)
        self.hdr = gpu.types.GPUTexture((width, height), format="RGBA32F")
        self.history = [gpu.types.GPUTexture((width, height), format="RGBA32F") for _ in range(2)]
        self.gbuffer_fb = gpu.types.GPUFrameBuffer(depth_slot=self.depth, color_slots=tuple(self.gb))
        self.hdr_fb = gpu.types.GPUFrameBuffer(depth_slot=self.depth, color_slots=(self.hdr,))
        self.lit_fb = gpu.types.GPUFrameBuffer(color_slots=(self.hdr,))     # no depth: it is sampled
        self.history_fb = [gpu.types.GPUFrameBuffer(color_slots=(t,)) for t in self.history]
        self.current = 0             # history[current] holds the latest resolved frame
        self.aux = None
        self.hdr2 = None

    def second_hdr(self):
        """(texture, framebuffer) of a second HDR target, for a pass that reads the first."""
        import gpu
        if self.hdr2 is None:
            tex = gpu.types.GPUTexture(self.size, format="RGBA32F")
            self.hdr2 = (tex, gpu.types.GPUFrameBuffer(color_slots=(tex,)))
        return self.hdr2

    def aux_targets(self):
        import gpu
        if self.aux is None:
            w, h = self.size
            tex = [gpu.types.GPUTexture((w, h), format="RGBA32F") for _ in range(3)]
            self.aux = (tex, gpu.types.GPUFrameBuffer(color_slots=tuple(tex)))
        return self.aux


def material_bindings(scene, gpu_scene, mat):
    """(samplers, buffers) of a material: its program's images, lookup table and MaterialData block
    (the alpha threshold and the node values), worked out once per synced scene; every pass and
    instance drawing it gets copies of the same tables."""
    from .resources import pack_material_data, uniform_buffer
    if gpu_scene.bindings_version != scene.version:
        gpu_scene.material_bindings.clear()
        gpu_scene.bindings_version = scene.version
    hit = gpu_scene.material_bindings.get(mat.name)
    if hit is None:
        clip = 0.5 if mat.alpha_clip else -1.0
        block = uniform_buffer(pack_material_data(clip, mat.program.values))
        hit = gpu_scene.material_bindings[mat.name] = (_material_samplers(gpu_scene, mat), {"material_data": block})
    return dict(hit[0]), dict(hit[1])


def _material_samplers(gpu_scene, mat):
    from .node_compiler import IMAGE_SAMPLER_NAMES, LUT_SAMPLER_NAME, BakeSlot
    prog = mat.program
    white = gpu_scene.white()
    samplers = {}
    for i, name in enumerate(IMAGE_SAMPLER_NAMES):
        image = prog.images[i] if i < len(prog.images) else white
        if image is white:
            samplers[name] = white
        elif image is None or isinstance(image, BakeSlot):
            samplers[name] = gpu_scene.black()      # a node to bake that is not baked yet reads as 0
        elif isinstance(image.pixels, np.ndarray):  # a node bake (addon/node_bake.BakedImage)
            samplers[name] = gpu_scene.baked_texture(image)
        else:
            samplers[name] = gpu_scene.image_texture(image)
    samplers[LUT_SAMPLER_NAME] = float_texture(prog.luts.reshape(-1, prog.luts.shape[1], 4)) \
        if prog.luts is not None else white
    return samplers


def model_uniform(inst):
    """u_model of an instance: its object-to-world matrix, whose bottom row (always 0, 0, 0, 1 for an
    object) carries Object Info's (Random, Color rgb) to the material code (push constants are full:
    two matrices are the 128 bytes every backend has). The vertex shaders rebuild w = 1."""
    m = np.array(inst.matrix, np.float64)
    m[3] = inst.object_info
    return m


def program_desc(desc, mat):
    """`desc` (a shader template that includes material_lib.glsl) specialised to a material's
    generated code: its include folder first, its source hash in the name (the shader cache key)."""
    import dataclasses
    prog = mat.program
    return dataclasses.replace(desc, name=f"{desc.name}_{prog.key}", include_dirs=(prog.directory(),) + tuple(desc.include_dirs))


def instance_slots(scene, gpu_scene):
    """(instance, batch, material) for every drawable material slot of every instance (volume-only
    materials, such as the rig's box of air, have no surface to draw), the batches laid out for the
    slot's material."""
    default = default_material()
    for inst in scene.instances:
        mesh = scene.meshes.get(inst.mesh_key)
        if mesh is None:
            continue
        for slot in mesh.ranges:
            name = inst.materials[slot] if slot < len(inst.materials) else None
            mat = scene.materials.get(name, default) if name else default
            if mat.volume_only:
                continue
            batch = gpu_scene.mesh_batches(inst.mesh_key, mesh, mat.program.layout)[slot]
            yield inst, batch, mat


class Winding:
    """The front-face winding per draw: a mirrored instance (negative scale, det < 0) has its
    triangles' winding reversed on screen, so its outside is drawn with clockwise triangles as the
    front faces (gl_FrontFacing, the normal's side and back-face culling stay right). Use as a
    context manager around a block of draws: it leaves the default (counter-clockwise) behind."""

    def __init__(self):
        self.mirrored = False

    def set(self, mirrored):
        if mirrored != self.mirrored:
            import gpu
            gpu.state.front_facing_set(mirrored)
            self.mirrored = mirrored

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.set(False)
        return False


def draw_instances(scene, gpu_scene, desc, view_proj, accept, extra=None):
    """Draw every instance slot whose material `accept(mat)` takes, with the material's shader
    (`desc` specialised to its program), bindings, the instance's matrices and `extra` (a
    frame_graph.Bindings, e.g. the lighting) on top."""
    with Winding() as winding:
        for inst, batch, mat in instance_slots(scene, gpu_scene):
            if not accept(mat):
                continue
            shader = shaders.load_shader(program_desc(desc, mat))
            samplers, buffers = material_bindings(scene, gpu_scene, mat)
            uniforms = {"u_model": model_uniform(inst), "u_view_proj": view_proj}
            if extra is not None:
                uniforms.update(extra.uniforms)
                samplers.update(extra.samplers)
                buffers.update(extra.buffers)
            shaders.bind(shader, samplers, uniforms, buffers=buffers)
            winding.set(inst.mirrored)
            batch.draw(shader)
