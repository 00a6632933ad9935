"""aerial: the talk's aerial perspective on every drawn pixel: Beer's-law transmittance and the
fitted LUT in-scatter over the distance from the camera (core.aerial, sky_lut_lib.glsl's
aerial_perspective), following the weather's haziness like the sky, exposed like it. Active with
the rig's world and its Aerial Perspective setting (the box of air Cycles and EEVEE render). The
forward pass's surfaces are drawn first: the air in front of glass is applied at the depth behind
it (the forward pass writes no depth). Reads `hdr`, `gbuffer`; writes `hdr` (a second target)."""
import numpy as np

from .. import shaders
from ..frame_graph import RenderPass
from ..gpu_scene import float_texture
from ..resources import FRAME, SKY, ResourceGroup, compose, frame_block, pack_sky_data, uniform_buffer
from ....core import sky_lut

AERIAL_DESC = compose("firmament_aerial", None, "aerial_frag.glsl",
                      (SKY, ResourceGroup("aerial", samplers=(("FLOAT_2D", "ap_table"), ("FLOAT_2D", "hdr_tx"),
                                                              ("DEPTH_2D", "depth_tx"))), FRAME))


class AerialPass(RenderPass):
    name = "aerial"
    reads = ("hdr", "gbuffer", "scene", "targets", "gpu_scene", "camera")
    writes = ("hdr",)

    def __init__(self):
        self.table = None          # (ap array identity, texture)

    def run(self, frame):
        hdr = frame.read("hdr")
        env = frame.read("scene").environment
        if env is None or env.sky_frame is None or not env.aerial or env.ap_table is None:
            frame.write("hdr", hdr)
            return
        t = frame.read("targets")
        if self.table is None or self.table[0] is not env.ap_table:
            a = np.asarray(env.ap_table, np.float32)
            self.table = (env.ap_table, float_texture(np.concatenate([a, np.ones(a.shape[:2] + (1,), np.float32)], -1)))
        gpu_scene = frame.read("gpu_scene")
        samplers = dict(gpu_scene.sky_textures(env), ap_table=self.table[1], hdr_tx=hdr,
                        depth_tx=frame.read("gbuffer").samplers["depth_tx"])
        target, fb = t.second_hdr()
        with fb.bind():
            shaders.draw_fullscreen(shaders.load_shader(AERIAL_DESC), samplers, None,
                                    {"sky_data": uniform_buffer(pack_sky_data(env.sky_frame, sky_lut.SUN_COUNT)),
                                     "frame_data": frame_block(frame)})
        frame.write("hdr", target)
