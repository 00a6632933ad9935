"""deferred: the G-buffer lit into the HDR target (GGX / Schlick-Smith / Schlick + Lambert,
brdf_lib.glsl; sun cascades, clustered local lights, the sky's SH); the sky where nothing was
drawn. Reads `gbuffer`, `lights`, `shadow_maps`; writes `hdr`."""
import numpy as np

from .. import shaders
from ..frame_graph import Bindings, RenderPass
from ..resources import LIGHTING, VIEW, ResourceGroup, compose
from .aux import GBUFFER_INPUT

DEBUG_VIEWS = {"NONE": 0, "LIGHT_COUNT": 1, "CASCADES": 2}

DEFERRED_DESC = compose(
    "firmament_deferred", None, "deferred_frag.glsl",
    (GBUFFER_INPUT, LIGHTING, ResourceGroup("deferred", push_constants=(
        ("MAT4", "u_inv_proj"), ("INT", "u_debug"), ("INT", "u_transparent"))), VIEW))


def view_uniforms(frame):
    """The VIEW group's values for this frame's camera."""
    inv_view = np.linalg.inv(frame.view)
    return {"u_inv_view": inv_view, "u_cam_pos": tuple(inv_view[:3, 3]), "u_ortho": int(frame.camera.ortho)}


class DeferredPass(RenderPass):
    name = "deferred"
    reads = ("gbuffer", "lights", "shadow_maps", "targets", "settings", "camera")
    writes = ("hdr",)

    def run(self, frame):
        t = frame.read("targets")
        settings = frame.read("settings")
        shader = shaders.load_shader(DEFERRED_DESC)
        b = Bindings.merged(frame.read("gbuffer"), frame.read("lights"), frame.read("shadow_maps"))
        uniforms = dict(b.uniforms, u_inv_proj=np.linalg.inv(frame.proj_jittered),
                        u_debug=DEBUG_VIEWS.get(settings.debug_view, 0),
                        u_transparent=int(settings.film_transparent), **view_uniforms(frame))
        with t.lit_fb.bind():
            shaders.draw_fullscreen(shader, b.samplers, uniforms)
        frame.write("hdr", t.hdr)
