"""The Firmament pipeline: the talk's deferred renderer as an ordered list of passes.

    shadows   sun: 4 cascades in a 2 x 2 depth atlas; local lights: tiles of a second atlas
    gbuffer   opaque / alpha-clipped materials -> 3 RGBA16F targets + depth (gbuffer_lib.glsl)
    aux       final renders only: Depth / Normal / Diffuse Color passes from the unjittered first frame
    cull      lights -> clusters (screen tiles x 32 log depth slices), on the CPU (core.clusters)
    ssr       screen-space reflections of the previous frame: ray march + roughness-aware filter (core.ssr)
    ao        SSAO (half resolution, temporal) x the AO spheres, the indirect light's occlusion
    deferred  G-buffer -> lit HDR radiance (GGX / Schlick-Smith / Schlick + Lambert, brdf_lib.glsl)
    forward   alpha-blended and transmissive materials over the HDR target, same lighting code
    taa       jittered frames + history: exact accumulation while nothing moves, reprojection and
              neighbourhood clipping while the camera moves (core.taa)

One file per pass in addon/engine/passes/; each declares the resources it reads and writes and
`frame_graph.assemble` checks the order when the pipeline is built or a pass is inserted
(`pipeline.insert_after("deferred", FogPass())`). The CPU plans (light rows, shadow tiles,
cascades) are core.shadow_plan's. With `profile=True` every pass is synchronised (a one-texel
read) and timed into `Pipeline.timings` (seconds).

Everything the GPU sees is in scene-linear Rec.709, Cycles' units (addon/engine/sync.py).
"""
import dataclasses
import time

import numpy as np

from . import frame_graph, passes as passes_mod
from .gpu_scene import GPUScene, Targets, sync_point
from ...core import clusters, shadow_plan, taa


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
    amortise_sky_env: bool = False   # the viewport: redraw one level of the sky environment per frame
    ssr: bool = True                 # screen-space reflections (passes/ssr.py)
    ssao: bool = True                # the AO pass's screen-space part (passes/ao.py)
    ao_spheres: bool = True          # ... and its analytic AO spheres (SceneData.ao_spheres)
    ao_distance: float = 1.0         # metres: Cycles' AO distance (world.light_settings.distance)
    fog_froxel_px: int = 12          # the froxel fog's grid (passes/fog.py): pixels per froxel,
    fog_slices: int = 64             # depth slices,
    fog_range: float = 100.0         # metres it reaches,
    fog_distribution: float = 1.0    # 0 even .. 1 exponential slices
    profile: bool = False


class Pipeline:
    """Runs the passes for one frame; keeps targets, the GPU scene and the TAA history."""

    def __init__(self, settings=None, passes=None):
        self.settings = settings or Settings()
        self.passes = list(frame_graph.assemble(passes if passes is not None else passes_mod.default_passes()))
        self.gpu_scene = GPUScene()
        self.targets = None
        self.timings = {}
        self.samples = 0             # frames accumulated in the history
        self._plan_key = self._cascade_key = None
        self._plan = self._cascade_plan = None
        self._prev_view_proj = None
        self._history_valid = False  # the history holds a frame of this image (the SSR reflects it)
        self._jitter = None
        self.frame = None

    def pass_named(self, name):
        for p in self.passes:
            if p.name == name:
                return p
        raise KeyError(f"no pass named {name!r} (passes: {', '.join(p.name for p in self.passes)})")

    def insert_after(self, name, render_pass):
        """Insert `render_pass` after the pass `name`; the contract is checked first (a pass that
        reads what nothing before it writes raises PassContractError, and nothing changes)."""
        i = [p.name for p in self.passes].index(name)
        candidate = self.passes[:i + 1] + [render_pass] + self.passes[i + 1:]
        self.passes = list(frame_graph.assemble(candidate))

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
            self._history_valid = False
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
        # scene-only work is redone when the scene is re-synced; camera work when the camera moves
        s = self.settings
        plan_key = (scene.version, s.local_shadow_resolution, s.local_shadow_tiles)
        if plan_key != self._plan_key:
            self.gpu_scene.prune(set(scene.meshes))      # batches of meshes the scene no longer has
            self._plan = shadow_plan.plan_scene(scene.lights, s.local_shadow_tiles, s.local_shadow_resolution)
            self._plan_key = plan_key
        cascade_key = (plan_key, s.shadow_resolution, view.tobytes(), proj.tobytes())
        if cascade_key != self._cascade_key:
            self._cascade_plan = shadow_plan.plan_cascades(self._plan, cam.near, cam.far, view, proj,
                                                           s.shadow_resolution)
            self._cascade_key = cascade_key
        frame = frame_graph.FrameState(
            scene=scene, targets=self.targets, gpu_scene=self.gpu_scene, settings=self.settings, view=view,
            proj=proj, proj_jittered=proj_j, alpha=alpha, clip=clip, reproject=reproject,
            scene_plan=self._plan, cascade_plan=self._cascade_plan, scene_key=plan_key, view_key=cascade_key,
            with_aux=with_aux, prev_view_proj=self._prev_view_proj if self._history_valid else None,
            frame_index=n)
        self.timings = {}
        for p in self.passes:
            t0 = time.perf_counter()
            frame.current = p
            p.run(frame)
            frame.current = None
            if self.settings.profile:
                fb = p.sync_target(frame)
                if fb is not None:
                    sync_point(fb)
                self.timings[p.name] = time.perf_counter() - t0
        self.samples = n + 1
        self._prev_view_proj = view_proj
        self._history_valid = True
        self.frame = frame
        return self.output()

    def render_image(self, scene, width, height, samples, with_aux=False, test_break=None, progress=None):
        """A final render's image: `samples` jittered frames of `scene` (its camera) accumulated
        from scratch (another view or cube face before it leaves no history), read back.
        Returns (combined (H, W, 4), aux or None); `test_break()` True stops early, `progress(k)`
        is told each finished frame."""
        self.reset_accumulation()
        self._history_valid = False      # the history is another image's (a view, a cube face)
        if self.settings.ssr and samples > 0 and not (test_break is not None and test_break()):
            # the SSR reflects the previous frame: a priming frame, not accumulated, gives the first one
            self.render_frame(scene, width, height)
            self.reset_accumulation()
        aux = None
        for k in range(samples):
            if test_break is not None and test_break():
                break
            self.render_frame(scene, width, height, with_aux=(k == 0 and with_aux))
            if k == 0 and with_aux:
                aux = self.read_aux()
            if progress is not None:
                progress(k + 1)
        if self.samples == 0:            # stopped before the first frame: draw one anyway
            self.render_frame(scene, width, height, with_aux=with_aux)
            if with_aux:
                aux = self.read_aux()
        return self.read_output(), aux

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
