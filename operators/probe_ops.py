"""Probe grid operators: add a grid (Add menu), bake grids with Cycles (modal: progress, Esc)."""
import bpy
from bpy.props import EnumProperty, IntProperty

from ..addon import probes

SCOPES = (('ACTIVE', "Active", "The active probe grid"),
          ('SELECTED', "Selected", "The selected probe grids"),
          ('ALL', "All", "Every probe grid in the scene"))


class FIRMAMENT_OT_probe_grid_add(bpy.types.Operator):
    """Add a Firmament light-probe grid (an Empty whose box is the grid)"""
    bl_idname = "firmament.probe_grid_add"
    bl_label = "Firmament Probe Grid"
    bl_options = {'REGISTER', 'UNDO'}

    resolution_x: IntProperty(name="X", default=4, min=2, max=64)
    resolution_y: IntProperty(name="Y", default=4, min=2, max=64)
    resolution_z: IntProperty(name="Z", default=2, min=2, max=64)

    def execute(self, context):
        obj = bpy.data.objects.new("Probe Grid", None)
        obj.empty_display_type = 'CUBE'
        obj.empty_display_size = 1.0
        obj.location = context.scene.cursor.location
        context.collection.objects.link(obj)
        p = obj.firmament_probe
        p.is_grid = True
        p.resolution = (self.resolution_x, self.resolution_y, self.resolution_z)
        probes.ensure_uid(obj)
        for o in context.selected_objects:
            o.select_set(False)
        obj.select_set(True)
        context.view_layer.objects.active = obj
        return {'FINISHED'}


class FIRMAMENT_OT_probe_bake(bpy.types.Operator):
    """Bake light-probe grids with Cycles (sky transfer and local lights). Esc cancels; finished
    probes are kept and the next bake resumes"""
    bl_idname = "firmament.probe_bake"
    bl_label = "Bake Probe Grids"
    bl_options = {'REGISTER'}     # writes files, not undoable data: the cache lives outside the .blend

    scope: EnumProperty(name="Grids", items=SCOPES, default='ALL')
    chunk: IntProperty(name="Probes per Step", default=64, min=1, max=4096,
                       description="Probes baked per Cycles call (the granularity of progress and Esc)")

    _timer = None
    _job = None

    def _prepare(self, context):
        objs = probes.grid_objects(context.scene, self.scope, context)
        if not objs:
            self.report({'ERROR'}, "No Firmament probe grid to bake (add one with Add > Firmament Probe Grid)")
            return None
        try:
            return probes.BakeJob(context.scene, objs, chunk=self.chunk)
        except ValueError as exc:                 # unsaved file, unreadable cache folder
            self.report({'ERROR'}, str(exc))
            return None

    def execute(self, context):
        job = self._prepare(context)
        if job is None:
            return {'CANCELLED'}
        try:
            job.run()
        except Exception as exc:  # a failed Cycles bake: what is finished stays on disk
            self.report({'ERROR'}, f"Probe bake failed after {job.finished} of {job.total} probes: {exc}")
            return {'CANCELLED'}
        self.report({'INFO'}, f"Baked {job.total} probes in {len(job.grids)} grid(s)")
        return {'FINISHED'}

    def invoke(self, context, event):
        if bpy.app.background:
            return self.execute(context)
        job = self._prepare(context)
        if job is None:
            return {'CANCELLED'}
        self._job = job
        wm = context.window_manager
        wm.progress_begin(0, 1000)
        self._timer = wm.event_timer_add(0.05, window=context.window)
        wm.modal_handler_add(self)
        context.workspace.status_text_set(job.status() + "  (Esc to cancel)")
        return {'RUNNING_MODAL'}

    def _finish(self, context):
        wm = context.window_manager
        if self._timer is not None:
            wm.event_timer_remove(self._timer)
            self._timer = None
        wm.progress_end()
        context.workspace.status_text_set(None)

    def modal(self, context, event):
        job = self._job
        if event.type == 'ESC':
            job.cancel()
            self._finish(context)
            self.report({'WARNING'}, f"Probe bake cancelled: {job.finished} of {job.total} probes kept; "
                                     "bake again to resume")
            return {'CANCELLED'}
        if event.type != 'TIMER':
            return {'PASS_THROUGH'}
        try:
            fraction = job.step()
        except Exception as exc:
            self._finish(context)
            self.report({'ERROR'}, f"Probe bake failed after {job.finished} of {job.total} probes: {exc}")
            return {'CANCELLED'}
        context.window_manager.progress_update(int(fraction * 1000))
        context.workspace.status_text_set(job.status() + "  (Esc to cancel)")
        if job.done:
            self._finish(context)
            self.report({'INFO'}, f"Baked {job.total} probes in {len(job.grids)} grid(s)")
            return {'FINISHED'}
        return {'RUNNING_MODAL'}


def menu_add(self, context):
    self.layout.operator(FIRMAMENT_OT_probe_grid_add.bl_idname, icon='LIGHTPROBE_VOLUME')


classes = (FIRMAMENT_OT_probe_grid_add, FIRMAMENT_OT_probe_bake)
