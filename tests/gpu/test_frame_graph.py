"""The frame graph's contract: passes declare what they read and write, assembly rejects a pass
that reads what nothing before it writes (naming it), `insert_after` adds a pass that then runs
in its place, and a pass cannot read or write a resource it did not declare."""
import os

import bpy
import gpu
import numpy as np
import pytest

import engine_scenes as es
import harness

from bl_ext.user_default.firmament.addon.engine import frame_graph, pipeline, sync
from bl_ext.user_default.firmament.addon.engine.passes import default_passes

GLSL_TEST_DIR = os.path.join(os.path.dirname(os.path.abspath(__file__)), "glsl")


def _data(width=48, height=32):
    scene = es.shadow_scene(harness.new_scene(), width, height)
    depsgraph = bpy.context.evaluated_depsgraph_get()
    cam = sync.camera_from_object(scene.camera.evaluated_get(depsgraph), depsgraph, width, height)
    return sync.SceneSync().sync(depsgraph, cam)


class Probe(frame_graph.RenderPass):
    """A pass that reads the lit HDR target, records what it saw and passes the target on."""

    def __init__(self, name="probe", reads=("hdr",), writes=("hdr",), sneak=None):
        self.name, self.reads, self.writes, self.sneak = name, reads, writes, sneak
        self.seen = []

    def sync_target(self, frame):
        return None

    def run(self, frame):
        if self.sneak:
            frame.read(self.sneak)
        hdr = frame.read(self.reads[0])
        self.seen.append(hdr)
        frame.write(self.writes[0], hdr)


def test_default_passes_assemble_and_every_read_has_a_writer():
    passes = frame_graph.assemble(default_passes())
    written = set(frame_graph.FRAME_INPUTS)
    for p in passes:
        assert set(p.reads) <= written, p.name
        assert p.writes, p.name
        written.update(p.writes)
    assert [p.name for p in passes] == ["shadows", "gbuffer", "aux", "cull", "clouds", "sky_env", "probes", "reflections", "ssr", "ao",
                                        "deferred", "sky",
                                        "forward", "aerial", "far_fog", "fog", "taa"]


def test_a_read_nothing_writes_fails_at_assembly_with_the_pass_name():
    fog = Probe("fog", reads=("froxels",), writes=("hdr",))
    with pytest.raises(frame_graph.PassContractError, match=r"'fog' reads 'froxels'"):
        frame_graph.assemble(default_passes()[:5] + [fog])
    # reading the HDR target before the deferred pass wrote it is the same error
    early = Probe("early")
    pipe = pipeline.Pipeline(pipeline.Settings(taa=False))
    before = [p.name for p in pipe.passes]
    with pytest.raises(frame_graph.PassContractError, match=r"'early' reads 'hdr'"):
        pipe.insert_after("gbuffer", early)
    assert [p.name for p in pipe.passes] == before        # nothing changed
    with pytest.raises(frame_graph.PassContractError, match="two passes"):
        pipe.insert_after("deferred", Probe("taa"))


def test_insert_after_runs_the_pass_in_its_place():
    data = _data()
    pipe = pipeline.Pipeline(pipeline.Settings(taa=False))
    probe = Probe()
    pipe.insert_after("deferred", probe)
    assert [p.name for p in pipe.passes].index("probe") == [p.name for p in pipe.passes].index("deferred") + 1
    pipe.render_frame(data, 48, 32)
    assert probe.seen == [pipe.targets.hdr]
    # the image is what the pipeline draws without it
    plain = pipeline.Pipeline(pipeline.Settings(taa=False))
    plain.render_frame(data, 48, 32)
    assert np.array_equal(pipe.read_output(), plain.read_output())


def test_undeclared_reads_and_writes_fail_while_the_pass_runs():
    data = _data()
    pipe = pipeline.Pipeline(pipeline.Settings(taa=False))
    pipe.insert_after("deferred", Probe("sneaky", sneak="gbuffer"))
    with pytest.raises(frame_graph.PassContractError, match=r"'sneaky' reads 'gbuffer' without declaring it"):
        pipe.render_frame(data, 48, 32)
    pipe = pipeline.Pipeline(pipeline.Settings(taa=False))
    pipe.insert_after("deferred", Probe("writer", writes=("hdr",)))
    pipe.passes[-1].writes = ()       # taa now writes nothing it declared
    with pytest.raises(frame_graph.PassContractError, match=r"'taa' writes 'history' without declaring it"):
        pipe.render_frame(data, 48, 32)


def test_frame_state_declares_every_field_the_passes_use():
    data = _data()
    pipe = pipeline.Pipeline(pipeline.Settings(taa=False))
    pipe.render_frame(data, 48, 32)
    frame = pipe.frame
    declared = {f.name for f in frame_graph.dataclasses.fields(frame)}
    assert set(vars(frame)) == declared                    # nothing attached at run time
    assert {"shadow_maps", "gbuffer", "lights", "clusters", "hdr", "history"} <= set(frame.resources)


# --- shader resources ---------------------------------------------------------------------------

PUSH_BYTES = {"MAT4": 64, "MAT3": 48, "VEC4": 16, "VEC3": 12, "VEC2": 8, "FLOAT": 4, "INT": 4, "IVEC4": 16}
# the cloud shadow (cloud_shadow_tx) is in since the clouds issue, the probe grids (a storage buffer,
# probe_buf), the deferred pass's ssr_tx and ao_tx (the forward pass has neither) and the reflection
# probes (refl_atlas) since the GI issue
FUTURE_LIGHTING_INPUTS = ("fog_volume",)
MAX_FRAGMENT_STORAGE_BLOCKS = 8      # what OpenGL 4.3+ guarantees (GL_MAX_FRAGMENT_SHADER_STORAGE_BLOCKS)


def _engine_descs():
    from bl_ext.user_default.firmament.addon.engine.passes import ao, aux, deferred, forward, gbuffer, shadows, ssr, taa
    return {name: getattr(mod, name) for mod in (ao, aux, deferred, forward, gbuffer, shadows, ssr, taa)
            for name in dir(mod) if name.endswith("_DESC")}


def test_lighting_shaders_have_room_for_six_more_inputs():
    """OpenGL guarantees 16 samplers per fragment stage; the lit shaders must leave room for the
    probe grids, reflection probes, AO, cloud shadow, fog volume and SSR of the next issues (the
    cloud shadow and the AO are bound now: `cloud_shadow_tx`, the deferred pass's `ao_tx`)."""
    from bl_ext.user_default.firmament.addon.engine import resources
    descs = _engine_descs()
    for name in ("DEFERRED_DESC", "FORWARD_DESC"):
        used = resources.sampler_count(descs[name])
        assert used + len(FUTURE_LIGHTING_INPUTS) <= resources.MAX_SAMPLERS, (name, used)
    assert gpu.capabilities.max_textures_frag_get() >= resources.MAX_SAMPLERS
    # the per-light data are storage buffers, the per-frame and per-material data uniform blocks
    lighting = {row[2] for row in descs["FORWARD_DESC"].storage_bufs}
    assert {"lights_buf[]", "ies_buf[]", "cluster_grid_buf[]", "cluster_items_buf[]", "shadow_buf[]",
            "probe_buf[]"} <= lighting
    for name in ("DEFERRED_DESC", "FORWARD_DESC"):
        assert len(descs[name].storage_bufs) <= MAX_FRAGMENT_STORAGE_BLOCKS, (name, descs[name].storage_bufs)
    assert "cloud_shadow_tx" in {row[2] for row in descs["FORWARD_DESC"].samplers}
    assert "refl_atlas" in {row[2] for row in descs["FORWARD_DESC"].samplers}
    assert "ao_tx" in {row[2] for row in descs["DEFERRED_DESC"].samplers}
    assert {row[2] for row in descs["FORWARD_DESC"].uniform_bufs} == {"frame_data", "material_data"}


def test_no_shader_needs_more_push_constants_than_every_backend_has():
    """128 bytes is the minimum Blender's backends support; above it Blender warns "Consider using
    UBO" at compile time (the engine's shaders reached 280 bytes)."""
    from bl_ext.user_default.firmament.addon.engine import shaders
    for name, desc in _engine_descs().items():
        size = sum(PUSH_BYTES[row[0]] * (row[2] if len(row) > 2 and row[2] else 1) for row in desc.push_constants)
        assert size <= 128, (name, size)
        shaders.clear_cache()
        with shaders.capture_output() as captured:
            shaders.load_shader(desc)
        assert "Consider using UBO" not in captured.text, name


def test_compose_numbers_slots_and_turns_features_into_defines():
    from bl_ext.user_default.firmament.addon.engine import resources
    a = resources.ResourceGroup("a", samplers=(("FLOAT_2D", "x"), ("FLOAT_2D", "y")),
                                storage_bufs=(("vec4", "p[]"),))
    b = resources.ResourceGroup("b", samplers=(("DEPTH_2D", "z"),), storage_bufs=(("float", "q[]"),),
                                defines=(("N", 3),))
    desc = resources.compose("t", None, "taa_frag.glsl", (a, b), features=("fog",))
    assert desc.samplers == ((0, "FLOAT_2D", "x"), (1, "FLOAT_2D", "y"), (2, "DEPTH_2D", "z"))
    assert [row[:3] for row in desc.storage_bufs] == [(0, "vec4", "p[]"), (1, "float", "q[]")]
    assert ("N", 3) in desc.defines and ("FEATURE_FOG", 1) in desc.defines
    with pytest.raises(ValueError, match="two groups"):
        resources.compose("t", None, "taa_frag.glsl", (a, a))


def test_frame_data_layout_matches_the_glsl_block():
    """pack_frame_data's words read back in a shader as the FrameData fields (std140)."""
    from bl_ext.user_default.firmament.addon.engine import resources, shaders
    desc = shaders.ShaderDesc(
        name="frame_data_probe", vertex="fullscreen_vert.glsl", fragment="frame_data_probe_frag.glsl",
        include_dirs=(GLSL_TEST_DIR,), vertex_in=shaders.FULLSCREEN_VERTEX_IN, interface=shaders.FULLSCREEN_INTERFACE,
        uniform_bufs=((0, "FrameData", "frame_data"),), typedef_source="engine_blocks_lib.glsl",
        fragment_out=((0, "VEC4", "out_color"),))
    rng = np.random.default_rng(3)
    view = np.linalg.qr(rng.normal(size=(3, 3)))[0]
    v = np.eye(4)
    v[:3, :3], v[:3, 3] = view, rng.normal(size=3)
    inv_proj = rng.normal(size=(4, 4))
    words = resources.pack_frame_data(v, inv_proj, (32, 5, 4, 32), (0.1, 100, 6.9, 0.0), (1, 2, 3, 4),
                                      (0.1, 0.2, 0.3, 0.4), 2, 1, 0, 3, 1)
    target = gpu.types.GPUTexture((8, 1), format="RGBA32F")
    fb = gpu.types.GPUFrameBuffer(color_slots=(target,))
    block = resources.uniform_buffer(words)        # alive until the pixels are read back
    with fb.bind():
        shaders.draw_fullscreen(shaders.load_shader(desc), None, None, {"frame_data": block})
        got = np.frombuffer(fb.read_color(0, 0, 8, 1, 4, 0, "FLOAT"), np.float32).reshape(8, 4)
    del block
    inv_view = np.linalg.inv(v)
    np.testing.assert_allclose(got[0], v[:, 1], rtol=1e-6, atol=1e-6)           # view column 1
    np.testing.assert_allclose(got[1], inv_view[:, 3], rtol=1e-6, atol=1e-6)    # camera position
    np.testing.assert_allclose(got[2], inv_proj[:, 2], rtol=1e-6, atol=1e-6)
    np.testing.assert_allclose(got[3], (32, 5, 4, 32))
    np.testing.assert_allclose(got[4], (0.1, 100, 6.9, 0.0), rtol=1e-6)
    np.testing.assert_allclose(got[5], (0.1, 0.2, 0.3, 0.4), rtol=1e-6)
    np.testing.assert_allclose(got[6], (2, 1, 0, 3))
    np.testing.assert_allclose(got[7], (1, 0, 0, 0))
