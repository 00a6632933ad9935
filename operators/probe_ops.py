"""Probe grid operators: add a grid (Add menu), bake grids with Cycles (modal: progress, Esc); the
Add menu's other Firmament objects (reflection probes, fog volumes)."""
import bpy
import numpy as np
from bpy.props import EnumProperty, FloatProperty, IntProperty

from ..addon import fog_volumes, probes, reflection_probes
from ..core import probe_placement
from .modal_job import ModalJob

SCOPES = (('ACTIVE', "Active", "The active probe grid"),
          ('SELECTED', "Selected", "The selected probe grids"),
          ('ALL', "All", "Every probe grid in the scene"))


class FIRMAMENT_OT_probe_grid_add(bpy.types.Operator):
    """Add a Firmament light-probe grid (an Empty whose box is the grid)"""
    bl_idname = "firmament.probe_grid_add"
    bl_label = "Firmament Probe Grid"
    bl_options = {'REGISTER', 'UNDO'}

    resolution_x: IntProperty(name="X", default=4, min=2, max=64)
    resolution_y: IntProperty(name="Y", default=4, min=2, max=64)
    resolution_z: IntProperty(name="Z", default=2, min=2, max=64)

    def execute(self, context):
        obj = bpy.data.objects.new("Probe Grid", None)
        obj.empty_display_type = 'CUBE'
        obj.empty_display_size = 1.0
        obj.location = context.scene.cursor.location
        context.collection.objects.link(obj)
        p = obj.firmament_probe
        p.is_grid = True
        p.resolution = (self.resolution_x, self.resolution_y, self.resolution_z)
        probes.ensure_uid(obj)
        for o in context.selected_objects:
            o.select_set(False)
        obj.select_set(True)
        context.view_layer.objects.active = obj
        return {'FINISHED'}


class FIRMAMENT_OT_probe_bake(ModalJob, bpy.types.Operator):
    """Bake light-probe grids with Cycles (sky transfer and local lights). Esc cancels; finished
    probes are kept and the next bake resumes"""
    bl_idname = "firmament.probe_bake"
    bl_label = "Bake Probe Grids"
    bl_options = {'REGISTER'}     # writes files, not undoable data: the cache lives outside the .blend
    job_label, unit = "Probe bake", "probes"

    scope: EnumProperty(name="Grids", items=SCOPES, default='ALL')
    chunk: IntProperty(name="Probes per Step", default=64, min=1, max=4096,
                       description="Probes baked per Cycles call (the granularity of progress and Esc)")

    def _prepare(self, context):
        objs = probes.grid_objects(context.scene, self.scope, context)
        if not objs:
            self.report({'ERROR'}, "No Firmament probe grid to bake (add one with Add > Firmament Probe Grid)")
            return None
        try:
            return probes.BakeJob(context.scene, objs, chunk=self.chunk)
        except ValueError as exc:                 # unsaved file, unreadable cache folder
            self.report({'ERROR'}, str(exc))
            return None

    def _done(self, job):
        self.report({'INFO'}, f"Baked {job.total} probes in {len(job.grids)} grid(s)")
        return {'FINISHED'}

    def execute(self, context):
        job = self._prepare(context)
        if job is None:
            return {'CANCELLED'}
        try:
            job.run()
        except Exception as exc:  # a failed Cycles bake: what is finished stays on disk
            return self._failed(job, exc)
        return self._done(job)


def mesh_triangles(context, obj):
    """World-space (vertices (V, 3), triangles (T, 3)) of a mesh object as evaluated (modifiers applied)."""
    dg = context.evaluated_depsgraph_get()
    ev = obj.evaluated_get(dg)
    me = ev.to_mesh()
    try:
        me.calc_loop_triangles()
        co = np.empty(len(me.vertices) * 3, np.float32)
        me.vertices.foreach_get("co", co)
        tris = np.empty(len(me.loop_triangles) * 3, np.int32)
        me.loop_triangles.foreach_get("vertices", tris)
    finally:
        ev.to_mesh_clear()
    m = np.array([list(r) for r in obj.matrix_world], float)
    v = co.reshape(-1, 3).astype(float) @ m[:3, :3].T + m[:3, 3]
    return v, tris.reshape(-1, 3)


def _heights(p):
    nz = p.resolution[2]
    return np.linspace(p.height_bottom, p.height_top, nz)


class FIRMAMENT_OT_probe_grid_fit_terrain(bpy.types.Operator):
    """Fit the active probe grid to the selected terrain mesh: its columns follow the surface, probe
    layers at the grid's Lowest..Highest heights above it, over the grid's current footprint"""
    bl_idname = "firmament.probe_grid_fit_terrain"
    bl_label = "Fit to Terrain"
    bl_options = {'REGISTER', 'UNDO'}

    @classmethod
    def poll(cls, context):
        obj = context.active_object
        return obj is not None and obj.type == 'EMPTY' and obj.firmament_probe.is_grid

    def execute(self, context):
        grid = context.active_object
        terrains = [o for o in context.selected_objects if o.type == 'MESH']
        if len(terrains) != 1:
            self.report({'ERROR'}, "Select one terrain mesh together with the active probe grid")
            return {'CANCELLED'}
        p = grid.firmament_probe
        if p.height_top <= p.height_bottom:
            self.report({'ERROR'}, "The highest probe layer must be above the lowest")
            return {'CANCELLED'}
        corners = probes.probe_world_positions(grid)
        lo, hi = corners[:, :2].min(0), corners[:, :2].max(0)
        v, t = mesh_triangles(context, terrains[0])
        try:
            core_grid = probe_placement.fit_grid_to_terrain(v, t, lo, hi, tuple(p.resolution), _heights(p),
                                                            name=grid.name, priority=p.priority, fade=tuple(p.fade))
        except ValueError as exc:
            self.report({'ERROR'}, str(exc))
            return {'CANCELLED'}
        probes.set_from_core_grid(grid, core_grid)
        self.report({'INFO'}, f"{grid.name} follows {terrains[0].name}")
        return {'FINISHED'}


class FIRMAMENT_OT_probe_grids_from_navmesh(bpy.types.Operator):
    """Cover the active navigation mesh with terrain-following probe grids (one probe column every
    Cell Size metres, tiles of at most Max Probes)"""
    bl_idname = "firmament.probe_grids_from_navmesh"
    bl_label = "Probe Grids from Navigation Mesh"
    bl_options = {'REGISTER', 'UNDO'}

    cell_size: FloatProperty(name="Cell Size", default=2.0, min=0.05, unit='LENGTH')
    layers: IntProperty(name="Layers", default=3, min=2, max=64)
    height_bottom: FloatProperty(name="Lowest", default=0.5, unit='LENGTH')
    height_top: FloatProperty(name="Highest", default=4.0, unit='LENGTH')
    max_probes: IntProperty(name="Max Probes per Grid", default=4096, min=8)

    @classmethod
    def poll(cls, context):
        return context.active_object is not None and context.active_object.type == 'MESH'

    def execute(self, context):
        nav = context.active_object
        if self.height_top <= self.height_bottom:
            self.report({'ERROR'}, "The highest probe layer must be above the lowest")
            return {'CANCELLED'}
        v, t = mesh_triangles(context, nav)
        try:
            grids = probe_placement.fit_grids_to_navmesh(v, t, self.cell_size,
                                                         np.linspace(self.height_bottom, self.height_top, self.layers),
                                                         max_probes_per_grid=self.max_probes, name=nav.name)
        except ValueError as exc:
            self.report({'ERROR'}, str(exc))
            return {'CANCELLED'}
        for g in grids:
            obj = bpy.data.objects.new(f"Probe Grid {g.name}", None)
            obj.empty_display_type = 'CUBE'
            context.collection.objects.link(obj)
            obj.firmament_probe.is_grid = True
            probes.set_from_core_grid(obj, g)
            obj.firmament_probe.height_bottom, obj.firmament_probe.height_top = self.height_bottom, self.height_top
            probes.ensure_uid(obj)
        self.report({'INFO'}, f"{len(grids)} probe grid(s) over {nav.name}")
        return {'FINISHED'}


class FIRMAMENT_OT_reflection_probe_add(bpy.types.Operator):
    """Add a Firmament time-of-day reflection probe (an Empty: its location is the capture point,
    its scaled cube the room or area box of the parallax correction)"""
    bl_idname = "firmament.reflection_probe_add"
    bl_label = "Firmament Reflection Probe"
    bl_options = {'REGISTER', 'UNDO'}

    def execute(self, context):
        obj = bpy.data.objects.new("Reflection Probe", None)
        obj.empty_display_type = 'CUBE'
        obj.location = context.scene.cursor.location
        obj.scale = (2.0, 2.0, 1.5)
        context.collection.objects.link(obj)
        obj.firmament_reflection.is_probe = True
        for o in context.selected_objects:
            o.select_set(False)
        obj.select_set(True)
        context.view_layer.objects.active = obj
        return {'FINISHED'}


class FIRMAMENT_OT_reflection_probe_bake(bpy.types.Operator):
    """Bake the active reflection probe with Cycles (sky mask, local light, sun and sky) into
    //firmament_cache/"""
    bl_idname = "firmament.reflection_probe_bake"
    bl_label = "Bake Reflection Probe"
    bl_options = {'REGISTER'}     # writes files; the cache ID it may assign is all it changes

    @classmethod
    def poll(cls, context):
        obj = context.active_object
        return obj is not None and obj.firmament_reflection.is_probe

    def execute(self, context):
        obj = context.active_object
        try:
            path = reflection_probes.bake(context.scene, obj)
        except (ValueError, RuntimeError) as exc:
            self.report({'ERROR'}, str(exc))
            return {'CANCELLED'}
        self.report({'INFO'}, f"Baked {obj.name} -> {path}")
        return {'FINISHED'}


class FIRMAMENT_OT_fog_volume_add(bpy.types.Operator):
    """Add a Firmament fog volume: a box of fog with its own density, colour and fade, drawn by the
    Firmament engine, Cycles and EEVEE alike"""
    bl_idname = "firmament.fog_volume_add"
    bl_label = "Firmament Fog Volume"
    bl_options = {'REGISTER', 'UNDO'}

    density: FloatProperty(name="Density", default=0.1, min=0.0, soft_max=1.0, precision=4,
                           description="Extinction per metre inside the box")

    def execute(self, context):
        if context.collection is None:
            self.report({'ERROR'}, "No active collection to add the fog volume to")
            return {'CANCELLED'}
        obj = fog_volumes.new_volume(context, location=context.scene.cursor.location, density=self.density)
        for o in context.selected_objects:
            o.select_set(False)
        obj.select_set(True)
        context.view_layer.objects.active = obj
        return {'FINISHED'}


def menu_add(self, context):
    self.layout.operator(FIRMAMENT_OT_probe_grid_add.bl_idname, icon='LIGHTPROBE_VOLUME')
    self.layout.operator(FIRMAMENT_OT_reflection_probe_add.bl_idname, icon='LIGHTPROBE_SPHERE')
    self.layout.operator(FIRMAMENT_OT_fog_volume_add.bl_idname, icon='OUTLINER_DATA_VOLUME')


classes = (FIRMAMENT_OT_probe_grid_add, FIRMAMENT_OT_probe_bake, FIRMAMENT_OT_probe_grid_fit_terrain,
           FIRMAMENT_OT_probe_grids_from_navmesh, FIRMAMENT_OT_reflection_probe_add,
           FIRMAMENT_OT_reflection_probe_bake, FIRMAMENT_OT_fog_volume_add)
