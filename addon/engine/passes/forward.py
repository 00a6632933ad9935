"""forward: alpha-blended and transmissive materials over the HDR target, with the deferred
pass's lighting code (shading_lib.glsl). Reads `hdr`, `lights`, `light_params`, `shadow_maps`;
writes `hdr`."""
from ..frame_graph import Bindings, RenderPass
from ..gpu_scene import draw_instances
from ..resources import GEOMETRY, LIGHTING, MATERIAL, compose, frame_block

FORWARD_DESC = compose("firmament_forward", "geometry_vert.glsl", "forward_frag.glsl", (GEOMETRY, MATERIAL, LIGHTING),
                       fragment_out=((0, "VEC4", "out_color"),))


class ForwardPass(RenderPass):
    name = "forward"
    reads = ("hdr", "lights", "light_params", "shadow_maps", "sky_env", "cloud_shadow", "probes", "reflections", "scene", "targets", "gpu_scene", "camera")
    writes = ("hdr",)

    def run(self, frame):
        import gpu
        scene = frame.read("scene")
        hdr = frame.read("hdr")
        if any(m.forward for m in scene.materials.values()):
            t = frame.read("targets")
            sky_env = frame.read("sky_env")
            block = frame_block(frame, frame.read("light_params"), env=sky_env)
            lighting = Bindings.merged(frame.read("lights"), frame.read("shadow_maps"), sky_env.bindings,
                                       frame.read("cloud_shadow"), frame.read("probes"), frame.read("reflections"), Bindings(buffers={"frame_data": block}))
            with t.hdr_fb.bind():
                gpu.state.depth_test_set("LESS_EQUAL")
                gpu.state.depth_mask_set(False)
                gpu.state.blend_set("ALPHA_PREMULT")
                draw_instances(scene, frame.read("gpu_scene"), FORWARD_DESC, frame.proj_jittered @ frame.view,
                               lambda mat: mat.forward, extra=lighting)
                gpu.state.blend_set("NONE")
                gpu.state.depth_test_set("NONE")
        frame.write("hdr", hdr)
