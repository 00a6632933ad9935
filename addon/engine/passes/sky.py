"""sky: the Firmament sky per pixel where nothing was drawn (the talk's "Sky": the fitted LUT sky,
overcast, the night sky's glow, the limb-darkened sun, the moon with its phase, the stars and the
Milky Way turned by sidereal time), the same function as the world node group and its numpy twin
core.sky.sky_radiance (sky_lib.glsl), in the same exposed units. Without the Firmament world (or
with Film > Transparent) the deferred pass's background stays. Reads `hdr`, `gbuffer`; writes
`hdr`."""
import numpy as np

from .. import shaders
from ..frame_graph import RenderPass
from ..gpu_scene import float_texture
from ..resources import FRAME, SKY, ResourceGroup, compose, frame_block, pack_sky_data, uniform_buffer
from ....core import sky_lut

# the depth sampler after the tables: a DEPTH_2D sampler in slot 0 reads the wrong texture on
# Blender 5.3 (its uniform_sampler bug, docs/blender-5.3-notes.md), as the deferred pass found
SKY_DESC = compose("firmament_sky", None, "sky_frag.glsl",
                   (SKY, ResourceGroup("depth", samplers=(("DEPTH_2D", "depth_tx"),)), FRAME))


def _rgba(table):
    t = np.asarray(table, np.float32)
    return float_texture(np.concatenate([t, np.ones(t.shape[:2] + (1,), np.float32)], -1))


class SkyPass(RenderPass):
    name = "sky"
    reads = ("hdr", "gbuffer", "scene", "targets", "gpu_scene", "settings", "camera")
    writes = ("hdr",)

    def __init__(self):
        self.tables = None           # (the SkyLuts, {sampler: texture})
        self.stars = None            # (image name, texture)

    def _textures(self, env, gpu_scene):
        if self.tables is None or self.tables[0] is not env.luts:
            luts = env.luts
            self.tables = (luts, {"lut_r": _rgba(luts.rayleigh), "lut_m": _rgba(luts.mie),
                                  "lut_t": _rgba(luts.twilight)})
        star = gpu_scene.image_texture(env.star_image) if env.star_image is not None else gpu_scene.black()
        return dict(self.tables[1], star_map=star)

    def run(self, frame):
        hdr = frame.read("hdr")
        env = frame.read("scene").environment
        settings = frame.read("settings")
        if env is None or env.sky_frame is None or settings.film_transparent:
            frame.write("hdr", hdr)
            return
        t = frame.read("targets")
        samplers = dict(self._textures(env, frame.read("gpu_scene")), depth_tx=frame.read("gbuffer").samplers["depth_tx"])
        buffers = {"sky_data": uniform_buffer(pack_sky_data(env.sky_frame, sky_lut.SUN_COUNT)),
                   "frame_data": frame_block(frame)}
        with t.lit_fb.bind():
            shaders.draw_fullscreen(shaders.load_shader(SKY_DESC), samplers, None, buffers)
        frame.write("hdr", hdr)
