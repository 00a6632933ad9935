"""The frame graph's contract: passes declare what they read and write, assembly rejects a pass
that reads what nothing before it writes (naming it), `insert_after` adds a pass that then runs
in its place, and a pass cannot read or write a resource it did not declare."""
import bpy
import numpy as np
import pytest

import engine_scenes as es
import harness

from bl_ext.user_default.firmament.addon.engine import frame_graph, pipeline, sync
from bl_ext.user_default.firmament.addon.engine.passes import default_passes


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
    assert [p.name for p in passes] == ["shadows", "gbuffer", "aux", "cull", "deferred", "forward", "taa"]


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
