"""sky: the Firmament sky per pixel where nothing was drawn (the talk's "Sky": the fitted LUT sky,
overcast, the night sky's glow, the limb-darkened sun, the moon with its phase, the stars and the
Milky Way turned by sidereal time), the same function as the world node group and its numpy twin
core.sky.sky_radiance (sky_lib.glsl), in the same exposed units. Without the Firmament world (or
with Film > Transparent) the deferred pass's background stays. Reads `hdr`, `gbuffer`; writes
`hdr`. Seen through the clouds' dome (`clouds`)."""
from .. import shaders
from ..frame_graph import RenderPass
from ..resources import FRAME, SKY, ResourceGroup, compose, frame_block, pack_sky_data, uniform_buffer
from ....core import sky_lut
from .clouds import CLOUD_DOME

SKY_DESC = compose("firmament_sky", None, "sky_frag.glsl",
                   (SKY, ResourceGroup("depth", samplers=(("DEPTH_2D", "depth_tx"),)), FRAME, CLOUD_DOME))


class SkyPass(RenderPass):
    name = "sky"
    reads = ("hdr", "gbuffer", "scene", "targets", "gpu_scene", "settings", "camera", "clouds")
    writes = ("hdr",)


    def run(self, frame):
        hdr = frame.read("hdr")
        env = frame.read("scene").environment
        settings = frame.read("settings")
        if env is None or env.sky_frame is None or settings.film_transparent:
            frame.write("hdr", hdr)
            return
        t = frame.read("targets")
        clouds = frame.read("clouds").bindings
        samplers = dict(frame.read("gpu_scene").sky_textures(env), depth_tx=frame.read("gbuffer").samplers["depth_tx"],
                        **clouds.samplers)
        buffers = {"sky_data": uniform_buffer(pack_sky_data(env.sky_frame, sky_lut.SUN_COUNT)),
                   "frame_data": frame_block(frame)}
        with t.lit_fb.bind():
            shaders.draw_fullscreen(shaders.load_shader(SKY_DESC), samplers, dict(clouds.uniforms), buffers)
        frame.write("hdr", hdr)
