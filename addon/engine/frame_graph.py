"""The frame graph: passes that declare the named resources they read and write.

A pass is a `RenderPass` with a `name`, `reads` and `writes` (resource names) and `run(frame)`.
`assemble(passes, inputs)` checks the contract before anything draws: every resource a pass reads
is an input of the frame or is written by a pass before it (an error names the pass and the
resource), names are unique. While a pass runs, `FrameState.read` / `write` hold it to its
declaration, so a pass cannot quietly reach into another: it gets what it declared, from whoever
wrote it.

Resource values are whatever the writer publishes; the lighting inputs are `Bindings` (samplers
and uniforms to bind), merged by the passes that read several of them.
"""
import dataclasses

import numpy as np

__all__ = ("PassContractError", "RenderPass", "Bindings", "FrameState", "assemble", "FRAME_INPUTS")

# What the pipeline provides before the first pass (FrameState fields, readable by any pass).
FRAME_INPUTS = ("scene", "targets", "gpu_scene", "settings", "camera", "scene_plan", "cascade_plan")


class PassContractError(Exception):
    """A pass reads a resource nothing before it writes, writes what it did not declare, etc."""


class RenderPass:
    """One step of the frame. Subclasses set `name`, `reads`, `writes` and implement `run`."""
    name = "pass"
    reads = ()
    writes = ()

    def run(self, frame):
        raise NotImplementedError

    def sync_target(self, frame):
        """The framebuffer whose one-texel read waits for this pass (profiling), or None."""
        return frame.targets.hdr_fb


@dataclasses.dataclass
class Bindings:
    """Shader inputs a pass publishes: sampler name -> texture, push constant name -> value,
    uniform / storage block name -> GPUUniformBuf / GPUStorageBuf."""
    samplers: dict = dataclasses.field(default_factory=dict)
    uniforms: dict = dataclasses.field(default_factory=dict)
    buffers: dict = dataclasses.field(default_factory=dict)

    @staticmethod
    def merged(*parts):
        out = Bindings()
        for p in parts:
            out.samplers.update(p.samplers)
            out.uniforms.update(p.uniforms)
            out.buffers.update(p.buffers)
        return out


def assemble(passes, inputs=FRAME_INPUTS):
    """Check the pass list's contract; returns the passes as a tuple.

    Raises PassContractError naming the first pass that reads what neither the frame's inputs
    nor an earlier pass provides, or whose name repeats."""
    available = set(inputs)
    names = set()
    for p in passes:
        if p.name in names:
            raise PassContractError(f"two passes are named {p.name!r}")
        names.add(p.name)
        missing = [r for r in p.reads if r not in available]
        if missing:
            raise PassContractError(f"pass {p.name!r} reads {', '.join(map(repr, missing))}, which no "
                                    "earlier pass writes")
        available.update(p.writes)
    return tuple(passes)


@dataclasses.dataclass
class FrameState:
    """Everything one frame's passes share, declared; passes exchange the rest through
    `read` / `write` of named resources."""
    scene: object                    # sync.SceneData
    targets: object                  # gpu_scene.Targets
    gpu_scene: object                # gpu_scene.GPUScene
    settings: object                 # pipeline.Settings
    view: np.ndarray
    proj: np.ndarray                 # unjittered
    proj_jittered: np.ndarray
    alpha: float                     # TAA blend weight of this frame
    clip: bool                       # neighbourhood clipping (moving camera)
    reproject: np.ndarray            # current clip (unjittered) -> previous clip
    scene_plan: object = None        # core.shadow_plan.ScenePlan
    cascade_plan: object = None      # core.shadow_plan.CascadePlan
    scene_key: tuple = ()            # changes when the scene is re-synced (or its plan settings)
    view_key: tuple = ()             # changes when the camera moves too
    with_aux: bool = False           # a final render's first frame: write the Depth/Normal/Diffuse passes
    prev_view_proj: np.ndarray = None   # the previous frame's unjittered view-projection, None when the
                                        # history is not of this image (a new final render, view, face)
    frame_index: int = 0             # frames accumulated before this one (the SSR's noise)
    resources: dict = dataclasses.field(default_factory=dict)
    current: object = None           # the pass that is running

    @property
    def camera(self):
        return self.scene.camera

    def read(self, name):
        p = self.current
        if p is not None and name not in p.reads:
            raise PassContractError(f"pass {p.name!r} reads {name!r} without declaring it")
        if name in FRAME_INPUTS:
            return getattr(self, name)
        try:
            return self.resources[name]
        except KeyError:
            raise PassContractError(f"{name!r} was read before any pass wrote it") from None

    def write(self, name, value):
        p = self.current
        if p is not None and name not in p.writes:
            raise PassContractError(f"pass {p.name!r} writes {name!r} without declaring it")
        self.resources[name] = value
