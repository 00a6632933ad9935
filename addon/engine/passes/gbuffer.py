"""gbuffer: opaque and alpha-clipped materials -> 3 RGBA16F targets + depth (gbuffer_lib.glsl);
writes `gbuffer` (the three targets and the depth as samplers)."""
from ..frame_graph import Bindings, RenderPass
from ..gpu_scene import draw_instances
from ..resources import GEOMETRY, MATERIAL, compose

GBUFFER_DESC = compose("firmament_gbuffer", "geometry_vert.glsl", "gbuffer_frag.glsl", (GEOMETRY, MATERIAL),
                       fragment_out=((0, "VEC4", "out_gb0"), (1, "VEC4", "out_gb1"), (2, "VEC4", "out_gb2")))


class GBufferPass(RenderPass):
    name = "gbuffer"
    reads = ("scene", "targets", "gpu_scene")
    writes = ("gbuffer",)

    def sync_target(self, frame):
        return frame.targets.gbuffer_fb

    def run(self, frame):
        import gpu
        t = frame.read("targets")
        scene, gpu_scene = frame.read("scene"), frame.read("gpu_scene")
        view_proj = frame.proj_jittered @ frame.view
        with t.gbuffer_fb.bind():
            t.gbuffer_fb.clear(color=(0.0, 0.0, 0.0, 0.0), depth=1.0)
            gpu.state.depth_test_set("LESS_EQUAL")
            gpu.state.depth_mask_set(True)
            for cull in (False, True):
                gpu.state.face_culling_set("BACK" if cull else "NONE")
                draw_instances(scene, gpu_scene, GBUFFER_DESC, view_proj,
                               lambda mat, cull=cull: not mat.forward and mat.backface_culling == cull)
            gpu.state.face_culling_set("NONE")
            gpu.state.depth_test_set("NONE")
            gpu.state.depth_mask_set(False)
        frame.write("gbuffer", Bindings(samplers={"gb0_tx": t.gb[0], "gb1_tx": t.gb[1], "gb2_tx": t.gb[2],
                                                  "depth_tx": t.depth}))
