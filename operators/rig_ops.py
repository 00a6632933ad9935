"""Add, remove and refresh the Firmament rig."""
import bpy

from ..addon import handlers, rig


class FIRMAMENT_OT_rig_add(bpy.types.Operator):
    """Add the Firmament sun, moon and world to the scene (what you already have is left alone)"""
    bl_idname = "firmament.rig_add"
    bl_label = "Add Firmament Rig"
    bl_options = {'REGISTER', 'UNDO'}

    @classmethod
    def poll(cls, context):
        return context.scene is not None

    def execute(self, context):
        scene = context.scene
        try:
            created = rig.ensure_rig(scene)
        except (OSError, ValueError) as exc:
            self.report({'ERROR'}, f"Cannot add the Firmament rig: {exc}")
            return {'CANCELLED'}
        handlers.update_scene(scene)
        if created:
            self.report({'INFO'}, "Added " + ", ".join(created))
        else:
            self.report({'INFO'}, "The Firmament rig is already complete")
        return {'FINISHED'}


class FIRMAMENT_OT_rig_remove(bpy.types.Operator):
    """Remove the Firmament sun, moon and world, restoring the scene's previous world"""
    bl_idname = "firmament.rig_remove"
    bl_label = "Remove Firmament Rig"
    bl_options = {'REGISTER', 'UNDO'}

    @classmethod
    def poll(cls, context):
        p = context.scene.firmament if context.scene else None
        return p is not None and (p.sun_object or p.moon_object or p.world)

    def execute(self, context):
        rig.remove_rig(context.scene)
        return {'FINISHED'}


class FIRMAMENT_OT_update(bpy.types.Operator):
    """Evaluate time of day and weather for the current frame and drive the rig now"""
    bl_idname = "firmament.update"
    bl_label = "Update Firmament"
    bl_options = {'REGISTER', 'UNDO'}

    def execute(self, context):
        ev = handlers.update_scene(context.scene)
        if ev is None:
            self.report({'WARNING'}, context.scene.firmament.state.warning or "Firmament is disabled for this scene")
        return {'FINISHED'}


classes = (FIRMAMENT_OT_rig_add, FIRMAMENT_OT_rig_remove, FIRMAMENT_OT_update)
