"""The viewport's state across redraws, apart from Blender's RenderEngine so it can be driven and
tested headless: Blender's split is kept, `update` (the engine's view_update) syncs the
depsgraph, `draw` (view_draw) only draws - a still frame does no sync work at all.

The pipeline, its targets, the extracted meshes (dropped only for objects the depsgraph reports
changed) and the GPU batches live across redraws; while nothing moves, jittered frames keep
accumulating up to the viewport's samples, then `draw` returns the resolved frame without
rendering; a moved camera is reprojected by the pipeline itself.
"""
from . import pipeline as pipeline_mod
from . import sync as sync_mod


class ViewportSession:
    def __init__(self):
        self.pipeline = None
        self.scene_sync = sync_mod.SceneSync()
        self.scene_data = None
        self.view_key = None
        self.syncs = 0               # how many times the scene was synced (tests, the panel)

    def update(self, depsgraph):
        """The depsgraph changed (view_update): forget what changed and sync the scene now."""
        self.scene_sync.tag_updates(depsgraph)
        self.scene_data = self.scene_sync.sync(depsgraph)
        self.syncs += 1
        if self.pipeline is not None:
            self.pipeline.reset_accumulation()

    def draw(self, depsgraph, camera, width, height, settings):
        """Draw (or keep) the frame for this camera; returns (texture, more samples wanted)."""
        if self.scene_data is None:       # Blender draws before any update only if an update failed
            self.update(depsgraph)
        self.scene_data.camera = camera
        if self.pipeline is None:
            self.pipeline = pipeline_mod.Pipeline(settings)
        self.pipeline.settings = settings
        key = (camera.view.tobytes(), camera.proj.tobytes(), width, height, settings.debug_view, settings.taa,
               settings.ssr)
        force = key != self.view_key
        if force and self.view_key is not None and key[:2] == self.view_key[:2]:
            self.pipeline.reset_accumulation()      # same view, other settings: start over
        self.view_key = key
        if force or self.pipeline.targets is None or self.pipeline.samples < settings.samples:
            tex = self.pipeline.render_frame(self.scene_data, width, height)
        else:
            tex = self.pipeline.output()
        return tex, self.pipeline.samples < settings.samples
