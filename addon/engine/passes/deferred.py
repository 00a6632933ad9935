"""deferred: the G-buffer lit into the HDR target (GGX / Schlick-Smith / Schlick + Lambert,
brdf_lib.glsl; sun cascades, clustered local lights, the sky's SH); the sky where nothing was
drawn. Reads `gbuffer`, `lights`, `light_params`, `shadow_maps`, `ssr` (the screen-space
reflections over the world's, shading_lib's SSR hook); writes `hdr`."""

from .. import shaders
from ..frame_graph import Bindings, RenderPass
from ..resources import LIGHTING, compose, frame_block
from .aux import GBUFFER_INPUT
from .ssr import SSR_INPUT

DEBUG_VIEWS = {"NONE": 0, "LIGHT_COUNT": 1, "CASCADES": 2, "SSR": 3}

DEFERRED_DESC = compose("firmament_deferred", None, "deferred_frag.glsl", (GBUFFER_INPUT, LIGHTING, SSR_INPUT))


class DeferredPass(RenderPass):
    name = "deferred"
    reads = ("gbuffer", "lights", "light_params", "shadow_maps", "sky_env", "cloud_shadow", "probes", "ssr", "targets", "settings", "camera")
    writes = ("hdr",)

    def run(self, frame):
        t = frame.read("targets")
        settings = frame.read("settings")
        shader = shaders.load_shader(DEFERRED_DESC)
        sky_env = frame.read("sky_env")
        b = Bindings.merged(frame.read("gbuffer"), frame.read("lights"), frame.read("shadow_maps"), sky_env.bindings,
                            frame.read("cloud_shadow"), frame.read("probes"),
                            frame.read("ssr"))
        block = frame_block(frame, frame.read("light_params"), debug=DEBUG_VIEWS.get(settings.debug_view, 0),
                            transparent=int(settings.film_transparent), env=sky_env)
        with t.lit_fb.bind():
            shaders.draw_fullscreen(shader, b.samplers, b.uniforms, dict(b.buffers, frame_data=block))
        frame.write("hdr", t.hdr)
