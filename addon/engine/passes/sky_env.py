"""sky_env: the talk's dynamic sky cubemap, as core/env_map.py's atlas of GGX-prefiltered
octahedral levels (env_map_frag.glsl): the Firmament sky as glossy rays see it (no disks), its
lower half the user's ground (scene.firmament.ground_albedo) lit by the sun and the sky, both seen
through the weather's far fog from the camera (core.far_fog.apply_environment: Cycles' diffuse and
glossy rays cross the far fog's volume too). The lit
passes take their specular reflection of the world from it (split sum with the BRDF table), and
their diffuse sky light from its SH projection (env_sh_frag.glsl, the talk's "SH projection of
cubemap"): 9 coefficients of level 0 drawn into a 9 x 1 target whenever level 0 is redrawn, read
back (36 floats) and published as the storage buffer `sky_sh_buf`. Without the Firmament world it
writes nothing usable (`SkyEnv.valid` False) and `sky_sh_buf` is the world colour's SH. Writes
`sky_env`.

When the sky's constants change, a final render redraws every level at once; the viewport
(Settings.amortise_sky_env) redraws one level per frame, round robin, as the talk amortises its
cube map (6 levels: a level is never more than 6 frames old, a new sky is complete after one
cycle). Each level (and the SH) is stored divided by the sky's intensity when it was drawn
(core.env_map.sky_intensity: the luminance of its mean radiance) and the lit passes multiply by
today's, so the levels of one cycle agree while a sunset dims the sky instead of flashing.

A complete atlas is kept in memory by its sky (`_ATLAS_MEMO`, read back once: 192 x 128 texels) and
uploaded again by the next pipeline that sees the same sky: every F12 makes a new render engine
and pipeline, and redrawing the six prefiltered levels costs ~0.8 s on llvmpipe, most of a final
frame of a still sky (a render farm's frames of a still scene, a re-render)."""
import dataclasses

import numpy as np

from .. import shaders
from ..frame_graph import Bindings, RenderPass
from ..resources import SKY, ResourceGroup, compose, pack_sky_data, storage_buffer, uniform_buffer
from ....core import env_map, far_fog as core_far_fog, sky, sky_lut
from .clouds import CLOUD_DOME

_ATLAS_MEMO = {}           # sky key -> (atlas RGBA (H, W, 4) float32, level-0 SH relative (9, 3))
_ATLAS_MEMO_MAX = 4

ENV_DESC = compose("firmament_sky_env", None, "env_map_frag.glsl",
                   (SKY, ResourceGroup("env", push_constants=(("VEC4", "u_ff0"), ("VEC4", "u_ff1"), ("VEC4", "u_ff_colour"),
                                                              ("FLOAT", "u_inv_intensity"))), CLOUD_DOME))


def far_fog_push(env, camera):
    """The far fog's push constants for the environment (passes/far_fog.push_constants, the camera's
    height in u_ff_colour.w), all zero while it is off or invisible from the camera."""
    from . import far_fog as far_fog_pass
    state = getattr(env, "far_fog", None)
    z = far_fog_pass.camera_z(camera) if camera is not None else 0.0
    if state is None or not core_far_fog.visible(state[0], z):
        return {"u_ff0": (0.0,) * 4, "u_ff1": (0.0,) * 4, "u_ff_colour": (0.0,) * 4}
    push = far_fog_pass.push_constants(state[0], state[1], z)
    push["u_ff_colour"] = push["u_ff_colour"][:3] + (z,)
    return push


ENV_SH_DESC = compose("firmament_env_sh", None, "env_sh_frag.glsl",
                      (ResourceGroup("env_sh", samplers=(("FLOAT_2D", "env_atlas"),)),))


@dataclasses.dataclass
class SkyEnv:
    bindings: Bindings
    valid: bool
    intensity: float = 1.0       # the lit passes' scale on the atlas
    sky_sh: np.ndarray = None    # (9, 3) the radiance SH the lit passes use (`sky_sh_buf`)


def sh_buffer(coeffs):
    """The `sky_sh_buf` storage buffer of (9, 3) radiance SH coefficients (9 vec4)."""
    c = np.asarray(coeffs, np.float32).reshape(9, 3)
    return storage_buffer(np.concatenate([c, np.ones((9, 1), np.float32)], -1))


class SkyEnvPass(RenderPass):
    name = "sky_env"
    reads = ("scene", "gpu_scene", "settings", "clouds")
    writes = ("sky_env",)

    def __init__(self):
        self.atlas = self.fb = None
        self.key = None              # the sky the atlas is (being) drawn for
        self.pending = []            # levels still to draw for it (amortised)
        self.next_level = 0          # round robin
        self.complete = False        # every level has been drawn at least once
        self.redraws = 0             # levels drawn (tests)
        self.reuses = 0              # complete atlases taken from _ATLAS_MEMO (tests)
        self.sh_fb = self.sh_tex = None
        self.sh_relative = None      # (9, 3) SH of level 0 as stored (relative to its intensity)
        self._sh_published = None    # (coefficients bytes, GPUStorageBuf)
        self._intensity = (None, 1.0)

    def sync_target(self, frame):
        return self.fb

    def _draw(self, levels, env, gpu_scene, words, intensity, clouds, fog):
        with self.fb.bind():
            shader = shaders.load_shader(ENV_DESC)
            for k in levels:
                x, y = env_map.LEVEL_RECTS[k]
                s = env_map.LEVEL_SIZES[k]
                self.fb.viewport_set(x, y, s, s)
                shaders.draw_fullscreen(shader, dict(gpu_scene.sky_textures(env), **clouds.samplers),
                                        dict(clouds.uniforms, u_inv_intensity=1.0 / intensity, **fog),
                                        {"sky_data": uniform_buffer(words)})
        self.redraws += len(levels)
        if 0 in levels:
            self.sh_relative = self._project_sh()

    def _project_sh(self):
        """Level 0's SH on the GPU (env_sh_frag.glsl), read back: (9, 3), relative like the atlas."""
        import gpu
        if self.sh_fb is None:
            self.sh_tex = gpu.types.GPUTexture((9, 1), format="RGBA32F")
            self.sh_fb = gpu.types.GPUFrameBuffer(color_slots=(self.sh_tex,))
        with self.sh_fb.bind():
            self.sh_fb.viewport_set(0, 0, 9, 1)
            shaders.draw_fullscreen(shaders.load_shader(ENV_SH_DESC), {"env_atlas": self.atlas})
            buf = self.sh_fb.read_color(0, 0, 9, 1, 4, 0, "FLOAT")
        return np.frombuffer(buf, np.float32).reshape(9, 4)[:, :3].astype(np.float64)

    def _sh_binding(self, coeffs):
        """sky_sh_buf for these coefficients (a new buffer only when they change)."""
        data = np.asarray(coeffs, np.float32).tobytes()
        if self._sh_published is None or self._sh_published[0] != data:
            self._sh_published = (data, sh_buffer(coeffs))
        return self._sh_published[1]

    def sky_intensity(self, env, key):
        """core.env_map.sky_intensity of the frame's sky (memoised for one sky)."""
        if self._intensity[0] != key:
            frame, luts = env.sky_frame, env.luts
            self._intensity = (key, env_map.sky_intensity(lambda d: sky.sky_radiance(d, frame, luts, camera=False)))
        return self._intensity[1]

    def run(self, frame):
        import gpu
        gpu_scene = frame.read("gpu_scene")
        scene = frame.read("scene")
        env = scene.environment
        if self.atlas is None:
            self.atlas = gpu.types.GPUTexture(env_map.ATLAS_SIZE, format="RGBA32F")
            self.fb = gpu.types.GPUFrameBuffer(color_slots=(self.atlas,))
        if env is None or env.sky_frame is None:
            world = np.asarray(scene.sky_sh, np.float64)
            frame.write("sky_env", SkyEnv(Bindings(samplers={"env_atlas": gpu_scene.black()},
                                                   buffers={"sky_sh_buf": self._sh_binding(world)}), False,
                                          sky_sh=world))
            return
        words = pack_sky_data(env.sky_frame, sky_lut.SUN_COUNT)
        clouds = frame.read("clouds")
        intensity = self.sky_intensity(env, (id(env.luts), words.tobytes()))
        fog = far_fog_push(env, scene.camera)
        key = (id(env.luts), words.tobytes(), clouds.key, repr(sorted(fog.items())))
        levels = range(len(env_map.LEVEL_SIZES))
        if key != self.key:
            self.key = key
            self.pending = [(self.next_level + i) % len(levels) for i in levels]
            memo = _ATLAS_MEMO.get(key)
            if memo is not None and not (frame.read("settings").amortise_sky_env and self.complete):
                self._upload(*memo)                                                           # drawn before
                self.reuses += 1
                self.pending = []
                self.complete = True
            elif not (frame.read("settings").amortise_sky_env and self.complete):
                self._draw(self.pending, env, gpu_scene, words, intensity, clouds.bindings, fog)     # all at once
                self.pending = []
                self.complete = True
                self._remember(key)
        if self.pending:
            level = self.pending.pop(0)
            self._draw([level], env, gpu_scene, words, intensity, clouds.bindings, fog)
            self.next_level = (level + 1) % len(levels)
        coeffs = self.sh_relative * intensity
        frame.write("sky_env", SkyEnv(Bindings(samplers={"env_atlas": self.atlas},
                                               buffers={"sky_sh_buf": self._sh_binding(coeffs)}),
                                      True, intensity, coeffs))

    def _remember(self, key):
        """Keep the complete atlas just drawn for `key` (read back) for the next pipeline."""
        w, h = env_map.ATLAS_SIZE
        with self.fb.bind():
            buf = self.fb.read_color(0, 0, w, h, 4, 0, "FLOAT")
        if len(_ATLAS_MEMO) >= _ATLAS_MEMO_MAX:
            _ATLAS_MEMO.pop(next(iter(_ATLAS_MEMO)))
        _ATLAS_MEMO[key] = (np.frombuffer(buf, np.float32).reshape(h, w, 4).copy(), self.sh_relative.copy())

    def _upload(self, pixels, sh_relative):
        import gpu
        from ..gpu_scene import float_texture
        self.atlas = float_texture(pixels)
        self.fb = gpu.types.GPUFrameBuffer(color_slots=(self.atlas,))
        self.sh_relative = sh_relative.copy()

    def read_atlas(self):
        """The atlas as (H, W, 3) numpy, row 0 at the bottom, as stored (relative to the intensity)."""
        w, h = env_map.ATLAS_SIZE
        with self.fb.bind():
            buf = self.fb.read_color(0, 0, w, h, 4, 0, "FLOAT")
        return np.frombuffer(buf, np.float32).reshape(h, w, 4)[..., :3].copy()
