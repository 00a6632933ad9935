"""sky_env: the talk's dynamic sky cubemap, as core/env_map.py's atlas of GGX-prefiltered
octahedral levels (env_map_frag.glsl): the Firmament sky as glossy rays see it (no disks), its
lower half the ground lit by the sun and the sky (the tables' ground radiance). The lit passes
take their specular reflection of the world from it (split sum with the BRDF table); diffuse stays
the sky's SH. Without the Firmament world it writes nothing usable (`SkyEnv.valid` False) and the
lit passes keep the SH. Writes `sky_env`.

When the sky's constants change, a final render redraws every level at once; the viewport
(Settings.amortise_sky_env) redraws one level per frame, round robin, as the talk amortises its
cube map (6 levels: a level is never more than 6 frames old, a new sky is complete after one
cycle). Each level is stored divided by the sky's intensity when it was drawn (the luminance of the
sky SH's constant term) and the lit passes multiply by today's, so the levels of one cycle agree
while a sunset dims the sky instead of flashing."""
import dataclasses

import numpy as np

from .. import shaders
from ..frame_graph import Bindings, RenderPass
from ..resources import SKY, ResourceGroup, compose, pack_sky_data, uniform_buffer
from ....core import colour, env_map, sky_lut

ENV_DESC = compose("firmament_sky_env", None, "env_map_frag.glsl",
                   (SKY, ResourceGroup("env", push_constants=(("FLOAT", "u_inv_intensity"),))))


@dataclasses.dataclass
class SkyEnv:
    bindings: Bindings
    valid: bool
    intensity: float = 1.0       # the lit passes' scale on the atlas


def sky_intensity(sky_sh):
    """The sky's intensity the atlas is stored relative to: the luminance of its SH's constant term."""
    return max(float(colour.luminance(np.asarray(sky_sh, float)[0])), 1e-30)


class SkyEnvPass(RenderPass):
    name = "sky_env"
    reads = ("scene", "gpu_scene", "settings")
    writes = ("sky_env",)

    def __init__(self):
        self.atlas = self.fb = None
        self.key = None              # the sky the atlas is (being) drawn for
        self.pending = []            # levels still to draw for it (amortised)
        self.next_level = 0          # round robin
        self.complete = False        # every level has been drawn at least once
        self.redraws = 0             # levels drawn (tests)

    def sync_target(self, frame):
        return self.fb

    def _draw(self, levels, env, gpu_scene, words, intensity):
        with self.fb.bind():
            shader = shaders.load_shader(ENV_DESC)
            for k in levels:
                x, y = env_map.LEVEL_RECTS[k]
                s = env_map.LEVEL_SIZES[k]
                self.fb.viewport_set(x, y, s, s)
                shaders.draw_fullscreen(shader, gpu_scene.sky_textures(env), {"u_inv_intensity": 1.0 / intensity},
                                        {"sky_data": uniform_buffer(words)})
        self.redraws += len(levels)

    def run(self, frame):
        import gpu
        gpu_scene = frame.read("gpu_scene")
        scene = frame.read("scene")
        env = scene.environment
        if self.atlas is None:
            self.atlas = gpu.types.GPUTexture(env_map.ATLAS_SIZE, format="RGBA32F")
            self.fb = gpu.types.GPUFrameBuffer(color_slots=(self.atlas,))
        if env is None or env.sky_frame is None:
            frame.write("sky_env", SkyEnv(Bindings(samplers={"env_atlas": gpu_scene.black()}), False))
            return
        words = pack_sky_data(env.sky_frame, sky_lut.SUN_COUNT)
        intensity = sky_intensity(scene.sky_sh)
        key = (id(env.luts), words.tobytes())
        levels = range(len(env_map.LEVEL_SIZES))
        if key != self.key:
            self.key = key
            self.pending = [(self.next_level + i) % len(levels) for i in levels]
            if not (frame.read("settings").amortise_sky_env and self.complete):
                self._draw(self.pending, env, gpu_scene, words, intensity)     # all at once
                self.pending = []
                self.complete = True
        if self.pending:
            level = self.pending.pop(0)
            self._draw([level], env, gpu_scene, words, intensity)
            self.next_level = (level + 1) % len(levels)
        frame.write("sky_env", SkyEnv(Bindings(samplers={"env_atlas": self.atlas}), True, intensity))

    def read_atlas(self):
        """The atlas as (H, W, 3) numpy, row 0 at the bottom, as stored (relative to the intensity)."""
        w, h = env_map.ATLAS_SIZE
        with self.fb.bind():
            buf = self.fb.read_color(0, 0, w, h, 4, 0, "FLOAT")
        return np.frombuffer(buf, np.float32).reshape(h, w, 4)[..., :3].copy()
