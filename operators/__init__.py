"""User actions. Operators orchestrate; the work lives in core/ and addon/."""
import bpy

from . import node_bake_ops, probe_ops, rig_ops, track_ops, weather_ops

classes = rig_ops.classes + weather_ops.classes + track_ops.classes + probe_ops.classes + node_bake_ops.classes
_register, _unregister = bpy.utils.register_classes_factory(classes)


def register():
    _register()
    bpy.types.VIEW3D_MT_add.append(probe_ops.menu_add)


def unregister():
    bpy.types.VIEW3D_MT_add.remove(probe_ops.menu_add)
    _unregister()
