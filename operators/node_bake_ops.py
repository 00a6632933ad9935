"""Bake the node subgraphs the Firmament engine cannot compile (procedural textures) with Cycles."""
import bpy
from bpy.props import BoolProperty, EnumProperty, IntProperty

from ..addon import node_bake
from .modal_job import ModalJob


class FIRMAMENT_OT_bake_node_textures(ModalJob, bpy.types.Operator):
    """Bake the procedural textures (and other nodes the Firmament engine has no shader code for)
    of the objects' materials with Cycles into textures over their UVs, for the engine to draw.
    Bakes are kept by the node tree and the mesh: unchanged ones are not baked again. Esc cancels
    (what is baked is kept)"""
    bl_idname = "firmament.bake_node_textures"
    bl_label = "Bake Node Textures"
    bl_options = {'REGISTER'}     # writes files and memory, not undoable data: the scene is left as it was
    job_label, unit = "Node texture bake", "textures"

    scope: EnumProperty(name="Objects", items=(('ALL', "All", "Every object of the scene"),
                                               ('SELECTED', "Selected", "The selected objects")),
                        default='ALL')
    size: IntProperty(name="Size", default=512, min=16, max=8192, description="Width and height of each bake in texels")
    samples: IntProperty(name="Samples", default=16, min=1, max=4096,
                         description="Cycles samples per texel (anti-aliasing of the texture's detail)")
    force: BoolProperty(name="Re-bake", default=False, description="Bake again what is baked already")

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
            return self._failed(job, exc)
        finally:
            wm.progress_end()
        return self._done(job)


classes = (FIRMAMENT_OT_bake_node_textures,)
