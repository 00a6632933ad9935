"""Bake the node subgraphs the Firmament engine cannot compile (procedural textures) with Cycles."""
import bpy
from bpy.props import BoolProperty, EnumProperty, IntProperty

from ..addon import node_bake


class FIRMAMENT_OT_bake_node_textures(bpy.types.Operator):
    """Bake the procedural textures (and other nodes the Firmament engine has no shader code for)
    of the objects' materials with Cycles into textures over their UVs, for the engine to draw.
    Bakes are kept by the node tree and the mesh: unchanged ones are not baked again. Esc cancels
    (what is baked is kept)"""
    bl_idname = "firmament.bake_node_textures"
    bl_label = "Bake Node Textures"
    bl_options = {'REGISTER'}     # writes files and memory, not undoable data: the scene is left as it was

    scope: EnumProperty(name="Objects", items=(('ALL', "All", "Every object of the scene"),
                                               ('SELECTED', "Selected", "The selected objects")),
                        default='ALL')
    size: IntProperty(name="Size", default=512, min=16, max=8192, description="Width and height of each bake in texels")
    samples: IntProperty(name="Samples", default=16, min=1, max=4096,
                         description="Cycles samples per texel (anti-aliasing of the texture's detail)")
    force: BoolProperty(name="Re-bake", default=False, description="Bake again what is baked already")

    _timer = None
    _job = None

    def _prepare(self, context):
        objs = node_bake.objects_to_bake(context.scene, self.scope, context)
        if not objs:
            self.report({'INFO'}, "No material here uses a node the Firmament engine bakes")
            return None
        if context.view_layer is None:
            self.report({'ERROR'}, "Bake Node Textures needs a view layer (run it from a window or a scene)")
            return None
        return node_bake.NodeBakeJob(context.scene, objs, size=self.size, samples=self.samples, force=self.force)

    def _done(self, job):
        for line in job.messages:
            self.report({'WARNING'}, line)
        where = "in memory only (save the .blend to keep them)" if not bpy.data.filepath else "in //firmament_cache"
        self.report({'INFO'}, f"Baked {job.finished} node texture(s), {job.skipped} up to date, {where}")
        return {'FINISHED'}

    def execute(self, context):
        job = self._prepare(context)
        if job is None:
            return {'CANCELLED'}
        wm = context.window_manager
        wm.progress_begin(0, 100)
        try:
            job.run(progress=lambda n, total: wm.progress_update(int(100 * n / max(total, 1))))
        except Exception as exc:  # a failed Cycles bake: what is finished is kept, the scene restored
            self.report({'ERROR'}, f"Node texture bake failed after {job.finished} of {job.total}: {exc}")
            return {'CANCELLED'}
        finally:
            wm.progress_end()
        return self._done(job)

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
            self._finish(context)
            self.report({'WARNING'}, f"Node texture bake cancelled: {job.finished} of {job.total} kept")
            return {'CANCELLED'}
        if event.type != 'TIMER':
            return {'PASS_THROUGH'}
        try:
            fraction = job.step()
        except Exception as exc:
            self._finish(context)
            self.report({'ERROR'}, f"Node texture bake failed after {job.finished} of {job.total}: {exc}")
            return {'CANCELLED'}
        context.window_manager.progress_update(int(fraction * 1000))
        context.workspace.status_text_set(job.status() + "  (Esc to cancel)")
        if job.done:
            self._finish(context)
            return self._done(job)
        return {'RUNNING_MODAL'}


classes = (FIRMAMENT_OT_bake_node_textures,)
