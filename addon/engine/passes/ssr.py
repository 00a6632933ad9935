"""ssr: screen-space reflections (the talk's "Specular Reflection": classic ray march,
roughness-based bilateral blur; shaders_glsl/ssr_lib.glsl, numpy twin core/ssr.py).

Runs before the deferred pass and reflects the PREVIOUS frame's resolved colour (the TAA history,
reprojected with the previous view-projection), so what a floor reflects is lit, shadowed, fogged
and itself reflecting, at the cost of a frame's lag in the viewport. A final render has no previous
frame: `Pipeline.render_image` draws one priming frame first (not accumulated). Two draws:
`ssr_trace_frag` (one ray per pixel and frame, a GGX visible-normal sample on rough surfaces, so
the TAA's running mean integrates the lobe over the frames: the temporal accumulation) and
`ssr_resolve_frag` (the bilateral filter sized by the lobe's footprint). Writes `ssr`: the
sampler `ssr_tx` (rgb radiance, a its weight) that the deferred shader mixes over the world's
reflection (shading_lib's SSR hook); zeros when Settings.ssr is off, for surfaces rougher than
core.ssr.ROUGH_FADE[1], and where the ray leaves the screen (the world's reflection then)."""
import numpy as np

from .. import shaders
from ..frame_graph import Bindings, RenderPass
from ..resources import BLOCKS, FRAME, ResourceGroup, compose, frame_block, uniform_buffer
from .aux import GBUFFER_INPUT

SSR = ResourceGroup("ssr", uniform_bufs=(("SsrData", "ssr_data"),), typedef=BLOCKS)
SSR_TRACE_DESC = compose(
    "firmament_ssr_trace", None, "ssr_trace_frag.glsl",
    (GBUFFER_INPUT, ResourceGroup("ssr_history", samplers=(("FLOAT_2D", "history_tx"),)), FRAME, SSR),
    fragment_out=((0, "VEC4", "out_color"), (1, "VEC4", "out_hit")))
SSR_RESOLVE_DESC = compose(
    "firmament_ssr_resolve", None, "ssr_resolve_frag.glsl",
    (ResourceGroup("ssr_resolve", samplers=(("FLOAT_2D", "trace_tx"), ("FLOAT_2D", "hit_tx"), ("FLOAT_2D", "gb1_tx"),
                                            ("DEPTH_2D", "depth_tx"))), FRAME, SSR))
# what the deferred shader reads (deferred_frag.glsl's SHADING_SSR)
SSR_INPUT = ResourceGroup("ssr_input", samplers=(("FLOAT_2D", "ssr_tx"),))

MAX_DISTANCE = 50.0      # metres a ray is marched at most (then clipped to the near/far planes, the screen)
THICKNESS = 0.02         # the depth buffer's assumed thickness, x the surface's view distance (+ the step's)
SSR_DATA_FLOATS = 2 * 16 + 4 + 4


def pack_ssr_data(proj, prev_from_view, pixels_per_metre, frame_index, history_valid, ortho,
                  max_distance=MAX_DISTANCE, thickness=THICKNESS):
    """The SsrData block (engine_blocks_lib.glsl) as float32 words (matrices column by column)."""
    out = np.zeros(SSR_DATA_FLOATS, np.float32)
    out[0:16] = np.asarray(proj, np.float64).T.ravel()
    out[16:32] = np.asarray(prev_from_view, np.float64).T.ravel()
    out[32:36] = (max_distance, thickness, pixels_per_metre, 0.0)
    out[36:40] = np.array([int(frame_index), int(bool(history_valid)), int(bool(ortho)), 0], np.int32).view(np.float32)
    return out


class SSRTargets:
    """The pass's textures at one resolution: the traced rays (radiance + weight, distances) and
    the filtered result."""

    def __init__(self, width, height):
        import gpu
        self.size = (width, height)
        self.trace = gpu.types.GPUTexture((width, height), format="RGBA32F")
        self.hit = gpu.types.GPUTexture((width, height), format="RGBA32F")
        self.out = gpu.types.GPUTexture((width, height), format="RGBA32F")
        self.trace_fb = gpu.types.GPUFrameBuffer(color_slots=(self.trace, self.hit))
        self.out_fb = gpu.types.GPUFrameBuffer(color_slots=(self.out,))


class SSRPass(RenderPass):
    name = "ssr"
    reads = ("gbuffer", "targets", "settings", "camera")
    writes = ("ssr",)

    def __init__(self):
        self._targets = None

    def sync_target(self, frame):
        return self._targets.out_fb if self._targets is not None else None

    def run(self, frame):
        t = frame.read("targets")
        settings = frame.read("settings")
        cam = frame.read("camera")
        if self._targets is None or self._targets.size != t.size:
            self._targets = SSRTargets(*t.size)
        st = self._targets
        if not settings.ssr or frame.prev_view_proj is None:
            # off, or no previous frame to reflect (a final render's priming frame): nothing to trace
            with st.out_fb.bind():
                st.out_fb.clear(color=(0.0, 0.0, 0.0, 0.0))
            frame.write("ssr", Bindings(samplers={"ssr_tx": st.out}))
            return
        gb = frame.read("gbuffer").samplers
        w, h = t.size
        valid = frame.prev_view_proj is not None
        # this frame's view space -> the previous frame's clip (world -> previous clip after view -> world)
        inv_view = np.linalg.inv(frame.view)
        prev_from_view = (frame.prev_view_proj @ inv_view) if valid else frame.proj
        data = uniform_buffer(pack_ssr_data(frame.proj_jittered, prev_from_view, frame.proj[1, 1] * h * 0.5,
                                            frame.frame_index, valid, cam.ortho))
        block = frame_block(frame)
        history = t.history[t.current]
        with st.trace_fb.bind():
            shaders.draw_fullscreen(shaders.load_shader(SSR_TRACE_DESC),
                                    {"gb0_tx": gb["gb0_tx"], "gb1_tx": gb["gb1_tx"], "gb2_tx": gb["gb2_tx"],
                                     "depth_tx": gb["depth_tx"], "history_tx": history},
                                    None, {"frame_data": block, "ssr_data": data})
        with st.out_fb.bind():
            shaders.draw_fullscreen(shaders.load_shader(SSR_RESOLVE_DESC),
                                    {"trace_tx": st.trace, "hit_tx": st.hit, "gb1_tx": gb["gb1_tx"],
                                     "depth_tx": gb["depth_tx"]},
                                    None, {"frame_data": block, "ssr_data": data})
        frame.write("ssr", Bindings(samplers={"ssr_tx": st.out}))
