"""The weather track on the timeline: add, move and delete keys; each key has a timeline marker."""
import bpy
from bpy.props import FloatProperty, IntProperty, StringProperty

from ..addon import handlers


def _sorted_keys(props):
    """Keep the collection ordered by frame, so the UI list reads like the timeline (n is small)."""
    keys = props.weather_keys
    n = len(keys)
    for i in range(n):
        for j in range(n - 1 - i):
            if keys[j].frame > keys[j + 1].frame:
                keys.move(j + 1, j)


class FIRMAMENT_OT_weather_key_add(bpy.types.Operator):
    """Key a weather at the current frame: the track blends to it over the transition"""
    bl_idname = "firmament.weather_key_add"
    bl_label = "Add Weather Key"
    bl_options = {'REGISTER', 'UNDO'}

    weather: StringProperty(name="Weather", description="Weather of the scene's library to blend to")
    transition: FloatProperty(name="Transition", description="Frames taken to blend in from the previous weather",
                              default=24.0, min=0.0, soft_max=1000.0)
    frame: IntProperty(name="Frame", description="Frame of the key (default: the current frame)", default=-(2 ** 30))

    def invoke(self, context, event):
        props = context.scene.firmament
        if not self.weather and 0 <= props.weather_index < len(props.weathers):
            self.weather = props.weathers[props.weather_index].name
        return context.window_manager.invoke_props_dialog(self)

    def draw(self, context):
        self.layout.prop_search(self, "weather", context.scene.firmament, "weathers")
        self.layout.prop(self, "transition")

    def execute(self, context):
        scene = context.scene
        props = scene.firmament
        if props.weathers.get(self.weather) is None:
            self.report({'ERROR'}, f"No weather named '{self.weather}' in the library: load it first")
            return {'CANCELLED'}
        frame = scene.frame_current if self.frame == -(2 ** 30) else self.frame
        if any(k.frame == frame for k in props.weather_keys):
            self.report({'ERROR'}, f"There is already a weather key at frame {frame}")
            return {'CANCELLED'}
        with handlers.edits_suspended():
            key = props.weather_keys.add()
            key.uid = props.next_key_uid
            props.next_key_uid += 1
            key.weather = self.weather
            key.transition = self.transition
            key.frame = frame
            key.marker_frame = frame
            scene.timeline_markers.new(handlers.marker_name(key), frame=frame)
            uid = key.uid
            _sorted_keys(props)
            props.key_index = [k.uid for k in props.weather_keys].index(uid)
        handlers.update_scene(scene)
        return {'FINISHED'}


def _key_index(props, index):
    i = props.key_index if index < 0 else index
    return i if 0 <= i < len(props.weather_keys) else None


class FIRMAMENT_OT_weather_key_remove(bpy.types.Operator):
    """Delete a weather key and its timeline marker"""
    bl_idname = "firmament.weather_key_remove"
    bl_label = "Delete Weather Key"
    bl_options = {'REGISTER', 'UNDO'}

    index: IntProperty(name="Index", description="Key to delete (default: the active one)", default=-1)

    @classmethod
    def poll(cls, context):
        return len(context.scene.firmament.weather_keys) > 0

    def execute(self, context):
        scene = context.scene
        props = scene.firmament
        i = _key_index(props, self.index)
        if i is None:
            self.report({'ERROR'}, f"No weather key at index {self.index}")
            return {'CANCELLED'}
        marker = handlers._key_marker(scene, props.weather_keys[i])
        if marker is not None:
            scene.timeline_markers.remove(marker)
        props.weather_keys.remove(i)
        props.key_index = max(0, min(i, len(props.weather_keys) - 1))
        handlers.update_scene(scene)
        return {'FINISHED'}


class FIRMAMENT_OT_weather_key_move(bpy.types.Operator):
    """Move a weather key (and its marker) to another frame"""
    bl_idname = "firmament.weather_key_move"
    bl_label = "Move Weather Key"
    bl_options = {'REGISTER', 'UNDO'}

    index: IntProperty(name="Index", description="Key to move (default: the active one)", default=-1)
    frame: IntProperty(name="Frame", description="New frame of the key")

    @classmethod
    def poll(cls, context):
        return len(context.scene.firmament.weather_keys) > 0

    def invoke(self, context, event):
        self.frame = context.scene.frame_current
        return self.execute(context)

    def execute(self, context):
        scene = context.scene
        props = scene.firmament
        i = _key_index(props, self.index)
        if i is None:
            self.report({'ERROR'}, f"No weather key at index {self.index}")
            return {'CANCELLED'}
        if any(k.frame == self.frame for j, k in enumerate(props.weather_keys) if j != i):
            self.report({'ERROR'}, f"There is already a weather key at frame {self.frame}")
            return {'CANCELLED'}
        with handlers.edits_suspended():
            key = props.weather_keys[i]
            uid = key.uid
            key.frame = self.frame
            key.marker_frame = self.frame
            marker = handlers._key_marker(scene, key)
            if marker is not None:
                marker.frame = self.frame
            _sorted_keys(props)
            props.key_index = [k.uid for k in props.weather_keys].index(uid)
        handlers.update_scene(scene)
        return {'FINISHED'}


classes = (FIRMAMENT_OT_weather_key_add, FIRMAMENT_OT_weather_key_remove, FIRMAMENT_OT_weather_key_move)
