"""sky_env: the talk's dynamic sky cubemap, as core/env_map.py's atlas of GGX-prefiltered
octahedral levels (env_map_frag.glsl): the Firmament sky as glossy rays see it (no disks), its
lower half the ground lit by the sun and the sky (the tables' ground radiance), redrawn when the
sky changes. The lit passes take their specular reflection of the world from it (split sum with
the BRDF table); diffuse stays the sky's SH. Without the Firmament world it writes nothing usable
(`SkyEnv.valid` False) and the lit passes keep the SH. Writes `sky_env`."""
import dataclasses

import numpy as np

from .. import shaders
from ..frame_graph import Bindings, RenderPass
from ..resources import SKY, compose, pack_sky_data, uniform_buffer
from ....core import env_map, sky_lut

ENV_DESC = compose("firmament_sky_env", None, "env_map_frag.glsl", (SKY,))


@dataclasses.dataclass
class SkyEnv:
    bindings: Bindings
    valid: bool


class SkyEnvPass(RenderPass):
    name = "sky_env"
    reads = ("scene", "gpu_scene")
    writes = ("sky_env",)

    def __init__(self):
        self.atlas = self.fb = None
        self.key = None
        self.redraws = 0

    def sync_target(self, frame):
        return self.fb

    def run(self, frame):
        import gpu
        gpu_scene = frame.read("gpu_scene")
        env = frame.read("scene").environment
        if self.atlas is None:
            self.atlas = gpu.types.GPUTexture(env_map.ATLAS_SIZE, format="RGBA32F")
            self.fb = gpu.types.GPUFrameBuffer(color_slots=(self.atlas,))
        if env is None or env.sky_frame is None:
            frame.write("sky_env", SkyEnv(Bindings(samplers={"env_atlas": gpu_scene.black()}), False))
            return
        words = pack_sky_data(env.sky_frame, sky_lut.SUN_COUNT)
        key = (id(env.luts), words.tobytes())
        if key != self.key:
            with self.fb.bind():
                shaders.draw_fullscreen(shaders.load_shader(ENV_DESC), gpu_scene.sky_textures(env), None,
                                        {"sky_data": uniform_buffer(words)})
            self.key = key
            self.redraws += 1
        frame.write("sky_env", SkyEnv(Bindings(samplers={"env_atlas": self.atlas}), True))

    def read_atlas(self):
        """The atlas as (H, W, 3) numpy, row 0 at the bottom (tests)."""
        w, h = env_map.ATLAS_SIZE
        with self.fb.bind():
            buf = self.fb.read_color(0, 0, w, h, 4, 0, "FLOAT")
        return np.frombuffer(buf, np.float32).reshape(h, w, 4)[..., :3].copy()
