"""The scene's weather library: load weather files and presets, save them, edit them as text.

Every operator parses and validates first and changes the scene only once the input is known
good, so a bad file is reported (file, line, parameter) and leaves the scene as it was.
"""
import os

import bpy
from bpy.props import BoolProperty, StringProperty
from bpy_extras.io_utils import ExportHelper, ImportHelper

from ..addon import handlers, presets
from ..core.weather_file import WeatherFileError, dump_weather, load_weather, parse_weather, save_weather

TEXT_PREFIX = "Weather: "


def store_weather(scene, weather, filepath=""):
    """Add `weather` to the scene's library, replacing a weather of the same name; return the item."""
    props = scene.firmament
    item = props.weathers.get(weather.name)
    if item is None:
        item = props.weathers.add()
        item.name = weather.name
    item.source = dump_weather(weather)
    item.description = weather.description
    if filepath:
        item.filepath = filepath
    props.weather_index = list(props.weathers).index(item)
    return item


def resolve_path(filepath):
    """An operator's file path as an absolute path, or (None, reason). A Blender-relative "//" path
    is relative to the saved .blend (bpy.path.abspath); while the .blend is unsaved it means
    nothing, so it is refused rather than read from the working directory."""
    if filepath.startswith("//") and not bpy.data.filepath:
        return None, (f"'{filepath}' is relative to the .blend file, which is not saved yet: "
                      f"save the .blend first or choose the file's full path")
    return bpy.path.abspath(filepath), None


def active_weather(props):
    if 0 <= props.weather_index < len(props.weathers):
        return props.weathers[props.weather_index]
    return None


class FIRMAMENT_OT_weather_load(bpy.types.Operator, ImportHelper):
    """Load a weather file (or preset) into the scene's weather library"""
    bl_idname = "firmament.weather_load"
    bl_label = "Load Weather"
    bl_options = {'REGISTER', 'UNDO'}

    filename_ext = ".tsv"
    filter_glob: StringProperty(default="*.tsv;*.csv", options={'HIDDEN'})
    filepath: StringProperty(name="File Path", subtype='FILE_PATH',
                             options={'SKIP_SAVE', 'PATH_SUPPORTS_BLEND_RELATIVE'})

    def invoke(self, context, event):
        if self.filepath:
            return self.execute(context)
        return ImportHelper.invoke(self, context, event)

    def execute(self, context):
        path, problem = resolve_path(self.filepath)
        if problem:
            self.report({'ERROR'}, problem)
            return {'CANCELLED'}
        try:
            weather = load_weather(path)
        except WeatherFileError as exc:
            self.report({'ERROR'}, str(exc))
            return {'CANCELLED'}
        store_weather(context.scene, weather, filepath=path)
        handlers.update_scene(context.scene)
        self.report({'INFO'}, f"Loaded weather '{weather.name}'")
        return {'FINISHED'}


class FIRMAMENT_OT_weather_export(bpy.types.Operator, ExportHelper):
    """Save the active weather as a weather file (opens in a spreadsheet)"""
    bl_idname = "firmament.weather_export"
    bl_label = "Save Weather File"

    filename_ext = ".tsv"
    filter_glob: StringProperty(default="*.tsv", options={'HIDDEN'})
    filepath: StringProperty(name="File Path", description="Weather file to write", maxlen=1024,
                             subtype='FILE_PATH', options={'PATH_SUPPORTS_BLEND_RELATIVE'})

    @classmethod
    def poll(cls, context):
        return active_weather(context.scene.firmament) is not None

    def invoke(self, context, event):
        item = active_weather(context.scene.firmament)
        self.filepath = presets.preset_file_name(item.name)
        return ExportHelper.invoke(self, context, event)

    def execute(self, context):
        item = active_weather(context.scene.firmament)
        path, problem = resolve_path(self.filepath)
        if problem:
            self.report({'ERROR'}, problem)
            return {'CANCELLED'}
        try:
            weather = parse_weather(item.source, path=f"<weather '{item.name}'>")
            save_weather(weather, path)
        except (WeatherFileError, OSError) as exc:
            self.report({'ERROR'}, str(exc))
            return {'CANCELLED'}
        self.report({'INFO'}, f"Saved {path}")
        return {'FINISHED'}


class FIRMAMENT_OT_weather_remove(bpy.types.Operator):
    """Remove the active weather from the scene's library (refused while a track key uses it)"""
    bl_idname = "firmament.weather_remove"
    bl_label = "Remove Weather"
    bl_options = {'REGISTER', 'UNDO'}

    @classmethod
    def poll(cls, context):
        return active_weather(context.scene.firmament) is not None

    def execute(self, context):
        props = context.scene.firmament
        item = active_weather(props)
        users = [k.frame for k in props.weather_keys if k.weather == item.name]
        if users:
            self.report({'ERROR'}, f"Weather '{item.name}' is used by track keys at frames {users}; delete them first")
            return {'CANCELLED'}
        props.weathers.remove(props.weather_index)
        props.weather_index = max(0, min(props.weather_index, len(props.weathers) - 1))
        return {'FINISHED'}


class FIRMAMENT_OT_weather_preset_add(bpy.types.Operator):
    """Save the active weather as one of your presets (in Blender's user presets folder)"""
    bl_idname = "firmament.weather_preset_add"
    bl_label = "Add Weather Preset"

    name: StringProperty(name="Name", description="Preset name (default: the weather's name)")
    remove_active: BoolProperty(name="Remove", description="Delete the user preset with this name instead",
                                default=False, options={'HIDDEN', 'SKIP_SAVE'})

    @classmethod
    def poll(cls, context):
        return active_weather(context.scene.firmament) is not None

    def invoke(self, context, event):
        if not self.name:
            self.name = active_weather(context.scene.firmament).name
        return context.window_manager.invoke_props_dialog(self)

    def execute(self, context):
        item = active_weather(context.scene.firmament)
        name = (self.name or item.name).strip()
        path = os.path.join(presets.user_dir(create=True), presets.preset_file_name(name))
        if self.remove_active:
            if not os.path.isfile(path):
                self.report({'ERROR'}, f"No user preset named '{name}'")
                return {'CANCELLED'}
            os.remove(path)
            return {'FINISHED'}
        try:
            weather = parse_weather(item.source, path=f"<weather '{item.name}'>")
            if name != weather.name:
                weather = type(weather)(name=name, curves=weather.curves, description=weather.description)
            save_weather(weather, path)
        except (WeatherFileError, OSError) as exc:
            self.report({'ERROR'}, str(exc))
            return {'CANCELLED'}
        self.report({'INFO'}, f"Saved preset {path}")
        return {'FINISHED'}


class FIRMAMENT_OT_weather_edit_text(bpy.types.Operator):
    """Open the active weather's file in a Text block for editing (apply it with Apply Weather Text)"""
    bl_idname = "firmament.weather_edit_text"
    bl_label = "Edit Weather as Text"
    bl_options = {'REGISTER', 'UNDO'}

    @classmethod
    def poll(cls, context):
        return active_weather(context.scene.firmament) is not None

    def execute(self, context):
        item = active_weather(context.scene.firmament)
        name = TEXT_PREFIX + item.name
        text = bpy.data.texts.get(name) or bpy.data.texts.new(name)
        text.from_string(item.source)
        self.report({'INFO'}, f"Edit the Text '{name}' in a Text Editor, then Apply Weather Text")
        return {'FINISHED'}


class FIRMAMENT_OT_weather_apply_text(bpy.types.Operator):
    """Parse an edited weather Text block and replace the weather with it (nothing changes if it is invalid)"""
    bl_idname = "firmament.weather_apply_text"
    bl_label = "Apply Weather Text"
    bl_options = {'REGISTER', 'UNDO'}

    text: StringProperty(name="Text", description="Text block to apply (default: the active weather's)")

    def execute(self, context):
        props = context.scene.firmament
        name = self.text
        if not name:
            item = active_weather(props)
            if item is None:
                self.report({'ERROR'}, "No active weather")
                return {'CANCELLED'}
            name = TEXT_PREFIX + item.name
        text = bpy.data.texts.get(name)
        if text is None:
            self.report({'ERROR'}, f"No Text block named '{name}'")
            return {'CANCELLED'}
        try:
            weather = parse_weather(text.as_string(), path=name)
        except WeatherFileError as exc:
            self.report({'ERROR'}, str(exc))
            return {'CANCELLED'}
        store_weather(context.scene, weather)
        handlers.update_scene(context.scene)
        return {'FINISHED'}


classes = (
    FIRMAMENT_OT_weather_load,
    FIRMAMENT_OT_weather_export,
    FIRMAMENT_OT_weather_remove,
    FIRMAMENT_OT_weather_preset_add,
    FIRMAMENT_OT_weather_edit_text,
    FIRMAMENT_OT_weather_apply_text,
)
