"""shadows: the sun's 4 cascades in a 2 x 2 depth atlas (redrawn when the camera moves) and the
local lights' tiles in a second atlas (when the scene changes); writes `shadow_maps`: the two
atlases and the tiles' matrices and rectangles (core.shadow_plan's layout) in `shadow_buf`."""
import numpy as np

from .. import shaders
from ..frame_graph import Bindings, RenderPass
from ..gpu_scene import Winding, instance_slots, material_bindings, model_uniform, program_desc
from ..resources import GEOMETRY, MATERIAL, compose, storage_buffer
from ....core.shadow_plan import SHADOW_TEXELS

SHADOW_DESC = shaders.ShaderDesc(
    name="firmament_shadow", vertex="shadow_vert.glsl", fragment="shadow_frag.glsl",
    vertex_in=GEOMETRY.vertex_in[:1], push_constants=(("MAT4", "u_model"), ("MAT4", "u_view_proj")))

SHADOW_CLIP_DESC = compose("firmament_shadow_clip", "geometry_vert.glsl", "shadow_clip_frag.glsl",
                           (GEOMETRY, MATERIAL), fragment_out=())


class ShadowPass(RenderPass):
    name = "shadows"
    reads = ("scene", "settings", "gpu_scene", "scene_plan", "cascade_plan")
    writes = ("shadow_maps",)

    def __init__(self):
        self.sun_atlas = self.local_atlas = None
        self.local_key = self.sun_key = None
        self.mats = None            # GPUStorageBuf of the rows
        self.rows = None            # SHADOW_TEXELS texels per tile: rows 0..3 cascades, then local tiles
        self.sun_fb = self.local_fb = None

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
        self._render(frame)
        frame.write("shadow_maps", Bindings(samplers={"sun_atlas": self.sun_atlas, "local_atlas": self.local_atlas},
                                            buffers={"shadow_buf": self.mats}))

    def _render(self, frame):
        import gpu
        settings = frame.read("settings")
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
                for c, (vp, rect) in enumerate(frame.read("cascade_plan").cascades):
                    self.rows[c, :4] = vp.T
                    self.rows[c, 4] = rect
                    self.sun_fb.viewport_set(int(rect[0] * 2 * res), int(rect[1] * 2 * res), res, res)
                    self._draw_casters(frame, shader, vp)
        if redo_local:
            tres = settings.local_shadow_resolution
            with self.local_fb.bind():
                self.local_fb.clear(depth=1.0)
                for tile, (vp, _light) in enumerate(frame.read("scene_plan").local_tiles):
                    x, y = tile % side, tile // side
                    self.rows[4 + tile, :4] = vp.T
                    self.rows[4 + tile, 4] = (x / side, y / side, 1.0 / side, 1.0 / side)
                    self.local_fb.viewport_set(x * tres, y * tres, tres, tres)
                    self._draw_casters(frame, shader, vp)
        gpu.state.depth_test_set("NONE")
        gpu.state.depth_mask_set(False)
        self.mats = storage_buffer(self.rows)
        self.local_key, self.sun_key = frame.scene_key, frame.view_key

    @staticmethod
    def _draw_casters(frame, shader, view_proj):
        """Every shadow-casting batch; alpha-clipped materials through the clip shader."""
        scene, gpu_scene = frame.read("scene"), frame.read("gpu_scene")
        with Winding() as winding:
            for inst, batch, mat in instance_slots(scene, gpu_scene):
                if not inst.cast_shadows:
                    continue
                winding.set(inst.mirrored)
                if mat.alpha_clip or (mat.blended and mat.uses_alpha):
                    # the material's opacity cuts the caster at 0.5 (a leaf card, a glTF MASK or BLEND)
                    clip_shader = shaders.load_shader(program_desc(SHADOW_CLIP_DESC, mat))
                    samplers, buffers = material_bindings(scene, gpu_scene, mat)
                    shaders.bind(clip_shader, samplers, {"u_model": model_uniform(inst), "u_view_proj": view_proj},
                                 buffers=buffers)
                    batch.draw(clip_shader)
                    continue
                shaders.bind(shader, None, {"u_model": model_uniform(inst), "u_view_proj": view_proj})
                batch.draw(shader)
