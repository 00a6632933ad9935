"""fog: the talk's "Volumetrics (fog, light shafts)" in the manner of Wronski 2014, the near fog of
the weather (core.fog.FogParams from VOLLIGHT_FOG_*), in three stages over a view-aligned froxel
grid (core.fog.FroxelGrid: 160x90 at 1080p scaled with the resolution, 64 slices to 100 m by default;
Render Properties > Volumetric Fog sets the froxel size, slices, range and distribution):

1. fog_froxel_comp: each froxel's extinction (exponential height fog) and in-scatter per metre:
   the suns' light through the first sun's cascaded shadow maps (the shafts) and the clouds'
   ground shadow, times the Henyey-Greenstein phase, plus the world's mean radiance there (the
   probe grids over the sky: shading_lib's world_irradiance), and the local lights of the froxel's
   cluster, with their shadow tiles, dimmed by the fog between lamp and froxel;
2. fog_integrate_comp: each column integrated front to back (energy-conserving, core.fog.integrate);
3. fog_apply_frag: every pixel (the sky through the whole range) as colour T + S at its depth.

Runs after the aerial perspective (the fog lies in front of the far air), before the TAA. The user's
fog volumes (addon/fog_volumes.py, SceneData.fog_volumes) join the height fog in stage 1. Off
(nothing drawn, nothing allocated) while the weather's fog density is 0 and there is no fog volume.
Reads `hdr`, `gbuffer` and the lighting; writes `hdr` (a second target). The density's noise drifts
with the ground wind (core.fog.noise_factor).
Temporal (Wronski 2014), with the TAA on: every frame jitters the froxel grid in x, y and its
samples within the slices (core.fog.froxel_jitter); while the camera moves each froxel blends over
its history reprojected from the previous frame (core.fog.history_alpha); on a still camera the TAA's
running average of the jittered frames converges."""
import dataclasses

import numpy as np

from .. import shaders
from ..frame_graph import Bindings, RenderPass
from ..resources import LIGHTING, ResourceGroup, compose, frame_block, uniform_buffer
from ....core import cloud_noise
from ....core import fog as core_fog

FOG_PUSH = (("VEC4", "u_fog"), ("VEC4", "u_grid"), ("VEC4", "u_view"), ("VEC4", "u_noise"), ("VEC4", "u_jitter"),
            ("FLOAT", "u_albedo"))
FOG_DEFINES = (("FOG_NOISE_CHANNEL", core_fog.NOISE_CHANNEL), ("FOG_NOISE_CONTRAST", repr(float(core_fog.NOISE_CONTRAST))),
               ("FOG_NOISE_N", cloud_noise.NOISE_SIZE), ("FOG_VOLUME_SHADOW_STEPS", core_fog.VOLUME_SHADOW_STEPS))
LOCAL_FROXEL = (4, 4, 4)
LOCAL_COLUMN = (8, 8, 1)


def _compute(desc, source, group, images):
    return dataclasses.replace(desc, vertex=None, fragment=None, vertex_in=(), interface=(), fragment_out=(),
                               compute=source, local_group_size=group, images=images)


FOG_HISTORY_FLOATS = 16 + 4 + 4 + 4


def pack_fog_history(prev_from_view, jitter, alpha, proj, ortho, prev_jitter=(0.0, 0.0, 0.0)):
    """The FogHistory block (engine_blocks_lib.glsl) as float32 words (the matrix column by column)."""
    out = np.zeros(FOG_HISTORY_FLOATS, np.float32)
    out[0:16] = np.asarray(prev_from_view, np.float64).T.ravel()
    out[16:20] = tuple(jitter) + (float(alpha),)
    out[20:24] = (1.0 if ortho else 0.0, proj[2, 2], proj[2, 3], 0.0)
    out[24:28] = (prev_jitter[0], prev_jitter[1], 0.0, 0.0)
    return out


FROXEL_DESC = _compute(
    compose("firmament_fog_froxel", "unused", "unused",
            (LIGHTING, ResourceGroup("fog", samplers=(("FLOAT_3D", "fog_noise"), ("FLOAT_2D", "fog_boxes"),
                                                      ("FLOAT_3D", "fog_history_tx")),
                                     uniform_bufs=(("FogHistory", "fog_history"),), push_constants=FOG_PUSH,
                                     defines=FOG_DEFINES))),
    "fog_froxel_comp.glsl", LOCAL_FROXEL, ((0, "RGBA32F", "FLOAT_3D", "froxel_img", {"WRITE"}),))
INTEGRATE_DESC = _compute(
    compose("firmament_fog_integrate", "unused", "unused",
            (ResourceGroup("fog", push_constants=FOG_PUSH, defines=FOG_DEFINES),)),
    "fog_integrate_comp.glsl", LOCAL_COLUMN,
    ((0, "RGBA32F", "FLOAT_3D", "froxel_img", {"READ"}), (1, "RGBA32F", "FLOAT_3D", "fog_volume_img", {"WRITE"})))
APPLY_DESC = compose("firmament_fog_apply", None, "fog_apply_frag.glsl",
                     (ResourceGroup("fog_apply", samplers=(("FLOAT_2D", "hdr_tx"), ("DEPTH_2D", "depth_tx"),
                                                            ("FLOAT_3D", "fog_volume")),
                                    uniform_bufs=(("FrameData", "frame_data"),), typedef="engine_blocks_lib.glsl",
                                    push_constants=FOG_PUSH, defines=FOG_DEFINES),))


def _groups(n, local):
    return tuple(-(-a // b) for a, b in zip(n, local))


class FogPass(RenderPass):
    name = "fog"
    reads = ("hdr", "gbuffer", "scene", "targets", "settings", "camera", "lights", "light_params", "shadow_maps", "sky_env",
             "cloud_shadow", "probes", "reflections")
    writes = ("hdr",)

    def __init__(self, near=0.5):
        self.near = float(near)       # the grid's size, range, slices and distribution: the pipeline's Settings
        self.grid = None
        self._volumes = None          # (size, [froxel textures: this frame's and the history], integrated texture)
        self._history = None          # (grid, scene version, previous unjittered view-projection, frames) of the history
        self.params = None            # the last frame's core.fog.FogParams (tests, the bench)
        self.history_alpha = 1.0      # the last frame's weight over the froxels' history (tests)
        self.jitter = (0.0, 0.0, 0.0)     # this frame's froxel offset (core.fog.froxel_jitter); the apply reads it
        self._last_key = None             # what the last froxels were computed from (run's reuse)
        self.reused = False               # the last frame reused the frame before's froxels (tests, the bench)
        self._noise = None            # (texture, its array and buffer): the clouds' noise texture, the fog's noise
        self._volume_tex = None       # (scene version, texture of core.fog.pack_volumes' rows)
        self.noise_error = None

    def _noise_texture(self):
        """The clouds' noise as a 3D RGBA32F texture (tex[z, y, x]), made once the way the cloud dome
        makes its own; a missing or damaged file gives an even grey one (the fog without noise) and
        `noise_error` (the clouds report the broken file in the panel when they are on)."""
        if self._noise is None:
            import numpy as np
            from ..cloud_dome import _texture
            n = cloud_noise.NOISE_SIZE
            rgba = np.full((n, n, n, 4), 0.5, np.float32)
            try:
                rgba[..., :3] = cloud_noise.load_cloud_noise()
            except (cloud_noise.CloudNoiseError, ValueError) as exc:
                self.noise_error = str(exc)
            self._noise = _texture(rgba, "RGBA32F")
        return self._noise[0]

    def _volumes_texture(self, scene):
        """The scene's fog volumes as a (5 x N) RGBA32F texture (one zero row when there are none),
        uploaded once per sync."""
        key = getattr(scene, "version", None)
        if self._volume_tex is None or self._volume_tex[0] != key:
            from ..gpu_scene import float_texture
            packed = getattr(scene, "fog_volumes", None)
            rows = packed if packed is not None and len(packed) else np.zeros((1, 5, 4), np.float32)
            self._volume_tex = (key, float_texture(rows))
        return self._volume_tex[1]

    def _textures(self, grid):
        import gpu
        size = (grid.width, grid.height, grid.slices)
        if self._volumes is None or self._volumes[0] != size:
            self._volumes = (size, [gpu.types.GPUTexture(size, format="RGBA32F") for _ in range(2)],
                             gpu.types.GPUTexture(size, format="RGBA32F"))
            self._history = None
        return self._volumes[1], self._volumes[2]

    def froxel_texture(self):
        """The last frame's froxels (RGBA32F 3D: in-scatter rgb, extinction per metre of view depth,
        after the history's blend), None before the first fogged frame (tests, debugging)."""
        return None if self._volumes is None else self._volumes[1][0]

    def _reuse_key(self, frame, scene, grid, params, n_volumes, settings, sky_env):
        """What this frame's froxels are computed from: equal keys, equal froxels."""
        return (getattr(scene, "version", None), grid, params, n_volumes, self.jitter, frame.view.tobytes(),
                frame.proj_jittered.tobytes(), dataclasses.astuple(settings), sky_env.valid, sky_env.intensity,
                None if sky_env.sky_sh is None else np.asarray(sky_env.sky_sh).tobytes())

    def _history_block(self, frame, grid, scene):
        """(FogHistory uniform buffer, this frame's weight): the jitter of this frame (none for the
        TAA's first frame, then core.fog.froxel_jitter of its frame index; of the froxels' own count
        while the camera moves; none without the TAA) and the history's reprojection while the camera
        moves (core.fog.history_alpha; no history after a re-sync, a new grid, a new render or a camera
        whose previous frame is not this image's)."""
        view_proj = np.asarray(frame.proj, np.float64) @ np.asarray(frame.view, np.float64)
        h = self._history
        valid = (h is not None and h[0] == grid and h[1] == getattr(scene, "version", None)
                 and frame.prev_view_proj is not None and frame.settings.taa)      # no TAA: no jitter, no history
        moving = valid and not np.allclose(view_proj, h[2], atol=1e-9)
        frames = h[3] if valid else 0
        alpha = core_fog.history_alpha(moving, valid)
        prev_jitter = self.jitter
        # the jitter's index: the TAA's frame on a still camera (its accumulation restarts with it),
        # the froxels' own count while the camera moves (the TAA's index then stays at 1)
        index = frames if moving else frame.frame_index
        jitter = self.jitter = core_fog.froxel_jitter(index) if frame.settings.taa else (0.0, 0.0, 0.0)
        prev_from_view = (h[2] @ np.linalg.inv(frame.view)) if valid else np.eye(4)
        self._history = (grid, getattr(scene, "version", None), view_proj, frames + 1)
        return uniform_buffer(pack_fog_history(prev_from_view, jitter, alpha, np.asarray(frame.proj, np.float64),
                                               frame.camera.ortho, prev_jitter)), alpha

    def run(self, frame):
        hdr = frame.read("hdr")
        scene = frame.read("scene")
        env = scene.environment
        volumes = getattr(scene, "fog_volumes", None)
        n_volumes = 0 if volumes is None else len(volumes)
        params = core_fog.FogParams.from_weather(env.params if env is not None else None,
                                                 ((env.wind_offset or {}).get("ground") if env is not None else None))
        self.params = params
        if not params.on and not n_volumes:
            frame.write("hdr", hdr)
            return
        t = frame.read("targets")
        settings = frame.read("settings")
        near = self.near
        grid = self.grid = core_fog.FroxelGrid.for_resolution(
            t.size[0], t.size[1], settings.fog_slices, near, max(settings.fog_range, near + 0.5),
            settings.fog_distribution, settings.fog_froxel_px)
        pair, volume = self._textures(grid)
        history_block, self.history_alpha = self._history_block(frame, grid, scene)
        # the same froxels as the last frame's (a final render's SSR priming frame and its first
        # frame: same scene, view, jitter, no history): the last frame's volume is this one's
        sky_env = frame.read("sky_env")
        key = self._reuse_key(frame, scene, grid, params, n_volumes, settings, sky_env)
        if self.history_alpha >= 1.0 and key == self._last_key:
            self.reused = True
        else:
            self.reused = False
            self._last_key = key if self.history_alpha >= 1.0 else None
            pair.reverse()             # pair[0]: this frame's froxels, pair[1]: the last frame's (the history)
        froxels = pair[0]
        push = {"u_fog": (params.density, params.falloff, params.base_height, params.anisotropy),
                "u_grid": (grid.near, grid.far, grid.distribution, float(grid.slices)),
                "u_view": (float(t.size[0]), float(t.size[1]), float(n_volumes), 0.0), "u_noise": params.noise_uniform(),
                "u_albedo": params.albedo, "u_jitter": tuple(self.jitter) + (0.0,)}
        light = Bindings.merged(frame.read("lights"), frame.read("shadow_maps"), sky_env.bindings,
                                frame.read("cloud_shadow"), frame.read("probes"), frame.read("reflections"))
        block = frame_block(frame, frame.read("light_params"), env=sky_env)
        if not self.reused:
            import gpu
            froxel = shaders.load_shader(FROXEL_DESC)    # bound by hand: dispatch_compute takes no buffers
            shaders.bind(froxel, dict(light.samplers, fog_noise=self._noise_texture(),
                                      fog_boxes=self._volumes_texture(scene), fog_history_tx=pair[1]),
                         dict(light.uniforms, **push),
                         buffers=dict(light.buffers, frame_data=block, fog_history=history_block),
                         images={"froxel_img": froxels})
            gpu.compute.dispatch(froxel, *_groups((grid.width, grid.height, grid.slices), LOCAL_FROXEL))
            shaders.dispatch_compute(shaders.load_shader(INTEGRATE_DESC),
                                     _groups((grid.width, grid.height, 1), LOCAL_COLUMN),
                                     uniforms=push, images={"froxel_img": froxels, "fog_volume_img": volume})
        target, fb = t.second_hdr()
        with fb.bind():
            shaders.draw_fullscreen(shaders.load_shader(APPLY_DESC),
                                    {"hdr_tx": hdr, "depth_tx": frame.read("gbuffer").samplers["depth_tx"],
                                     "fog_volume": volume}, push, {"frame_data": block})
        frame.write("hdr", target)
