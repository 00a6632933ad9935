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

    def mesh_batches(self, key, mesh):
        import gpu
        entry = self.batches.get(key)
        if entry is not None and entry[0] is mesh:
            return entry[1]
        fmt = gpu.types.GPUVertFormat()
        fmt.attr_add(id="pos", comp_type="F32", len=3, fetch_mode="FLOAT")
        fmt.attr_add(id="nor", comp_type="F32", len=3, fetch_mode="FLOAT")
        fmt.attr_add(id="uv", comp_type="F32", len=2, fetch_mode="FLOAT")
        out = {}
        for slot, (first, count) in mesh.ranges.items():
            vbo = gpu.types.GPUVertBuf(fmt, count)
            vbo.attr_fill("pos", mesh.positions[first:first + count])
            vbo.attr_fill("nor", mesh.normals[first:first + count])
            vbo.attr_fill("uv", mesh.uvs[first:first + count])
            out[slot] = gpu.types.GPUBatch(type="TRIS", buf=vbo)
        self.batches[key] = (mesh, out)
        return out

    def prune(self, keys):
        for k in list(self.batches):
            if k not in keys:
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


DEFAULT_MATERIAL = sync_mod.MaterialData(name="(default)")


def material_uniforms(mat):
    from ...core import brdf
    f0 = brdf.dielectric_f0(mat.specular, mat.ior, mat.specular_tint)
    bits = {"base_color": 1, "metallic": 2, "roughness": 4, "normal": 8, "emission": 16, "alpha": 32}
    tex_mask = alpha_mask = premul_mask = 0
    for field, ref in mat.textures.items():
        tex_mask |= bits[field]
        if ref.channel == "Alpha":
            alpha_mask |= bits[field]
        if ref.premultiply:
            premul_mask |= bits[field]
    normal_strength = mat.textures["normal"].strength if "normal" in mat.textures else 1.0
    emission_strength = mat.textures["emission"].strength if "emission" in mat.textures else 1.0
    return {
        "u_base": tuple(mat.base_color) + (mat.alpha,),
        "u_params": (mat.metallic, mat.roughness, mat.transmission, normal_strength),
        "u_f0": tuple(float(x) for x in f0),
        "u_emission": tuple(mat.emission) + (emission_strength,),
        "u_tex_mask": tex_mask, "u_alpha_mask": alpha_mask, "u_premul_mask": premul_mask,
        "u_alpha_clip": 0.5 if mat.alpha_clip else -1.0,
    }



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
    """(samplers, buffers) of a material: its textures and its MaterialData uniform block, worked
    out once per synced scene; every pass and instance drawing it gets copies of the same tables."""
    from .resources import pack_material_data, uniform_buffer
    if gpu_scene.bindings_version != scene.version:
        gpu_scene.material_bindings.clear()
        gpu_scene.bindings_version = scene.version
    hit = gpu_scene.material_bindings.get(mat.name)
    if hit is None:
        block = uniform_buffer(pack_material_data(material_uniforms(mat)))
        hit = gpu_scene.material_bindings[mat.name] = (_material_samplers(gpu_scene, mat), {"material_data": block})
    return dict(hit[0]), dict(hit[1])


def _material_samplers(gpu_scene, mat):
    from .resources import MATERIAL_SAMPLER_NAMES
    white = gpu_scene.white()
    samplers = {}
    fields = ("base_color", "metallic", "roughness", "normal", "emission", "alpha")
    for field, name in zip(fields, MATERIAL_SAMPLER_NAMES):
        ref = mat.textures.get(field)
        samplers[name] = gpu_scene.image_texture(ref.image) if ref is not None else white
    return samplers


def instance_slots(scene, gpu_scene):
    """(instance, batch, material) for every drawable material slot of every instance (volume-only
    materials, such as the rig's box of air, have no surface to draw)."""
    for inst in scene.instances:
        mesh = scene.meshes.get(inst.mesh_key)
        if mesh is None:
            continue
        for slot, batch in gpu_scene.mesh_batches(inst.mesh_key, mesh).items():
            name = inst.materials[slot] if slot < len(inst.materials) else None
            mat = scene.materials.get(name, DEFAULT_MATERIAL) if name else DEFAULT_MATERIAL
            if mat.volume_only:
                continue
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


def draw_instances(scene, gpu_scene, shader, view_proj, accept, extra=None):
    """Draw every instance slot whose material `accept(mat)` takes, with the material's bindings,
    the instance's matrices and `extra` (a frame_graph.Bindings, e.g. the lighting) on top."""
    with Winding() as winding:
        for inst, batch, mat in instance_slots(scene, gpu_scene):
            if not accept(mat):
                continue
            samplers, buffers = material_bindings(scene, gpu_scene, mat)
            uniforms = {"u_model": inst.matrix, "u_view_proj": view_proj}
            if extra is not None:
                uniforms.update(extra.uniforms)
                samplers.update(extra.samplers)
                buffers.update(extra.buffers)
            shaders.bind(shader, samplers, uniforms, buffers=buffers)
            winding.set(inst.mirrored)
            batch.draw(shader)
