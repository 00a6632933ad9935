"""deferred: the G-buffer lit into the HDR target (GGX / Schlick-Smith / Schlick + Lambert,
brdf_lib.glsl; sun cascades, clustered local lights, the sky's SH); the sky where nothing was
drawn. Reads `gbuffer`, `lights`, `light_params`, `shadow_maps`, `probes` (the probe grids),
`ssr` (the screen-space reflections over the world's, shading_lib's SSR hook), `ao` (the AO pass's
`ao_tx`, which shading_lib's AO hook multiplies into the world's diffuse light: SHADING_AO_TX);
writes `hdr`."""

from .. import shaders
from ..frame_graph import Bindings, RenderPass
from ..resources import LIGHTING, ResourceGroup, compose, frame_block
from .aux import GBUFFER_INPUT
from .ssr import SSR_INPUT

DEBUG_VIEWS = {"NONE": 0, "LIGHT_COUNT": 1, "CASCADES": 2, "SSR": 3, "AO": 4, "PROBES": 5}

AO_INPUT = ResourceGroup("ao_input", samplers=(("FLOAT_2D", "ao_tx"),), defines=(("SHADING_AO_TX", "ao_tx"),))

DEFERRED_DESC = compose("firmament_deferred", None, "deferred_frag.glsl", (GBUFFER_INPUT, LIGHTING, SSR_INPUT, AO_INPUT))


class DeferredPass(RenderPass):
    name = "deferred"
    reads = ("gbuffer", "ao", "lights", "light_params", "shadow_maps", "sky_env", "cloud_shadow", "probes", "reflections", "ssr", "targets",
             "settings", "camera")
    writes = ("hdr",)

    def run(self, frame):
        t = frame.read("targets")
        settings = frame.read("settings")
        shader = shaders.load_shader(DEFERRED_DESC)
        sky_env = frame.read("sky_env")
        b = Bindings.merged(frame.read("gbuffer"), frame.read("lights"), frame.read("shadow_maps"), sky_env.bindings,
                            frame.read("cloud_shadow"), frame.read("probes"), frame.read("reflections"),
                            frame.read("ssr"), frame.read("ao"))
        block = frame_block(frame, frame.read("light_params"), debug=DEBUG_VIEWS.get(settings.debug_view, 0),
                            transparent=int(settings.film_transparent), env=sky_env)
        with t.lit_fb.bind():
            shaders.draw_fullscreen(shader, b.samplers, b.uniforms, dict(b.buffers, frame_data=block))
        frame.write("hdr", t.hdr)
