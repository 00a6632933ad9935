"""aux: final renders only: Depth (view-axis distance, 1e10 for the sky like Cycles), world Normal
and Diffuse Color (the diffuse lobe's weight, aux_frag.glsl) for the render result, from the
unjittered first frame; writes `aux` (its targets)."""
from .. import shaders
from ..frame_graph import RenderPass, Bindings
from ..resources import FRAME, ResourceGroup, compose, frame_block

GBUFFER_INPUT = ResourceGroup("gbuffer_input", samplers=(("FLOAT_2D", "gb0_tx"), ("FLOAT_2D", "gb1_tx"),
                                                         ("FLOAT_2D", "gb2_tx"), ("DEPTH_2D", "depth_tx")))
AUX_DESC = compose(
    "firmament_aux", None, "aux_frag.glsl",
    (GBUFFER_INPUT, ResourceGroup("aux", samplers=(("FLOAT_2D", "dfg_lut"),)), FRAME),
    fragment_out=((0, "VEC4", "out_depth"), (1, "VEC4", "out_normal"), (2, "VEC4", "out_albedo")))


class AuxPass(RenderPass):
    name = "aux"
    reads = ("gbuffer", "targets", "gpu_scene", "camera")
    writes = ("aux",)

    def sync_target(self, frame):
        return frame.targets.aux_targets()[1] if frame.with_aux else None

    def run(self, frame):
        if not frame.with_aux:
            return
        t = frame.read("targets")
        tex, fb = t.aux_targets()
        shader = shaders.load_shader(AUX_DESC)
        with fb.bind():
            shaders.draw_fullscreen(shader, dict(frame.read("gbuffer").samplers, dfg_lut=frame.read("gpu_scene").dfg_lut()),
                                    None, {"frame_data": frame_block(frame)})
        frame.write("aux", Bindings(samplers={"depth": tex[0], "normal": tex[1], "albedo": tex[2]}))
