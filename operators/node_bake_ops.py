"""Bake the node subgraphs the Firmament engine cannot compile (procedural textures) with Cycles."""
import bpy
from bpy.props import BoolProperty, EnumProperty, IntProperty

from ..addon import node_bake


class FIRMAMENT_OT_bake_node_textures(bpy.types.Operator):
    """Bake the procedural textures (and other nodes the Firmament engine has no shader code for)
    of the objects' materials with Cycles into textures over their UVs, for the engine to draw.
    Bakes are kept by the node tree and the mesh: unchanged ones are not baked again"""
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

    def execute(self, context):
        scene = context.scene
        objs = node_bake.objects_to_bake(scene, self.scope, context)
        if not objs:
            self.report({'INFO'}, "No material here uses a node the Firmament engine bakes")
            return {'CANCELLED'}
        wm = context.window_manager
        wm.progress_begin(0, 100)
        try:
            baked, skipped, messages = node_bake.bake_objects(
                scene, objs, size=self.size, samples=self.samples, force=self.force,
                progress=lambda n, total: wm.progress_update(int(100 * n / max(total, 1))))
        except Exception as exc:  # a failed Cycles bake: what is finished is kept, the scene restored
            self.report({'ERROR'}, f"Node texture bake failed: {exc}")
            return {'CANCELLED'}
        finally:
            wm.progress_end()
        for line in messages:
            self.report({'WARNING'}, line)
        where = "in memory only (save the .blend to keep them)" if not bpy.data.filepath else "in //firmament_cache"
        self.report({'INFO'}, f"Baked {baked} node texture(s), {skipped} up to date, {where}")
        return {'FINISHED'}


classes = (FIRMAMENT_OT_bake_node_textures,)
