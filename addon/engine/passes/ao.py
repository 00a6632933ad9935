"""ao: the talk's local occlusion of the indirect light (core/ao.py has the formulas): SSAO at half
resolution (8 rays marched within the AO distance, `ssao_frag.glsl`) blended with its reprojected
history, then blurred and upsampled by a joint bilateral filter and multiplied by the analytic AO
spheres of each screen tile (`ao_resolve_frag.glsl`; the spheres are culled per tile on the CPU,
`core.ao.sphere_tiles`). Reads `gbuffer`, `scene`, `targets`, `settings`, `camera`; writes `ao`
(`ao_tx`: the full-resolution visibility the deferred pass multiplies into the world's diffuse
light; 1 everywhere with both parts off)."""
import numpy as np

from .. import shaders
from ..frame_graph import Bindings, RenderPass
from ..resources import FRAME, ResourceGroup, compose, frame_block, storage_buffer
from .aux import GBUFFER_INPUT
from ....core import ao as core_ao
from ....core import clusters

AO_PARAMS = ResourceGroup("ao_params", storage_bufs=(("vec4", "ao_params_buf[]"),))
SSAO_DESC = compose("firmament_ssao", None, "ssao_frag.glsl",
                    (GBUFFER_INPUT, ResourceGroup("ssao", samplers=(("FLOAT_2D", "history_tx"),)), AO_PARAMS, FRAME))
AO_RESOLVE_DESC = compose("firmament_ao_resolve", None, "ao_resolve_frag.glsl",
                          (GBUFFER_INPUT, ResourceGroup("ao_resolve", samplers=(("FLOAT_2D", "ssao_tx"),),
                                                        storage_bufs=(("vec4", "ao_spheres_buf[]"),
                                                                      ("float", "ao_tiles_buf[]"),
                                                                      ("float", "ao_items_buf[]"))),
                           AO_PARAMS, FRAME))

FLAG_SSAO, FLAG_SPHERES = 1, 2


class AOPass(RenderPass):
    name = "ao"
    reads = ("gbuffer", "scene", "targets", "settings", "camera")
    writes = ("ao",)

    def __init__(self):
        self.size = None
        self.half = self.half_fb = self.full = self.full_fb = None
        self.current = 0             # half[current] holds the latest SSAO
        self.frames = 0              # SSAO frames in the history
        self.sphere_key = None
        self.sphere_buffers = None
        self.sphere_count = 0
        self.tile_grid = None
        self.dropped = 0

    def sync_target(self, frame):
        return self.full_fb

    def _targets(self, size):
        import gpu
        if self.size == size:
            return
        w, h = size
        hw, hh = -(-w // 2), -(-h // 2)
        self.half = [gpu.types.GPUTexture((hw, hh), format="RGBA32F") for _ in range(2)]
        self.half_fb = [gpu.types.GPUFrameBuffer(color_slots=(t,)) for t in self.half]
        self.full = gpu.types.GPUTexture((w, h), format="RGBA16F")
        self.full_fb = gpu.types.GPUFrameBuffer(color_slots=(self.full,))
        self.size = size
        self.frames = 0

    def _spheres(self, frame, scene, settings, size, distance):
        key = (frame.view_key, scene.version, size, settings.tile_px, distance)
        if key == self.sphere_key:
            return
        self.sphere_key = key
        rows = getattr(scene, "ao_spheres", None)
        rows = np.zeros((0, 5)) if rows is None else np.asarray(rows, np.float64).reshape(-1, 5)
        packed = core_ao.pack_spheres(rows, distance)
        self.tile_grid, items, self.dropped = core_ao.sphere_tiles(packed, frame.view, frame.proj_jittered,
                                                                   size[0], size[1], settings.tile_px)
        self.sphere_count = len(packed)
        self.sphere_buffers = {"ao_spheres_buf": storage_buffer(packed), "ao_tiles_buf": storage_buffer(self.tile_grid),
                               "ao_items_buf": storage_buffer(items)}

    def run(self, frame):
        t = frame.read("targets")
        settings = frame.read("settings")
        scene = frame.read("scene")
        self._targets(t.size)
        use_ssao = bool(getattr(settings, "ssao", True))
        spheres = getattr(scene, "ao_spheres", None)
        use_spheres = bool(getattr(settings, "ao_spheres", True)) and spheres is not None and len(spheres) > 0
        if not (use_ssao or use_spheres):
            with self.full_fb.bind():
                self.full_fb.clear(color=(1.0, 1.0, 1.0, 1.0))
            self.frames = 0
            frame.write("ao", Bindings(samplers={"ao_tx": self.full}))
            return
        distance = float(getattr(settings, "ao_distance", 1.0))
        distance = distance if np.isfinite(distance) and distance > 0.0 else 1.0
        w, h = t.size
        hw, hh = -(-w // 2), -(-h // 2)
        # temporal weight: a fresh history with the pipeline's (frame.alpha == 1), the exact mean while
        # still, TEMPORAL_ALPHA_MOVING while the camera moves
        if frame.alpha >= 1.0:
            self.frames = 0
        alpha = core_ao.temporal_alpha(self.frames, frame.clip)
        params = np.zeros((11, 4), np.float32)
        params[0:4] = np.asarray(frame.proj_jittered, np.float64).T
        params[4:8] = np.asarray(frame.reproject, np.float64).T
        flags = (FLAG_SSAO if use_ssao else 0) | (FLAG_SPHERES if use_spheres else 0)
        params[8] = (distance, alpha, float(self.frames % 1024), flags)
        params[9] = (w, h, hw, hh)
        tile_px = settings.tile_px or clusters.TILE_PX
        params[10] = (tile_px, -(-w // tile_px), -(-h // tile_px), 0)
        self._spheres(frame, scene, settings, t.size, distance)
        pbuf = storage_buffer(params)
        block = frame_block(frame)
        g = frame.read("gbuffer").samplers
        if use_ssao:
            dst = 1 - self.current
            with self.half_fb[dst].bind():
                shaders.draw_fullscreen(shaders.load_shader(SSAO_DESC), dict(g, history_tx=self.half[self.current]),
                                        None, {"ao_params_buf": pbuf, "frame_data": block})
            self.current = dst
            self.frames = min(self.frames + 1, 1 << 20) if not frame.clip else max(self.frames, 4)
        with self.full_fb.bind():
            shaders.draw_fullscreen(shaders.load_shader(AO_RESOLVE_DESC), dict(g, ssao_tx=self.half[self.current]),
                                    None, dict(self.sphere_buffers, ao_params_buf=pbuf, frame_data=block))
        frame.write("ao", Bindings(samplers={"ao_tx": self.full}))

    # --- for tests and debugging ----------------------------------------------------------------

    def read_half(self):
        """The latest half-resolution (AO, window depth), (h/2, w/2, 2) numpy, bottom row first."""
        fb = self.half_fb[self.current]
        hw, hh = self.half[0].width, self.half[0].height
        with fb.bind():
            buf = fb.read_color(0, 0, hw, hh, 4, 0, "FLOAT")
        return np.frombuffer(buf, np.float32).reshape(hh, hw, 4)[..., :2].copy()

    def read_full(self):
        """The full-resolution AO (H, W), bottom row first."""
        w, h = self.size
        with self.full_fb.bind():
            buf = self.full_fb.read_color(0, 0, w, h, 4, 0, "FLOAT")
        return np.frombuffer(buf, np.float32).reshape(h, w, 4)[..., 0].copy()
