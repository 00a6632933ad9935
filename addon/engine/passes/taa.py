"""taa: jittered frames + history: exact accumulation while nothing moves, reprojection and
neighbourhood clipping while the camera moves (core.taa); reads `hdr`, writes `history`."""
from .. import shaders
from ..frame_graph import RenderPass
from ..resources import ResourceGroup, compose

TAA_DESC = compose("firmament_taa", None, "taa_frag.glsl", (ResourceGroup(
    "taa", samplers=(("FLOAT_2D", "current_tx"), ("FLOAT_2D", "history_tx"), ("DEPTH_2D", "depth_tx")),
    push_constants=(("MAT4", "u_reproject"), ("FLOAT", "u_alpha"), ("INT", "u_clip"))),))


class TAAPass(RenderPass):
    name = "taa"
    reads = ("hdr", "gbuffer", "targets")
    writes = ("history",)

    def sync_target(self, frame):
        return frame.targets.history_fb[frame.targets.current]

    def run(self, frame):
        t = frame.read("targets")
        shader = shaders.load_shader(TAA_DESC)
        src = t.history[t.current]
        dst = 1 - t.current
        with t.history_fb[dst].bind():
            shaders.draw_fullscreen(shader, {"current_tx": frame.read("hdr"), "history_tx": src,
                                             "depth_tx": frame.read("gbuffer").samplers["depth_tx"]},
                                    {"u_reproject": frame.reproject, "u_alpha": frame.alpha, "u_clip": int(frame.clip)})
        t.current = dst
        frame.write("history", t.history[dst])
