"""User actions. Operators orchestrate; the work lives in core/ and addon/."""
import bpy

from . import rig_ops, track_ops, weather_ops

classes = rig_ops.classes + weather_ops.classes + track_ops.classes
_register, _unregister = bpy.utils.register_classes_factory(classes)


def register():
    _register()


def unregister():
    _unregister()
