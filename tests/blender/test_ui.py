"""Panels and lists: registered in both places, and every draw call names real properties and operators.

Background Blender has no regions to draw into, so the panels' draw functions run against a
recording layout that checks each `prop`, `operator`, `menu` and `template_list` call against
Blender's real RNA (a typo in a property name fails here instead of in an artist's sidebar).
"""
import bpy
import pytest

from bl_ext.user_default.firmament.addon import ui
from test_rig_track import preset_path


class _OpProps:
    def __init__(self, idname):
        mod, name = idname.split(".")
        self._rna = getattr(getattr(bpy.ops, mod), name).get_rna_type()

    def __setattr__(self, key, value):
        if key != "_rna":
            assert key in self._rna.properties, f"operator has no property {key}"
        object.__setattr__(self, key, value)


class RecordingLayout:
    def __init__(self, calls):
        self.calls = calls
        self.enabled = self.alert = self.active = True
        self.use_property_split = False

    def _sub(self, *args, **kwargs):
        return RecordingLayout(self.calls)

    row = column = box = split = column_flow = grid_flow = _sub

    def separator(self, *args, **kwargs):
        pass

    def label(self, *, text="", icon='NONE', **kwargs):
        assert icon in bpy.types.UILayout.bl_rna.functions["label"].parameters["icon"].enum_items, icon
        self.calls.append(("label", text))

    def prop(self, data, attr, **kwargs):
        assert attr in data.bl_rna.properties, f"{data} has no property {attr}"
        self.calls.append(("prop", attr))

    def prop_search(self, data, attr, search_data, search_attr, **kwargs):
        assert attr in data.bl_rna.properties and search_attr in search_data.bl_rna.properties
        self.calls.append(("prop_search", attr))

    def operator(self, idname, **kwargs):
        props = _OpProps(idname)   # get_rna_type() raises for an operator that does not exist
        self.calls.append(("operator", idname))
        return props

    def menu(self, name, **kwargs):
        assert hasattr(bpy.types, name), name
        self.calls.append(("menu", name))

    def template_list(self, list_type, list_id, data, prop, active_data, active_prop, **kwargs):
        assert hasattr(bpy.types, list_type), list_type
        assert prop in data.bl_rna.properties and active_prop in active_data.bl_rna.properties
        self.calls.append(("template_list", list_type))


class _Ctx:
    def __init__(self, scene, obj=None):
        self.scene = scene
        self.object = obj


def draw_all(scene):
    """Every scene panel (the probe grid panel is an object panel: test_probe_grid_panel)."""
    calls = []
    for cls in ui.panel_classes:
        if cls in (ui.FIRMAMENT_PT_probe_grid, ui.FIRMAMENT_PT_reflection_probe, ui.FIRMAMENT_PT_ao_sphere,
                   ui.FIRMAMENT_PT_fog_volume):
            assert not cls.poll(_Ctx(scene))            # no (probe) object: not shown
            continue
        fake = type("P", (), {"layout": RecordingLayout(calls)})()
        assert cls.poll(_Ctx(scene))
        cls.draw(fake, _Ctx(scene))
    return calls


def test_probe_grid_panel_shows_settings_bake_buttons_and_its_state(scene):
    bpy.ops.firmament.probe_grid_add()
    grid = bpy.context.view_layer.objects.active
    cls = ui.FIRMAMENT_PT_probe_grid
    assert cls.poll(_Ctx(scene, grid))
    calls = []
    cls.draw(type("P", (), {"layout": RecordingLayout(calls)})(), _Ctx(scene, grid))
    assert {("prop", p) for p in ("resolution", "mode", "priority", "fade", "samples")} <= set(calls)
    assert ("operator", "firmament.probe_bake") in calls
    # unsaved, unbaked: the warning row says why the grid lights nothing yet
    assert any(c[0] == "label" and "Save the .blend" in c[1] for c in calls)


def test_panels_are_registered_in_world_properties_and_sidebar():
    world = bpy.types.FIRMAMENT_PT_world
    side = bpy.types.FIRMAMENT_PT_view3d
    assert (world.bl_space_type, world.bl_region_type, world.bl_context) == ('PROPERTIES', 'WINDOW', 'world')
    assert (side.bl_space_type, side.bl_region_type, side.bl_category) == ('VIEW_3D', 'UI', 'Firmament')
    children = [c for c in ui.panel_classes if getattr(c, "bl_parent_id", "") == "FIRMAMENT_PT_view3d"]
    assert len(children) >= 4


@pytest.mark.parametrize("rigged", [False, True])
def test_every_panel_draws_real_properties(scene, rigged):
    if rigged:
        bpy.ops.firmament.rig_add()
        bpy.ops.firmament.weather_load(filepath=preset_path("storm"))
        bpy.ops.firmament.weather_key_add(weather="Storm", frame=1, transition=0.0)
        scene.firmament.overrides.use_wetness = True
        scene.firmament.state.warning = "Weather 'Gone' is not valid: test"
    calls = draw_all(scene)
    ops = {c[1] for c in calls if c[0] == "operator"}
    assert ("firmament.rig_add" in ops) != rigged
    assert {"firmament.weather_key_add", "firmament.weather_key_remove", "firmament.weather_export"} <= ops
    assert ("template_list", "FIRMAMENT_UL_weather_keys") in calls
    assert ("prop", "night_brightness") in calls                       # in both the World panel and the sidebar
    assert sum(c == ("prop", "night_brightness") for c in calls) == 2
    for name in ("ground_albedo", "use_clouds", "cloud_seed"):            # World panel and sidebar
        assert sum(c == ("prop", name) for c in calls) == 2, name
    assert ("menu", "FIRMAMENT_MT_weather_presets") in calls
    if rigged:
        assert any(c[0] == "label" and "Gone" in c[1] for c in calls)   # the warning row
        assert ("prop", "wetness") in calls                              # override shown editable


def test_preset_menu_draws_every_shipped_weather(scene):
    calls = []
    menu = type("M", (), {"layout": RecordingLayout(calls), "preset_operator": "firmament.weather_load"})()
    ui.FIRMAMENT_MT_weather_presets.draw(menu, _Ctx(scene))
    loads = [c for c in calls if c == ("operator", "firmament.weather_load")]
    assert len(loads) >= 9   # 8 presets + "Load Weather File..."


def test_ao_sphere_panel(scene):
    """Object properties > Firmament AO Sphere: its switch in the header, the settings, a warning
    row for a radius of 0; not on a lamp."""
    obj = bpy.data.objects.new("bush", None)
    scene.collection.objects.link(obj)
    cls = ui.FIRMAMENT_PT_ao_sphere
    assert cls.poll(_Ctx(scene, obj))
    lamp = bpy.data.objects.new("lamp", bpy.data.lights.new("lamp", "POINT"))
    assert not cls.poll(_Ctx(scene, lamp))
    calls = []
    panel = type("P", (), {"layout": RecordingLayout(calls)})()
    cls.draw_header(panel, _Ctx(scene, obj))
    cls.draw(panel, _Ctx(scene, obj))
    assert {("prop", p) for p in ("enabled", "radius", "strength", "offset")} <= set(calls)
    obj.firmament_ao.enabled, obj.firmament_ao.radius = True, 0.0
    calls.clear()
    cls.draw(panel, _Ctx(scene, obj))
    assert any(c[0] == "label" and "radius of 0" in c[1] for c in calls)


def test_reflection_probe_panel(scene):
    bpy.ops.firmament.reflection_probe_add()
    obj = bpy.context.view_layer.objects.active
    cls = ui.FIRMAMENT_PT_reflection_probe
    assert cls.poll(_Ctx(scene, obj))
    calls = []
    cls.draw(type("P", (), {"layout": RecordingLayout(calls)})(), _Ctx(scene, obj))
    assert ("prop", "size") in calls and ("operator", "firmament.reflection_probe_bake") in calls
    assert any(c[0] == "label" and "not baked" in c[1] for c in calls)


def test_fog_volume_add_panel_material_and_reload(scene, tmp_path):
    """Add > Firmament Fog Volume: a box with the shared material whose Attribute nodes read the
    object's own settings (each name resolves as an RNA path on the object, as Cycles and EEVEE look
    it up), its panel with a warning row for a zero scale, its settings kept through save and reload,
    and the Add menu lists it."""
    from bl_ext.user_default.firmament.addon import fog_volumes
    from bl_ext.user_default.firmament.operators import probe_ops
    calls = []
    probe_ops.menu_add(type("M", (), {"layout": RecordingLayout(calls)})(), bpy.context)
    assert ("operator", "firmament.fog_volume_add") in calls
    assert bpy.ops.firmament.fog_volume_add(density=0.25) == {'FINISHED'}
    obj = bpy.context.view_layer.objects.active
    assert obj.firmament_fog.is_volume and obj.firmament_fog.density == pytest.approx(0.25)
    mat = obj.data.materials[0]
    assert mat.name == fog_volumes.MATERIAL
    names = [n.attribute_name for n in mat.node_tree.nodes if n.bl_idname == "ShaderNodeAttribute"]
    assert sorted(names) == sorted(f"firmament_fog.{k}" for k in ("density", "color", "fade", "anisotropy"))
    for name in names:
        obj.path_resolve(name)                 # raises for a path that does not exist
    assert bpy.ops.firmament.fog_volume_add() == {'FINISHED'}
    assert bpy.context.view_layer.objects.active.data.materials[0] == mat          # one shared material
    cls = ui.FIRMAMENT_PT_fog_volume
    assert cls.poll(_Ctx(scene, obj)) and not cls.poll(_Ctx(scene, scene.camera))
    calls = []
    panel = type("P", (), {"layout": RecordingLayout(calls)})()
    cls.draw(panel, _Ctx(scene, obj))
    assert {("prop", p) for p in ("density", "color", "fade", "anisotropy")} <= set(calls)
    assert not any(c[0] == "label" and "zero scale" in c[1] for c in calls)
    obj.scale.y = 0.0
    calls.clear()
    cls.draw(panel, _Ctx(scene, obj))
    assert any(c[0] == "label" and "zero scale" in c[1] for c in calls)
    obj.firmament_fog.color, obj.firmament_fog.fade = (0.2, 0.4, 0.6), 0.05
    path, name = str(tmp_path / "fog.blend"), obj.name
    bpy.ops.wm.save_as_mainfile(filepath=path)
    bpy.ops.wm.open_mainfile(filepath=path)
    back = bpy.data.objects[name].firmament_fog
    assert back.is_volume and back.density == pytest.approx(0.25) and back.fade == pytest.approx(0.05)
    assert tuple(back.color) == pytest.approx((0.2, 0.4, 0.6))


def test_render_panel_shows_engine_settings_and_the_last_renders_problems(scene):
    """Render Properties > Firmament: the engine's settings, and what the last render reported
    (tests/gpu/test_engine_render.py checks that renders fill the report)."""
    from bl_ext.user_default.firmament.addon.engine import render_engine
    cls = render_engine.RENDER_PT_firmament
    assert (cls.bl_space_type, cls.bl_context) == ("PROPERTIES", "render")
    ctx = type("C", (), {"scene": scene, "engine": "FIRMAMENT"})()
    assert cls.poll(ctx)
    ctx.engine = "CYCLES"
    assert not cls.poll(ctx)
    render_engine.last_report[scene.name] = {
        "warnings": ["material 'Floor': node 'Noise Texture' into Roughness is not supported; using the socket value"],
        "error": "shader error: deferred_frag.glsl:3:20: 'x' undeclared", "timings": {"gbuffer": 0.012}}
    try:
        calls = []
        cls.draw(type("P", (), {"layout": RecordingLayout(calls)})(), _Ctx(scene))
    finally:
        render_engine.last_report.pop(scene.name, None)
    assert {("prop", p) for p in ("samples", "viewport_samples", "use_taa", "shadow_resolution",
                                   "local_shadow_resolution", "debug_view", "show_timings", "use_ssao",
                                   "use_ao_spheres")} <= set(calls)
    assert (("prop", "distance") in calls) == (scene.world is not None)     # the AO distance (Cycles' own)
    labels = [c[1] for c in calls if c[0] == "label"]
    assert any("deferred_frag.glsl:3" in t for t in labels)
    assert any("Noise Texture" in t for t in labels)
    assert any("gbuffer 12.0 ms" in t for t in labels)
