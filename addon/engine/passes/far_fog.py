"""far_fog: the talk's far fog ("use different system for distant fog"; core.far_fog, twin
far_fog_lib.glsl): every pixel, the sky included, seen through the weather's VOLLIGHT_FARFOG_* fog in
closed form, colour T + L_c (1 - T), L_c from addon.far_fog.state (the light Cycles' and EEVEE's
far-fog volume emits). With the camera's clip end nearer than the fog's end the sky is drawn without
it, as Cycles and EEVEE draw it (the Fog Parameters panel warns). Runs after the aerial perspective (the far fog is the nearer medium of the
two there: the air's in-scatter behind it is dimmed by it) and before the froxel fog (which lies in
front of it: the far fog starts at its start distance, the froxels' range is 100 m). Off (nothing
drawn) while the weather's far fog is off or too thin to see (core.far_fog.visible). Reads `hdr`, `gbuffer`; writes `hdr` (a second target)."""
from .. import shaders
from ..frame_graph import RenderPass
from ..resources import ResourceGroup, compose, frame_block
from ....core import far_fog as core_far_fog

FAR_FOG_PUSH = (("VEC4", "u_ff0"), ("VEC4", "u_ff1"), ("VEC4", "u_ff_colour"))
FAR_FOG_DESC = compose("firmament_far_fog", None, "far_fog_frag.glsl",
                       (ResourceGroup("far_fog", samplers=(("FLOAT_2D", "hdr_tx"), ("DEPTH_2D", "depth_tx")),
                                      uniform_bufs=(("FrameData", "frame_data"),), typedef="engine_blocks_lib.glsl",
                                      push_constants=FAR_FOG_PUSH),))


def push_constants(params, colour, camera_z, sky_clipped=False):
    """The pass's push constants for core.far_fog.FarFogParams `params` seen from camera_z; sky_clipped:
    the camera's clip end is nearer than the fog's end, and the sky is drawn without the fog (as
    Cycles draws it: its camera rays end at the clip end, and one that ends unhit is not integrated)."""
    return {"u_ff0": (params.sigma0, params.height_rate, params.bottom(camera_z), params.distance_decay),
            "u_ff1": (params.depth_rate, params.znear, params.zfar, 1.0 if sky_clipped else 0.0),
            "u_ff_colour": (float(colour[0]), float(colour[1]), float(colour[2]), 0.0)}


class FarFogPass(RenderPass):
    name = "far_fog"
    reads = ("hdr", "gbuffer", "scene", "targets", "camera")
    writes = ("hdr",)

    def __init__(self):
        self.state = None          # the last frame's (params, L_c) or None (tests)

    def run(self, frame):
        hdr = frame.read("hdr")
        env = frame.read("scene").environment
        self.state = env.far_fog if env is not None else None
        if self.state is None:
            frame.write("hdr", hdr)
            return
        params, colour = self.state
        camera = frame.read("camera")
        if not core_far_fog.visible(params, camera_z(camera)):     # as Cycles and EEVEE (addon.far_fog)
            self.state = None
            frame.write("hdr", hdr)
            return
        target, fb = frame.read("targets").second_hdr()
        with fb.bind():
            shaders.draw_fullscreen(shaders.load_shader(FAR_FOG_DESC),
                                    {"hdr_tx": hdr, "depth_tx": frame.read("gbuffer").samplers["depth_tx"]},
                                    push_constants(params, colour, camera_z(camera), camera.far < params.zfar),
                                    {"frame_data": frame_block(frame)})
        frame.write("hdr", target)


def camera_z(camera):
    """The camera's height (world z) from the frame's camera."""
    return float(camera.position[2])
