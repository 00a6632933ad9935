"""The Firmament pipeline: the talk's deferred renderer as an ordered list of passes.

    shadows   sun: 4 cascades in a 2 x 2 depth atlas; local lights: tiles of a second atlas
    gbuffer   opaque / alpha-clipped materials -> 3 RGBA16F targets + depth (gbuffer_lib.glsl)
    cull      lights -> clusters (screen tiles x 32 log depth slices), on the CPU (core.clusters)
    deferred  G-buffer -> lit HDR radiance (GGX / Schlick-Smith / Schlick + Lambert, brdf_lib.glsl)
    forward   alpha-blended and transmissive materials over the HDR target, same lighting code
    taa       jittered frames + history: exact accumulation while nothing moves, reprojection and
              neighbourhood clipping while the camera moves (core.taa)
    aux       final renders only: Depth / Normal / Diffuse Color passes from the unjittered first frame

Each pass is a RenderPass with a `name` and `run(frame)`; `Pipeline.passes` is a plain list, so a
later feature inserts its pass (`pipeline.insert_after("deferred", FogPass())`) and reads or
writes the FrameState's targets. With `profile=True` every pass is synchronised (a one-texel read)
and timed into `Pipeline.timings` (seconds).

Everything the GPU sees is in scene-linear Rec.709, Cycles' units (addon/engine/sync.py).
"""
import dataclasses
import time

import numpy as np

from . import shaders
from . import sync as sync_mod
from ...core import clusters, csm, ies as ies_mod, taa

IES_THETA = 64
IES_PHI = 32
DEBUG_MAX_LIGHTS = 16
LIGHT_TEXELS = 6
SHADOW_TEXELS = 5
LIGHT_THRESHOLD = 1e-3          # W/m^2: a local light's cull radius is where its irradiance falls below
SHADOW_NEAR = 0.05

DEBUG_VIEWS = {"NONE": 0, "LIGHT_COUNT": 1, "CASCADES": 2}

# --------------------------------------------------------------------------------------------
# Shader descriptions
# --------------------------------------------------------------------------------------------

GEOMETRY_VERTEX_IN = ((0, "VEC3", "pos"), (1, "VEC3", "nor"), (2, "VEC2", "uv"))
GEOMETRY_INTERFACE = (("VEC3", "v_pos"), ("VEC3", "v_nor"), ("VEC2", "v_uv"))
GEOMETRY_PUSH = (("MAT4", "u_model"), ("MAT4", "u_normal_matrix"), ("MAT4", "u_view_proj"))
MATERIAL_SAMPLER_NAMES = ("t_base", "t_metallic", "t_roughness", "t_normal", "t_emission", "t_alpha")
MATERIAL_PUSH = (("VEC4", "u_base"), ("VEC4", "u_params"), ("VEC3", "u_f0"), ("VEC4", "u_emission"),
                 ("INT", "u_tex_mask"), ("INT", "u_alpha_mask"), ("INT", "u_premul_mask"), ("FLOAT", "u_alpha_clip"))
LIGHTING_SAMPLER_NAMES = (("lights", "FLOAT_2D"), ("cluster_grid", "FLOAT_2D"), ("cluster_items", "FLOAT_2D"),
                          ("ies_tables", "FLOAT_2D"), ("sun_atlas", "DEPTH_2D"), ("local_atlas", "DEPTH_2D"),
                          ("shadow_mats", "FLOAT_2D"), ("sky_sh", "FLOAT_2D"), ("dfg_lut", "FLOAT_2D"))
LIGHTING_PUSH = (("VEC4", "u_cluster"), ("VEC4", "u_depth_params"), ("INT", "u_n_suns"), ("INT", "u_sun_shadow"),
                 ("VEC4", "u_splits"), ("VEC4", "u_cascade_texel"))
VIEW_PUSH = (("MAT4", "u_inv_view"), ("VEC3", "u_cam_pos"), ("INT", "u_ortho"))
LIGHTING_DEFINES = (("IES_PHI", IES_PHI), ("DEBUG_MAX_LIGHTS", DEBUG_MAX_LIGHTS))


def _lighting_samplers(first):
    return tuple((first + i, typ, name) for i, (name, typ) in enumerate(LIGHTING_SAMPLER_NAMES))


def _material_samplers(first=0):
    return tuple((first + i, "FLOAT_2D", name) for i, name in enumerate(MATERIAL_SAMPLER_NAMES))


GBUFFER_DESC = shaders.ShaderDesc(
    name="firmament_gbuffer", vertex="geometry_vert.glsl", fragment="gbuffer_frag.glsl",
    vertex_in=GEOMETRY_VERTEX_IN, interface=GEOMETRY_INTERFACE,
    push_constants=GEOMETRY_PUSH + MATERIAL_PUSH, samplers=_material_samplers(),
    fragment_out=((0, "VEC4", "out_gb0"), (1, "VEC4", "out_gb1"), (2, "VEC4", "out_gb2")))

SHADOW_DESC = shaders.ShaderDesc(
    name="firmament_shadow", vertex="shadow_vert.glsl", fragment="shadow_frag.glsl",
    vertex_in=GEOMETRY_VERTEX_IN[:1], push_constants=(("MAT4", "u_model"), ("MAT4", "u_view_proj")))

SHADOW_CLIP_DESC = shaders.ShaderDesc(
    name="firmament_shadow_clip", vertex="geometry_vert.glsl", fragment="shadow_clip_frag.glsl",
    vertex_in=GEOMETRY_VERTEX_IN, interface=GEOMETRY_INTERFACE,
    push_constants=GEOMETRY_PUSH + MATERIAL_PUSH, samplers=_material_samplers())

DEFERRED_DESC = shaders.fullscreen_desc(
    "firmament_deferred", "deferred_frag.glsl",
    samplers=((0, "FLOAT_2D", "gb0_tx"), (1, "FLOAT_2D", "gb1_tx"), (2, "FLOAT_2D", "gb2_tx"),
              (3, "DEPTH_2D", "depth_tx")) + _lighting_samplers(4),
    push_constants=(("MAT4", "u_inv_proj"), ("INT", "u_debug"), ("INT", "u_transparent")) + VIEW_PUSH + LIGHTING_PUSH,
    defines=LIGHTING_DEFINES)

FORWARD_DESC = shaders.ShaderDesc(
    name="firmament_forward", vertex="geometry_vert.glsl", fragment="forward_frag.glsl",
    vertex_in=GEOMETRY_VERTEX_IN, interface=GEOMETRY_INTERFACE,
    push_constants=GEOMETRY_PUSH + MATERIAL_PUSH + (("MAT4", "u_view"),) + VIEW_PUSH + LIGHTING_PUSH,
    samplers=_material_samplers() + _lighting_samplers(len(MATERIAL_SAMPLER_NAMES)),
    fragment_out=((0, "VEC4", "out_color"),), defines=LIGHTING_DEFINES)

TAA_DESC = shaders.fullscreen_desc(
    "firmament_taa", "taa_frag.glsl",
    samplers=((0, "FLOAT_2D", "current_tx"), (1, "FLOAT_2D", "history_tx"), (2, "DEPTH_2D", "depth_tx")),
    push_constants=(("MAT4", "u_reproject"), ("FLOAT", "u_alpha"), ("INT", "u_clip")))

AUX_DESC = shaders.fullscreen_desc(
    "firmament_aux", "aux_frag.glsl",
    samplers=((0, "FLOAT_2D", "gb0_tx"), (1, "FLOAT_2D", "gb1_tx"), (2, "FLOAT_2D", "gb2_tx"),
              (3, "DEPTH_2D", "depth_tx"), (4, "FLOAT_2D", "dfg_lut")),
    push_constants=(("MAT4", "u_inv_proj"), ("MAT4", "u_view"), ("INT", "u_ortho")),
    fragment_out=((0, "VEC4", "out_depth"), (1, "VEC4", "out_normal"), (2, "VEC4", "out_albedo")))

# --------------------------------------------------------------------------------------------
# Small GPU helpers
# --------------------------------------------------------------------------------------------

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


@dataclasses.dataclass
class Settings:
    samples: int = 8                 # TAA samples of a final render
    shadow_resolution: int = 1024    # per sun cascade
    local_shadow_resolution: int = 512   # per local-light tile
    local_shadow_tiles: int = 16
    tile_px: int = clusters.TILE_PX
    slices: int = clusters.SLICES
    debug_view: str = "NONE"
    taa: bool = True
    clustered: bool = True           # False: every light in every cluster (a reference, slow)
    film_transparent: bool = False   # Film > Transparent: the world is not drawn (alpha 0)
    profile: bool = False


# --------------------------------------------------------------------------------------------
# GPU-side scene: batches and textures, kept across frames
# --------------------------------------------------------------------------------------------

class GPUScene:
    """Vertex buffers per (mesh, material slot) and image textures, rebuilt only for what changed."""

    def __init__(self):
        self.batches = {}            # mesh key -> (MeshData identity, {slot: batch})
        self.images = {}             # image name -> (update tag, GPUTexture)
        self._white = None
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


# --------------------------------------------------------------------------------------------
# Frame state
# --------------------------------------------------------------------------------------------

class Targets:
    """The render targets of one resolution."""

    def __init__(self, width, height):
        import gpu
        self.size = (width, height)
        self.depth = gpu.types.GPUTexture((width, height), format="DEPTH_COMPONENT32F")
        self.gb = [gpu.types.GPUTexture((width, height), format="RGBA16F") for _ in range(3)]
        self.hdr = gpu.types.GPUTexture((width, height), format="RGBA16F")
        self.history = [gpu.types.GPUTexture((width, height), format="RGBA32F") for _ in range(2)]
        self.gbuffer_fb = gpu.types.GPUFrameBuffer(depth_slot=self.depth, color_slots=tuple(self.gb))
        self.hdr_fb = gpu.types.GPUFrameBuffer(depth_slot=self.depth, color_slots=(self.hdr,))
        self.lit_fb = gpu.types.GPUFrameBuffer(color_slots=(self.hdr,))     # no depth: it is sampled
        self.history_fb = [gpu.types.GPUFrameBuffer(color_slots=(t,)) for t in self.history]
        self.current = 0             # history[current] holds the latest resolved frame
        self.aux = None

    def aux_targets(self):
        import gpu
        if self.aux is None:
            w, h = self.size
            tex = [gpu.types.GPUTexture((w, h), format="RGBA32F") for _ in range(3)]
            self.aux = (tex, gpu.types.GPUFrameBuffer(color_slots=tuple(tex)))
        return self.aux


@dataclasses.dataclass
class FrameState:
    scene: sync_mod.SceneData
    targets: Targets
    gpu_scene: GPUScene
    settings: Settings
    view: np.ndarray
    proj: np.ndarray                 # unjittered
    proj_jittered: np.ndarray
    alpha: float                     # TAA blend weight of this frame
    clip: bool                       # neighbourhood clipping (moving camera)
    reproject: np.ndarray            # current clip (unjittered) -> previous clip
    lighting: dict = None            # sampler name -> texture, for shade_surface
    lighting_uniforms: dict = None
    with_aux: bool = False


def normal_matrix(m):
    n = np.eye(4)
    n[:3, :3] = np.linalg.inv(m[:3, :3]).T
    return n


# --------------------------------------------------------------------------------------------
# Passes
# --------------------------------------------------------------------------------------------

class RenderPass:
    name = "pass"

    def run(self, frame):
        raise NotImplementedError

    def sync_target(self, frame):
        """The framebuffer whose one-texel read waits for this pass (profiling)."""
        return frame.targets.hdr_fb


def _material_bindings(frame, mat):
    """(samplers, push constants) of a material, worked out once per synced scene: every pass and
    instance drawing it gets copies of the same two tables."""
    gs = frame.gpu_scene
    if gs.bindings_version != frame.scene.version:
        gs.material_bindings.clear()
        gs.bindings_version = frame.scene.version
    hit = gs.material_bindings.get(mat.name)
    if hit is None:
        hit = gs.material_bindings[mat.name] = (_material_samplers_for(frame, mat), material_uniforms(mat))
    return dict(hit[0]), dict(hit[1])


def _material_samplers_for(frame, mat):
    white = frame.gpu_scene.white()
    samplers = {}
    fields = ("base_color", "metallic", "roughness", "normal", "emission", "alpha")
    for field, name in zip(fields, MATERIAL_SAMPLER_NAMES):
        ref = mat.textures.get(field)
        samplers[name] = frame.gpu_scene.image_texture(ref.image) if ref is not None else white
    return samplers


class ShadowPass(RenderPass):
    """Sun cascades (redrawn when the camera moves) and local-light tiles (when the scene changes)."""
    name = "shadows"

    def __init__(self):
        self.sun_atlas = self.local_atlas = None
        self.local_key = self.sun_key = None
        self.mats = None
        self.rows = None            # SHADOW_TEXELS texels per tile: rows 0..3 cascades, then local tiles

    def sync_target(self, frame):
        return self.sun_fb

    def _atlases(self, settings):
        import gpu
        sun_size = settings.shadow_resolution * 2
        side = int(np.ceil(np.sqrt(settings.local_shadow_tiles)))
        local_size = settings.local_shadow_resolution * side
        if self.sun_atlas is None or self.sun_atlas.width != sun_size or self.local_atlas.width != local_size:
            self.local_key = self.sun_key = None
            self.sun_atlas = gpu.types.GPUTexture((sun_size, sun_size), format="DEPTH_COMPONENT32F")
            self.local_atlas = gpu.types.GPUTexture((local_size, local_size), format="DEPTH_COMPONENT32F")
            self.sun_fb = gpu.types.GPUFrameBuffer(depth_slot=self.sun_atlas)
            self.local_fb = gpu.types.GPUFrameBuffer(depth_slot=self.local_atlas)
        return side

    def run(self, frame):
        """The local tiles when the scene changed, the sun's cascades when the camera moved too."""
        import gpu
        settings = frame.settings
        side = self._atlases(settings)
        redo_local = frame.scene_key != self.local_key or self.rows is None
        redo_sun = frame.view_key != self.sun_key
        if not (redo_local or redo_sun):
            return
        if self.rows is None or len(self.rows) != 4 + settings.local_shadow_tiles:
            self.rows = np.zeros((4 + settings.local_shadow_tiles, SHADOW_TEXELS, 4), np.float32)
        shader = shaders.load_shader(SHADOW_DESC)
        gpu.state.depth_test_set("LESS_EQUAL")
        gpu.state.depth_mask_set(True)
        gpu.state.face_culling_set("NONE")
        if redo_sun:
            res = settings.shadow_resolution
            with self.sun_fb.bind():
                self.sun_fb.clear(depth=1.0)
                for c, (vp, rect) in enumerate(frame.cascade_plan.cascades):
                    self.rows[c, :4] = vp.T
                    self.rows[c, 4] = rect
                    self.sun_fb.viewport_set(int(rect[0] * 2 * res), int(rect[1] * 2 * res), res, res)
                    self._draw_casters(frame, shader, vp)
        if redo_local:
            tres = settings.local_shadow_resolution
            with self.local_fb.bind():
                self.local_fb.clear(depth=1.0)
                for tile, (vp, _light) in enumerate(frame.scene_plan.local_tiles):
                    x, y = tile % side, tile // side
                    self.rows[4 + tile, :4] = vp.T
                    self.rows[4 + tile, 4] = (x / side, y / side, 1.0 / side, 1.0 / side)
                    self.local_fb.viewport_set(x * tres, y * tres, tres, tres)
                    self._draw_casters(frame, shader, vp)
        gpu.state.depth_test_set("NONE")
        gpu.state.depth_mask_set(False)
        self.mats = float_texture(self.rows)
        self.local_key, self.sun_key = frame.scene_key, frame.view_key

    @staticmethod
    def _draw_casters(frame, shader, view_proj):
        """Every shadow-casting batch; alpha-clipped materials through the clip shader."""
        scene = frame.scene
        clip_shader = None
        for inst in scene.instances:
            if not inst.cast_shadows:
                continue
            mesh = scene.meshes.get(inst.mesh_key)
            if mesh is None:
                continue
            for slot, batch in frame.gpu_scene.mesh_batches(inst.mesh_key, mesh).items():
                name = inst.materials[slot] if slot < len(inst.materials) else None
                mat = scene.materials.get(name, DEFAULT_MATERIAL) if name else DEFAULT_MATERIAL
                if mat.blended and mat.alpha < 0.5:
                    continue
                if mat.alpha_clip:
                    clip_shader = clip_shader or shaders.load_shader(SHADOW_CLIP_DESC)
                    samplers, uniforms = _material_bindings(frame, mat)
                    uniforms.update(u_model=inst.matrix, u_normal_matrix=normal_matrix(inst.matrix),
                                    u_view_proj=view_proj)
                    shaders.bind(clip_shader, samplers, uniforms)
                    batch.draw(clip_shader)
                    continue
                shaders.bind(shader, None, {"u_model": inst.matrix, "u_view_proj": view_proj})
                batch.draw(shader)


class GBufferPass(RenderPass):
    name = "gbuffer"

    def sync_target(self, frame):
        return frame.targets.gbuffer_fb

    def run(self, frame):
        import gpu
        t = frame.targets
        shader = shaders.load_shader(GBUFFER_DESC)
        view_proj = frame.proj_jittered @ frame.view
        with t.gbuffer_fb.bind():
            t.gbuffer_fb.clear(color=(0.0, 0.0, 0.0, 0.0), depth=1.0)
            gpu.state.depth_test_set("LESS_EQUAL")
            gpu.state.depth_mask_set(True)
            for cull in (False, True):
                gpu.state.face_culling_set("BACK" if cull else "NONE")

                def uniforms_of(mat, cull=cull):
                    if mat.backface_culling != cull:
                        return None, None
                    return _material_bindings(frame, mat)
                _draw_instances_filtered(frame, shader, uniforms_of, False, view_proj)
            gpu.state.face_culling_set("NONE")
            gpu.state.depth_test_set("NONE")
            gpu.state.depth_mask_set(False)


def _draw_instances_filtered(frame, shader, uniforms_of, want_forward, view_proj):
    scene = frame.scene
    for inst in scene.instances:
        mesh = scene.meshes.get(inst.mesh_key)
        if mesh is None:
            continue
        batches = frame.gpu_scene.mesh_batches(inst.mesh_key, mesh)
        for slot, batch in batches.items():
            name = inst.materials[slot] if slot < len(inst.materials) else None
            mat = scene.materials.get(name, DEFAULT_MATERIAL) if name else DEFAULT_MATERIAL
            if mat.forward != want_forward:
                continue
            samplers, uniforms = uniforms_of(mat)
            if uniforms is None:
                continue
            uniforms.update(u_model=inst.matrix, u_normal_matrix=normal_matrix(inst.matrix), u_view_proj=view_proj)
            if want_forward:
                uniforms.update(frame.forward_uniforms)
                samplers.update(frame.lighting)
            shaders.bind(shader, samplers, uniforms)
            batch.draw(shader)


class LightCullPass(RenderPass):
    """Clustered light culling on the CPU (core.clusters) and the light / shadow textures."""
    name = "cull"

    def sync_target(self, frame):
        return None

    def __init__(self):
        self.scene_key = self.cluster_key = None
        self.scene_textures = self.cluster_textures = None
        self.cluster_uniforms = None
        self.grid = self.counts = None

    def run(self, frame):
        plan = frame.scene_plan
        if frame.scene_key != self.scene_key:          # lights, IES tables, the world: the scene only
            self.scene_key = frame.scene_key
            sky = np.asarray(frame.scene.sky_sh, np.float32)[None]
            self.scene_textures = {
                "lights": float_texture(plan.light_rows), "ies_tables": float_texture(plan.ies_rows, "R32F"),
                "sky_sh": float_texture(np.concatenate([sky, np.ones((1, 9, 1), np.float32)], -1)),
                "dfg_lut": frame.gpu_scene.dfg_lut()}
        key = (frame.view_key, frame.targets.size, frame.settings.clustered, frame.settings.tile_px)
        if key != self.cluster_key:                    # the clusters: the camera too
            self.cluster_key = key
            self._build_clusters(frame)
        shadow = frame.pipeline.shadow_pass
        cascades = frame.cascade_plan
        frame.lighting = dict(self.scene_textures, **self.cluster_textures, sun_atlas=shadow.sun_atlas,
                              local_atlas=shadow.local_atlas, shadow_mats=shadow.mats)
        frame.lighting_uniforms = dict(self.cluster_uniforms, u_n_suns=len(plan.suns),
                                       u_sun_shadow=int(plan.sun_shadow), u_splits=cascades.split_far,
                                       u_cascade_texel=cascades.cascade_texel)
        frame.cluster_grid, frame.cluster_counts = self.grid, self.counts

    def _build_clusters(self, frame):
        plan = frame.scene_plan
        cam = frame.scene.camera
        w, h = frame.targets.size
        near, far, offset = cluster_depth_range(cam)
        grid = clusters.make_grid(w, h, near, far, tile_px=frame.settings.tile_px, slices=frame.settings.slices)
        local = plan.local_lights
        if local:
            pos = np.array([l.position for l in local])
            view_pos = (frame.view[:3, :3] @ pos.T).T + frame.view[:3, 3]
            view_pos[:, 2] -= offset          # cluster depth = view depth + offset
            # without clustering every cluster lists every light (the reference the tests compare with)
            radii = np.array(plan.radii) if frame.settings.clustered else np.full(len(local), np.inf)
            offsets, counts, indices = clusters.cull_lights(grid, _offset_proj(frame.proj, offset), view_pos, radii)
            indices = indices + len(plan.suns)
        else:
            n = grid.tiles_x * grid.tiles_y * grid.slices
            offsets = counts = np.zeros(n, np.int32)
            indices = np.zeros(0, np.int32)
        grid_tex, items = clusters.pack_clusters(offsets, counts, indices)
        tiles = grid.tiles_x * grid.tiles_y
        g = np.zeros((grid.slices, tiles, 4), np.float32)
        g[..., :2] = grid_tex.reshape(grid.slices, tiles, 2)
        items = np.asarray(items, np.float32).reshape(-1, clusters.INDEX_ROW)
        self.cluster_textures = {"cluster_grid": float_texture(g), "cluster_items": float_texture(items, "R32F")}
        self.cluster_uniforms = {"u_cluster": (grid.tile_px, grid.tiles_x, grid.tiles_y, grid.slices),
                                 "u_depth_params": (near, far, float(np.log(far / near)), offset)}
        self.grid, self.counts = grid, counts


def cluster_depth_range(cam):
    """(near, far, offset): clusters slice view depth + offset in [near, far] logarithmically
    (an orthographic view may start at or behind the camera: it is shifted to start at 1 mm)."""
    near, far = float(cam.near), float(cam.far)
    offset = 0.0
    if near < 1e-3:
        offset = 1e-3 - near
    return near + offset, max(far + offset, near + offset + 1e-3), offset


def _offset_proj(proj, offset):
    """The projection of a view shifted back by `offset` along -Z (cluster space -> clip)."""
    t = np.eye(4)
    t[2, 3] = offset
    return proj @ t


class DeferredPass(RenderPass):
    name = "deferred"

    def run(self, frame):
        t = frame.targets
        shader = shaders.load_shader(DEFERRED_DESC)
        inv_view = np.linalg.inv(frame.view)
        samplers = dict(frame.lighting, gb0_tx=t.gb[0], gb1_tx=t.gb[1], gb2_tx=t.gb[2], depth_tx=t.depth)
        uniforms = dict(frame.lighting_uniforms, u_inv_proj=np.linalg.inv(frame.proj_jittered),
                        u_debug=DEBUG_VIEWS.get(frame.settings.debug_view, 0), u_inv_view=inv_view,
                        u_transparent=int(frame.settings.film_transparent),
                        u_cam_pos=tuple(inv_view[:3, 3]), u_ortho=int(frame.scene.camera.ortho))
        with t.lit_fb.bind():
            shaders.draw_fullscreen(shader, samplers, uniforms)


class ForwardPass(RenderPass):
    name = "forward"

    def run(self, frame):
        import gpu
        if not any(m.forward for m in frame.scene.materials.values()):
            return
        t = frame.targets
        shader = shaders.load_shader(FORWARD_DESC)
        inv_view = np.linalg.inv(frame.view)
        frame.forward_uniforms = dict(frame.lighting_uniforms, u_view=frame.view, u_inv_view=inv_view,
                                      u_cam_pos=tuple(inv_view[:3, 3]), u_ortho=int(frame.scene.camera.ortho))
        view_proj = frame.proj_jittered @ frame.view
        with t.hdr_fb.bind():
            gpu.state.depth_test_set("LESS_EQUAL")
            gpu.state.depth_mask_set(False)
            gpu.state.blend_set("ALPHA_PREMULT")

            def uniforms_of(mat):
                return _material_bindings(frame, mat)
            _draw_instances_filtered(frame, shader, uniforms_of, True, view_proj)
            gpu.state.blend_set("NONE")
            gpu.state.depth_test_set("NONE")


class TAAPass(RenderPass):
    name = "taa"

    def sync_target(self, frame):
        return frame.targets.history_fb[frame.targets.current]

    def run(self, frame):
        t = frame.targets
        shader = shaders.load_shader(TAA_DESC)
        src = t.history[t.current]
        dst = 1 - t.current
        with t.history_fb[dst].bind():
            shaders.draw_fullscreen(shader, {"current_tx": t.hdr, "history_tx": src, "depth_tx": t.depth},
                                    {"u_reproject": frame.reproject, "u_alpha": frame.alpha,
                                     "u_clip": int(frame.clip)})
        t.current = dst


class AuxPass(RenderPass):
    """Depth (view-axis distance, 1e10 for the sky like Cycles), world Normal and Diffuse Color
    (the diffuse lobe's weight, aux_frag.glsl) for the render result; only on a final render's
    first (unjittered) frame."""
    name = "aux"

    def sync_target(self, frame):
        return frame.targets.aux_targets()[1] if frame.with_aux else None

    def run(self, frame):
        if not frame.with_aux:
            return
        t = frame.targets
        _tex, fb = t.aux_targets()
        shader = shaders.load_shader(AUX_DESC)
        with fb.bind():
            shaders.draw_fullscreen(shader, {"gb0_tx": t.gb[0], "gb1_tx": t.gb[1], "gb2_tx": t.gb[2],
                                             "depth_tx": t.depth, "dfg_lut": frame.gpu_scene.dfg_lut()},
                                    {"u_inv_proj": np.linalg.inv(frame.proj_jittered), "u_view": frame.view,
                                     "u_ortho": int(frame.scene.camera.ortho)})


# --------------------------------------------------------------------------------------------
# Plans (CPU): lights as rows and shadow tiles once per scene state, cascades per camera state
# --------------------------------------------------------------------------------------------

@dataclasses.dataclass
class ScenePlan:
    """What depends on the scene only (rebuilt when it is re-synced)."""
    suns: list
    local_lights: list
    radii: list
    light_rows: np.ndarray
    ies_rows: np.ndarray
    sun_shadow: bool
    local_tiles: list       # [(view_proj, light)]


@dataclasses.dataclass
class CascadePlan:
    """What depends on the camera too: the shadowed sun's cascades."""
    cascades: list = dataclasses.field(default_factory=list)     # [(view_proj, rect)]
    split_far: tuple = (0.0, 0.0, 0.0, 0.0)
    cascade_texel: tuple = (0.0, 0.0, 0.0, 0.0)


def _look_at(eye, forward, up):
    f = forward / np.linalg.norm(forward)
    u = up - f * np.dot(up, f)
    if np.linalg.norm(u) < 1e-6:
        u = np.array([1.0, 0.0, 0.0]) if abs(f[0]) < 0.9 else np.array([0.0, 1.0, 0.0])
        u = u - f * np.dot(u, f)
    u /= np.linalg.norm(u)
    r = np.cross(f, u)
    m = np.eye(4)
    m[0, :3], m[1, :3], m[2, :3] = r, u, -f
    m[:3, 3] = -m[:3, :3] @ eye
    return m


def _perspective(fov, near, far):
    f = 1.0 / np.tan(fov * 0.5)
    p = np.zeros((4, 4))
    p[0, 0] = p[1, 1] = f
    p[2, 2] = (far + near) / (near - far)
    p[2, 3] = 2.0 * far * near / (near - far)
    p[3, 2] = -1.0
    return p


# cube faces +X -X +Y -Y +Z -Z: (forward, up), the OpenGL cube-map convention
CUBE_FACES = (((1, 0, 0), (0, -1, 0)), ((-1, 0, 0), (0, -1, 0)), ((0, 1, 0), (0, 0, 1)),
              ((0, -1, 0), (0, 0, -1)), ((0, 0, 1), (0, -1, 0)), ((0, 0, -1), (0, -1, 0)))


def light_cull_radius(light):
    if light.cutoff > 0.0:
        return light.cutoff
    return float(clusters.light_radius(float(np.max(light.color)), LIGHT_THRESHOLD))


def light_row(light, cull_radius, ies_row=-1):
    """The LIGHT_TEXELS x 4 floats of one light (layout: shaders_glsl/lights_lib.glsl)."""
    row = np.zeros((LIGHT_TEXELS, 4), np.float32)
    row[0] = (*light.position, light.kind)
    row[1] = (*light.color, cull_radius)
    row[2] = (*light.direction, light.spot_cos_half)
    row[3] = (light.spot_smooth, ies_row, -1, 0.0)
    m = light.matrix if light.matrix is not None else np.eye(4)
    soft = light.radius ** 2 if (light.soft_falloff and light.kind in (sync_mod.KIND_POINT, sync_mod.KIND_SPOT)) else 0.0
    row[4] = (*m[:3, 0], soft)
    row[5] = (*m[:3, 1], 0.0)
    return row


def plan_scene(scene, settings):
    """Lights as texture rows (suns first, brightest first), IES tables, local shadow tiles."""
    suns = sorted([l for l in scene.lights if l.kind == sync_mod.KIND_SUN], key=lambda l: -float(np.max(l.color)))
    local = [l for l in scene.lights if l.kind != sync_mod.KIND_SUN and np.max(l.color) > 0.0]
    radii = [light_cull_radius(l) for l in local]
    lights = suns + local
    rows = np.zeros((max(len(lights), 1), LIGHT_TEXELS, 4), np.float32)
    profiles = []
    ies_index = {}
    for i, l in enumerate(lights):
        ies_row = -1
        if l.ies is not None:
            if id(l.ies) not in ies_index:
                ies_index[id(l.ies)] = len(profiles) * IES_PHI
                profiles.append(ies_mod.to_table(l.ies, n_theta=IES_THETA, n_phi=IES_PHI))
            ies_row = ies_index[id(l.ies)]
        cull = radii[i - len(suns)] if l.kind != sync_mod.KIND_SUN else 1e30
        rows[i] = light_row(l, cull, ies_row)
    ies_rows = np.concatenate(profiles, axis=0) if profiles else np.ones((1, IES_THETA), np.float32)

    sun_shadow = bool(suns) and suns[0].cast_shadows
    tiles = []
    budget = settings.local_shadow_tiles
    order = sorted(range(len(local)), key=lambda i: -float(np.max(local[i].color)))
    for i in order:
        l = local[i]
        if not l.cast_shadows:
            continue
        far = max(radii[i], SHADOW_NEAR * 10)
        eye = np.asarray(l.position)
        if l.kind == sync_mod.KIND_SPOT:
            if len(tiles) + 1 > budget:
                continue
            half = np.arccos(np.clip(l.spot_cos_half, -1.0, 1.0))
            fov = min(2.0 * half * 1.05 + 0.02, np.radians(170.0))
            up = l.matrix[:3, 1] if l.matrix is not None else np.array([0.0, 0.0, 1.0])
            vp = _perspective(fov, SHADOW_NEAR, far) @ _look_at(eye, np.asarray(l.direction), up)
            rows[len(suns) + i, 3, 2] = 4 + len(tiles)
            rows[len(suns) + i, 3, 3] = 1.5 * 2.0 * np.tan(fov / 2) / settings.local_shadow_resolution
            tiles.append((vp, l))
        else:
            if len(tiles) + 6 > budget:
                continue
            rows[len(suns) + i, 3, 2] = 4 + len(tiles)
            rows[len(suns) + i, 3, 3] = 1.5 * 2.0 / settings.local_shadow_resolution
            for fwd, up in CUBE_FACES:
                vp = _perspective(np.pi / 2, SHADOW_NEAR, far) @ _look_at(eye, np.array(fwd, float), np.array(up, float))
                tiles.append((vp, l))
    return ScenePlan(suns=suns, local_lights=local, radii=radii, light_rows=rows, ies_rows=ies_rows,
                     sun_shadow=sun_shadow, local_tiles=tiles)


def plan_cascades(plan, camera, view, proj, settings):
    """The 4 cascades of the first shadow-casting sun for this camera (core.csm)."""
    if not plan.sun_shadow:
        return CascadePlan()
    far = min(camera.far, 200.0)
    splits = csm.cascade_splits(max(camera.near, 1e-3), far, 4)
    to_sun = -np.asarray(plan.suns[0].direction)
    mats, texel_sizes = csm.cascade_matrices(view, proj, to_sun, splits, resolution=settings.shadow_resolution)
    cascades = [(lp @ lv, ((c % 2) * 0.5, (c // 2) * 0.5, 0.5, 0.5)) for c, (lv, lp) in enumerate(mats)]
    return CascadePlan(cascades=cascades, split_far=tuple(float(x) for x in splits[1:5]),
                       cascade_texel=tuple(float(x) for x in texel_sizes))


# --------------------------------------------------------------------------------------------
# The pipeline
# --------------------------------------------------------------------------------------------

class Pipeline:
    """Runs the passes for one frame; keeps targets, the GPU scene and the TAA history."""

    def __init__(self, settings=None):
        self.settings = settings or Settings()
        self.shadow_pass = ShadowPass()
        self.passes = [self.shadow_pass, GBufferPass(), AuxPass(), LightCullPass(), DeferredPass(), ForwardPass(),
                       TAAPass()]
        self.gpu_scene = GPUScene()
        self.targets = None
        self.timings = {}
        self.samples = 0             # frames accumulated in the history
        self._plan_key = self._cascade_key = None
        self._plan = self._cascade_plan = None
        self._prev_view_proj = None
        self._jitter = None

    def insert_after(self, name, render_pass):
        i = [p.name for p in self.passes].index(name)
        self.passes.insert(i + 1, render_pass)

    def reset_accumulation(self):
        self.samples = 0

    def output(self):
        return self.targets.history[self.targets.current]

    def render_frame(self, scene, width, height, with_aux=False):
        """Draw one frame of `scene` (SceneData with a camera) and fold it into the history.

        Returns the texture holding the resolved frame (RGBA32F, scene-linear)."""
        if self.targets is None or self.targets.size != (width, height):
            self.targets = Targets(width, height)
            self.samples = 0
        cam = scene.camera
        view, proj = cam.view, cam.proj
        view_proj = proj @ view
        moved = self._prev_view_proj is None or not np.allclose(view_proj, self._prev_view_proj, atol=1e-9)
        if moved and self._prev_view_proj is not None and self.samples > 0:
            reproject = self._prev_view_proj @ np.linalg.inv(view_proj)
            self.samples = min(self.samples, 1)
            clip = True
        else:
            reproject = np.eye(4)
            clip = False
        n = self.samples
        if self._jitter is None or len(self._jitter) < 64:
            self._jitter = taa.jitter_sequence(64, width, height)
        jitter = (0.0, 0.0) if (n == 0 or not self.settings.taa) else tuple(self._jitter[n % len(self._jitter)])
        proj_j = taa.jittered_projection(proj, jitter, width, height)
        alpha = 1.0 if n == 0 else (taa.accumulation_alpha(n) if not clip else 0.1)
        if not self.settings.taa:
            alpha, clip = 1.0, False
        frame = FrameState(scene=scene, targets=self.targets, gpu_scene=self.gpu_scene, settings=self.settings,
                           view=view, proj=proj, proj_jittered=proj_j, alpha=alpha, clip=clip,
                           reproject=reproject, with_aux=with_aux)
        frame.pipeline = self
        # scene-only work is redone when the scene is re-synced; camera work when the camera moves
        s = self.settings
        plan_key = (scene.version, s.local_shadow_resolution, s.local_shadow_tiles)
        if plan_key != self._plan_key:
            self._plan = plan_scene(scene, s)
            self._plan_key = plan_key
        cascade_key = (plan_key, s.shadow_resolution, view.tobytes(), proj.tobytes())
        if cascade_key != self._cascade_key:
            self._cascade_plan = plan_cascades(self._plan, cam, view, proj, s)
            self._cascade_key = cascade_key
        frame.scene_plan, frame.cascade_plan = self._plan, self._cascade_plan
        frame.scene_key, frame.view_key = plan_key, cascade_key
        self.timings = {}
        for p in self.passes:
            t0 = time.perf_counter()
            p.run(frame)
            if self.settings.profile:
                fb = p.sync_target(frame)
                if fb is not None:
                    sync_point(fb)
                self.timings[p.name] = time.perf_counter() - t0
        self.samples = n + 1
        self._prev_view_proj = view_proj
        self.frame = frame
        return self.output()

    def read_output(self):
        """The resolved frame as (H, W, 4) float32 numpy, bottom row first."""
        fb = self.targets.history_fb[self.targets.current]
        w, h = self.targets.size
        with fb.bind():
            buf = fb.read_color(0, 0, w, h, 4, 0, "FLOAT")
        return np.frombuffer(buf, np.float32).reshape(h, w, 4).copy()

    def read_aux(self):
        """(depth (H, W), normal (H, W, 3), albedo (H, W, 3)) of the last frame rendered with_aux."""
        tex, fb = self.targets.aux_targets()
        w, h = self.targets.size
        out = []
        with fb.bind():
            for slot in range(3):
                buf = fb.read_color(0, 0, w, h, 4, slot, "FLOAT")
                out.append(np.frombuffer(buf, np.float32).reshape(h, w, 4).copy())
        return out[0][..., 0], out[1][..., :3], out[2][..., :3]
