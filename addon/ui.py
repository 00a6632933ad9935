"""Panels (Properties > World and the 3D View sidebar's "Firmament" tab), UI lists and the preset menu.

Both places draw the same sections through the `draw_*` functions below; only the panel
classes differ per space. Problems show as a warning row at the top, never only in the console.
"""
import bpy

from . import presets
from ..core.weather_params import GROUPS, PARAMS


class FIRMAMENT_MT_weather_presets(bpy.types.Menu):
    """Shipped weathers and your own, loaded into the scene's weather library"""
    bl_label = "Weather Presets"
    preset_subdir = presets.PRESET_SUBDIR
    preset_operator = "firmament.weather_load"

    def draw(self, context):
        layout = self.layout
        for label, path in presets.preset_files():
            layout.operator(self.preset_operator, text=label).filepath = path
        layout.separator()
        layout.operator("firmament.weather_preset_add", text="Save Active as Preset...", icon='ADD')
        layout.operator("firmament.weather_load", text="Load Weather File...", icon='FILEBROWSER').filepath = ""


class FIRMAMENT_UL_weathers(bpy.types.UIList):
    def draw_item(self, context, layout, data, item, icon, active_data, active_propname, index):
        layout.label(text=item.name, icon='WORLD')
        layout.label(text=item.description)


class FIRMAMENT_UL_weather_keys(bpy.types.UIList):
    def draw_item(self, context, layout, data, item, icon, active_data, active_propname, index):
        missing = data.weathers.get(item.weather) is None
        row = layout.row(align=True)
        row.alert = missing
        row.prop(item, "frame", text="", emboss=False)
        row.prop_search(item, "weather", data, "weathers", text="", icon='ERROR' if missing else 'MARKER_HLT')
        row.prop(item, "transition", text="Blend")


def draw_warning(layout, props):
    if props.state.warning:
        box = layout.box()
        box.alert = True
        for line in props.state.warning.split("; ")[:4]:
            box.label(text=line, icon='ERROR')


def draw_rig(layout, props):
    row = layout.row(align=True)
    if props.sun_object is None or props.moon_object is None or props.world is None:
        row.operator("firmament.rig_add", icon='LIGHT_SUN')
    else:
        row.prop(props, "enabled")
        row.operator("firmament.update", text="", icon='FILE_REFRESH')
        row.operator("firmament.rig_remove", text="", icon='X')


def draw_place_time(layout, props):
    col = layout.column(align=True)
    col.prop(props, "latitude")
    col.prop(props, "longitude")
    col.prop(props, "north_offset")
    col = layout.column(align=True)
    row = col.row(align=True)
    row.prop(props, "year")
    row.prop(props, "month")
    row.prop(props, "day")
    row = col.row(align=True)
    row.prop(props, "utc_offset")
    row.prop(props, "use_dst", text="DST")
    layout.prop(props, "time_mode", expand=True)
    col = layout.column(align=True)
    col.prop(props, "time_of_day", text="Start Hour" if props.time_mode == 'RATE' else "Time of Day")
    if props.time_mode == 'RATE':
        col.prop(props, "hours_per_second")


def draw_weather(layout, props):
    row = layout.row(align=True)
    row.menu("FIRMAMENT_MT_weather_presets", icon='PRESET')
    row.operator("firmament.weather_export", text="", icon='EXPORT')
    row.operator("firmament.weather_edit_text", text="", icon='TEXT')
    row.operator("firmament.weather_apply_text", text="", icon='CHECKMARK')
    row.operator("firmament.weather_remove", text="", icon='REMOVE')
    layout.template_list("FIRMAMENT_UL_weathers", "", props, "weathers", props, "weather_index", rows=3)
    layout.label(text="Weather Track")
    row = layout.row()
    row.template_list("FIRMAMENT_UL_weather_keys", "", props, "weather_keys", props, "key_index", rows=3)
    col = row.column(align=True)
    col.operator("firmament.weather_key_add", text="", icon='ADD')
    col.operator("firmament.weather_key_remove", text="", icon='REMOVE')
    col.operator("firmament.weather_key_move", text="", icon='MARKER')


def draw_state(layout, props):
    st = props.state
    col = layout.column(align=True)
    col.label(text=f"{st.utc}   local {int(st.hour):02d}:{int(st.hour * 60) % 60:02d}")
    col.label(text=f"Sun   az {st.sun_azimuth:6.1f}°  el {st.sun_elevation:5.1f}°  {st.sun_irradiance:7.1f} W/m²",
              icon='LIGHT_SUN')
    col.label(text=f"Moon  az {st.moon_azimuth:6.1f}°  el {st.moon_elevation:5.1f}°  lit {100 * st.moon_fraction:3.0f}%",
              icon='LIGHT_HEMI')
    col.label(text=f"Weather: {st.weather_label}", icon='OUTLINER_OB_FORCE_FIELD')
    layout.prop(props, "ground_albedo")
    row = layout.row(align=True)
    row.prop(props, "use_aerial_perspective")
    sub = row.row(align=True)
    sub.active = props.use_aerial_perspective
    sub.prop(props, "aerial_size", text="Size")
    row = layout.row(align=True)
    row.prop(props, "use_manual_exposure", text="", icon='LOCKED' if props.use_manual_exposure else 'UNLOCKED')
    sub = row.row(align=True)
    if props.use_manual_exposure:
        sub.prop(props, "exposure_ev", text="Exposure EV")
    else:
        sub.label(text=f"Exposure EV {st.exposure_ev:.1f} (automatic)")
    row = layout.row(align=True)
    row.active = not props.use_manual_exposure
    row.prop(props, "night_brightness")


def draw_overrides(layout, props, group):
    ov = props.overrides
    st = props.state.weather
    if group == 'CLOUDS':
        row = layout.row(align=True)
        row.prop(props, "use_clouds")
        sub = row.row(align=True)
        sub.active = props.use_clouds
        sub.prop(props, "cloud_seed", text="Seed")
    if group == 'FOG':
        layout.prop(props, "use_far_fog")
        if props.use_far_fog:
            draw_far_fog_notes(layout, props)
    for spec in PARAMS:
        if spec.group != group:
            continue
        row = layout.row(align=True)
        row.prop(ov, "use_" + spec.prop, text="")
        sub = row.row(align=True)
        if getattr(ov, "use_" + spec.prop):
            sub.prop(ov, spec.prop)
        else:
            sub.enabled = False
            sub.prop(st, spec.prop)


def draw_far_fog_notes(layout, props):
    """Warning rows when Cycles or EEVEE would cut the evaluated far fog short (addon.far_fog)."""
    from . import far_fog
    from ..core.far_fog import FarFogParams, visible
    st = props.state.weather
    values = {spec.key: getattr(st, spec.prop) for spec in PARAMS if spec.group == "FOG"}
    params = FarFogParams.from_weather(values)
    scene = props.id_data
    if scene.camera is None or not visible(params, scene.camera.matrix_world.translation.z):
        return
    for note in far_fog.render_notes(scene, params):
        row = layout.row()
        row.alert = True
        row.label(text=note, icon='ERROR')


# --- panel classes for both spaces ---------------------------------------------------------------

def _panels(space, region, prefix, extra):
    """The panel classes of one space: main, place & time, weather, state and one per parameter group."""
    def poll(cls, context):
        return context.scene is not None and hasattr(context.scene, "firmament")

    base = dict(bl_space_type=space, bl_region_type=region, poll=classmethod(poll), **extra)
    main_id = f"FIRMAMENT_PT_{prefix}"

    def main_draw(self, context):
        props = context.scene.firmament
        draw_warning(self.layout, props)
        draw_rig(self.layout, props)
        draw_state(self.layout, props)

    out = [type(main_id, (bpy.types.Panel,), dict(base, bl_idname=main_id, bl_label="Firmament", draw=main_draw))]

    def sub(name, label, fn, closed=False):
        attrs = dict(base, bl_idname=f"{main_id}_{name}", bl_label=label, bl_parent_id=main_id,
                     draw=lambda self, context: fn(self.layout, context.scene.firmament))
        if closed:
            attrs["bl_options"] = {'DEFAULT_CLOSED'}
        out.append(type(f"{main_id}_{name}", (bpy.types.Panel,), attrs))

    sub("place_time", "Place & Time", draw_place_time)
    sub("weather", "Weather", draw_weather)
    for group in GROUPS:
        sub(f"params_{group.lower()}", f"{group.title()} Parameters",
            lambda layout, props, g=group: draw_overrides(layout, props, g), closed=True)
    return out


class FIRMAMENT_PT_probe_grid(bpy.types.Panel):
    """Object properties of a Firmament probe grid: lattice, mode, blending, bake and its state."""
    bl_space_type = 'PROPERTIES'
    bl_region_type = 'WINDOW'
    bl_context = "object"
    bl_label = "Firmament Probe Grid"

    @classmethod
    def poll(cls, context):
        obj = context.object
        return obj is not None and obj.type == 'EMPTY' and obj.firmament_probe.is_grid

    def draw(self, context):
        from . import probes
        obj = context.object
        p = obj.firmament_probe
        layout = self.layout
        layout.use_property_split = True
        try:
            _grid, message = probes.load_grid(obj, context.scene)
        except Exception as exc:   # a panel never breaks: the state is shown, not raised
            message = f"{obj.name}: cannot read the probe bake ({type(exc).__name__}: {exc})"
        if message:
            row = layout.row()
            row.alert = True
            row.label(text=message + " (sky-only lighting here)", icon='ERROR')
        layout.prop(p, "resolution")
        layout.prop(p, "mode")
        layout.prop(p, "priority")
        layout.prop(p, "fade")
        layout.prop(p, "use_sun_bounce")
        layout.prop(p, "samples")
        col = layout.column(align=True)
        col.prop(p, "height_bottom")
        col.prop(p, "height_top")
        col.operator("firmament.probe_grid_fit_terrain", icon='MOD_SHRINKWRAP')
        if obj.parent is not None:
            layout.label(text=f"Moving grid: bakes with {obj.parent.name}'s hierarchy only", icon='CON_CHILDOF')
        row = layout.row(align=True)
        row.operator("firmament.probe_bake", text="Bake Active", icon='RENDER_STILL').scope = 'ACTIVE'
        row.operator("firmament.probe_bake", text="Selected").scope = 'SELECTED'
        row.operator("firmament.probe_bake", text="All").scope = 'ALL'
        layout.label(text=f"{probes.probe_count(obj)} probes, cache '{p.uid}'")


class FIRMAMENT_PT_reflection_probe(bpy.types.Panel):
    """Object properties of a Firmament reflection probe: face size, samples, bake and its state."""
    bl_space_type = 'PROPERTIES'
    bl_region_type = 'WINDOW'
    bl_context = "object"
    bl_label = "Firmament Reflection Probe"

    @classmethod
    def poll(cls, context):
        obj = context.object
        return obj is not None and obj.type == 'EMPTY' and obj.firmament_reflection.is_probe

    def draw(self, context):
        from . import reflection_probes
        obj = context.object
        p = obj.firmament_reflection
        layout = self.layout
        layout.use_property_split = True
        _data, message = reflection_probes.load_probe(obj)
        if message:
            row = layout.row()
            row.alert = True
            row.label(text=message + " (the live sky only here)", icon='ERROR')
        layout.prop(p, "size")
        layout.prop(p, "samples")
        layout.prop(p, "fade")
        layout.label(text="Box: the object's scaled cube (parallax correction)", icon='CUBE')
        layout.operator("firmament.reflection_probe_bake", icon='RENDER_STILL')


class FIRMAMENT_PT_fog_volume(bpy.types.Panel):
    """Object properties of a Firmament fog volume: its density, colour, fade and anisotropy."""
    bl_space_type = 'PROPERTIES'
    bl_region_type = 'WINDOW'
    bl_context = "object"
    bl_label = "Firmament Fog Volume"

    @classmethod
    def poll(cls, context):
        from . import fog_volumes
        obj = context.object
        return obj is not None and fog_volumes.is_volume(obj)

    def draw(self, context):
        from . import fog_volumes
        obj = context.object
        p = obj.firmament_fog
        layout = self.layout
        layout.use_property_split = True
        for note in fog_volumes.notes(obj):
            row = layout.row()
            row.alert = True
            row.label(text=note, icon='ERROR')
        layout.prop(p, "density")
        layout.prop(p, "color")
        layout.prop(p, "fade")
        layout.prop(p, "anisotropy")
        layout.label(text="Box: the object's scaled cube", icon='CUBE')


class FIRMAMENT_PT_ao_sphere(bpy.types.Panel):
    """Object properties: the object's analytic AO sphere (Firmament engine)."""
    bl_space_type = 'PROPERTIES'
    bl_region_type = 'WINDOW'
    bl_context = "object"
    bl_label = "Firmament AO Sphere"
    bl_options = {'DEFAULT_CLOSED'}

    @classmethod
    def poll(cls, context):
        obj = context.object
        return obj is not None and obj.type not in {'LIGHT', 'CAMERA', 'LIGHT_PROBE', 'SPEAKER'}

    def draw_header(self, context):
        self.layout.prop(context.object.firmament_ao, "enabled", text="")

    def draw(self, context):
        p = context.object.firmament_ao
        layout = self.layout
        layout.use_property_split = True
        layout.active = p.enabled
        layout.prop(p, "radius")
        layout.prop(p, "strength")
        layout.prop(p, "offset")
        if p.enabled and not p.radius > 0.0:
            row = layout.row()
            row.alert = True
            row.label(text="A radius of 0 occludes nothing (left out)", icon='ERROR')


panel_classes = (
    [FIRMAMENT_PT_probe_grid, FIRMAMENT_PT_reflection_probe, FIRMAMENT_PT_fog_volume, FIRMAMENT_PT_ao_sphere]
    + _panels('PROPERTIES', 'WINDOW', "world", dict(bl_context="world"))
    + _panels('VIEW_3D', 'UI', "view3d", dict(bl_category="Firmament"))
)

classes = (FIRMAMENT_MT_weather_presets, FIRMAMENT_UL_weathers, FIRMAMENT_UL_weather_keys) + tuple(panel_classes)
_register, _unregister = bpy.utils.register_classes_factory(classes)


def register():
    _register()


def unregister():
    _unregister()
