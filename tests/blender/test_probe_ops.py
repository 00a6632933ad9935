"""Probe grid objects, the bake operator and job: unsaved file, cancel/resume, stale and corrupt
caches, moving grids keeping their bake, undo, save/reload."""
import os

import numpy as np
import pytest

import bpy

from bl_ext.user_default.firmament.addon import probes
from bl_ext.user_default.firmament.core import probe_cache, probe_grid, sh


def add_grid(res=(2, 2, 2), samples=16, mode='SKY'):
    assert bpy.ops.firmament.probe_grid_add('EXEC_DEFAULT', True, resolution_x=res[0], resolution_y=res[1],
                                            resolution_z=res[2]) == {'FINISHED'}
    obj = bpy.context.view_layer.objects.active
    obj.firmament_probe.samples = samples
    obj.firmament_probe.mode = mode
    obj.location = (0.0, 0.0, 1.0)
    return obj


def add_box(name="wall", location=(1.5, 0.0, 1.0)):
    mesh = bpy.data.meshes.new(name)
    s = 0.5
    verts = [(x * s, y * s, z * s) for x in (-1, 1) for y in (-1, 1) for z in (-1, 1)]
    faces = [(0, 1, 3, 2), (4, 6, 7, 5), (0, 4, 5, 1), (2, 3, 7, 6), (0, 2, 6, 4), (1, 5, 7, 3)]
    mesh.from_pydata(verts, [], faces)
    obj = bpy.data.objects.new(name, mesh)
    obj.location = location
    bpy.context.scene.collection.objects.link(obj)
    return obj


@pytest.fixture
def saved(scene, tmp_path):
    path = str(tmp_path / "probes.blend")
    bpy.ops.wm.save_as_mainfile(filepath=path)
    return tmp_path


def test_add_grid_is_an_undoable_empty(scene):
    bpy.ops.ed.undo_push(message="before")
    before = set(o.name for o in bpy.data.objects)
    obj = add_grid(res=(3, 2, 2))
    assert obj.type == 'EMPTY' and obj.empty_display_type == 'CUBE'
    assert obj.firmament_probe.is_grid and tuple(obj.firmament_probe.resolution) == (3, 2, 2)
    assert obj.firmament_probe.uid.startswith("grid_")
    assert probes.probe_count(obj) == 12
    bpy.ops.ed.undo()
    assert set(o.name for o in bpy.data.objects) == before
    bpy.ops.ed.redo()
    assert any(o.firmament_probe.is_grid for o in bpy.data.objects)


def test_bake_refuses_an_unsaved_file(scene):
    bpy.ops.wm.read_homefile(use_empty=True)
    add_grid()
    assert bpy.data.filepath == ""
    # an operator's ERROR report reaches a Python caller as RuntimeError (the UI shows it as a report)
    with pytest.raises(RuntimeError, match="Save the .blend first"):
        bpy.ops.firmament.probe_bake(scope='ALL')


def test_cancel_keeps_finished_probes_and_resume_goes_on(saved):
    grid = add_grid(res=(2, 2, 2))
    add_box()
    job = probes.BakeJob(bpy.context.scene, [grid], chunk=3)
    assert job.total == 8
    job.step()                                   # 3 probes
    job.cancel()
    assert job.done and job.finished == 3
    g, msg = probes.load_grid(grid)
    assert g is None and "3 of 8" in msg
    resumed = probes.BakeJob(bpy.context.scene, [grid], chunk=3)
    assert resumed.grids[0]["resumed_from"] == 3
    resumed.run()
    assert resumed.chunks_baked == 2             # 3 + 3 + 2: only the two missing chunks
    g, msg = probes.load_grid(grid)
    assert msg == "" and isinstance(g, probe_grid.ProbeGrid)
    assert g.transfer.shape == (2, 2, 2, 9, 9)
    # the probes next to the wall see less sky than the identity
    assert np.all(g.transfer[..., 0, 0] < 1.0)
    # a second bake with nothing changed bakes nothing
    again = probes.BakeJob(bpy.context.scene, [grid])
    assert again.done and again.finished == 8


def test_operator_bakes_and_changes_make_the_bake_stale(saved):
    grid = add_grid()
    wall = add_box()
    assert bpy.ops.firmament.probe_bake(scope='ALL') == {'FINISHED'}
    folder = os.path.join(str(saved), probe_cache.CACHE_DIRNAME)
    path = probe_cache.entry_path(folder, grid.firmament_probe.uid)
    assert os.path.isfile(path) and os.path.basename(path).startswith(grid.firmament_probe.uid + ".")
    assert probes.load_grid(grid)[0] is not None
    wall.location.x += 0.5
    bpy.context.view_layer.update()
    g, msg = probes.load_grid(grid)
    assert g is None and "scene changed" in msg
    wall.location.x -= 0.5
    bpy.context.view_layer.update()
    assert probes.load_grid(grid)[0] is not None
    grid.firmament_probe.resolution = (3, 2, 2)
    g, msg = probes.load_grid(grid)
    assert g is None and ("grid" in msg or "probes" in msg)


def test_the_hour_changing_does_not_make_a_bake_stale(saved):
    """The rig's sun and moon move with the hour: the bake leaves them out (the transfers relight
    with them), so a grid baked at 10:00 is still current at 17:00; another lamp moving is a change."""
    scene = bpy.context.scene
    scene.firmament.time_mode = 'RATE'
    scene.firmament.time_of_day = 10.0
    scene.firmament.hours_per_second = 0.0
    assert bpy.ops.firmament.rig_add() == {'FINISHED'}
    bpy.ops.object.light_add(type='POINT', location=(0.0, 0.0, 3.0))
    lamp = bpy.context.active_object
    grid = add_grid()
    add_box()
    assert bpy.ops.firmament.probe_bake(scope='ALL') == {'FINISHED'}
    sun = scene.firmament.sun_object
    before = sun.matrix_world.copy()
    scene.firmament.time_of_day = 17.0
    scene.frame_set(scene.frame_current)
    bpy.context.view_layer.update()
    assert sun.matrix_world != before                        # the sun did move
    g, msg = probes.load_grid(grid)
    assert g is not None, msg
    lamp.location.x += 0.5
    bpy.context.view_layer.update()
    g, msg = probes.load_grid(grid)
    assert g is None and "scene changed" in msg


def test_corrupt_cache_falls_back_with_a_message(saved):
    grid = add_grid()
    probes.BakeJob(bpy.context.scene, [grid]).run()
    path = probe_cache.entry_path(os.path.join(str(saved), probe_cache.CACHE_DIRNAME), grid.firmament_probe.uid)
    with open(path, "r+b") as f:
        f.seek(200)
        f.write(b"\xff\x00\xff\x00")
    g, msg = probes.load_grid(grid)
    assert g is None and "checksum" in msg and grid.firmament_probe.uid in msg
    # and the panel draws it as a warning row, no exception
    assert any("checksum" in text for text in panel_labels(grid))
    os.remove(path)
    g, msg = probes.load_grid(grid)
    assert g is None and "missing" in msg
    assert any("missing" in text for text in panel_labels(grid))


def panel_labels(grid):
    """The label texts the probe grid's Object panel draws (test_ui's RNA-checked recording layout)."""
    from test_ui import RecordingLayout, _Ctx
    from bl_ext.user_default.firmament.addon import ui
    calls = []
    ui.FIRMAMENT_PT_probe_grid.draw(type("P", (), {"layout": RecordingLayout(calls)})(),
                                    _Ctx(bpy.context.scene, grid))
    return [c[1] for c in calls if c[0] == "label"]


def test_moving_grid_keeps_its_bake_when_its_wagon_turns(saved):
    wagon = bpy.data.objects.new("wagon", None)
    bpy.context.scene.collection.objects.link(wagon)
    wall = add_box("wagon wall", (0.8, 0.0, 1.0))
    wall.parent = wagon
    grid = add_grid()
    grid.parent = wagon
    outside = add_box("station", (-6.0, 0.0, 1.0))
    probes.BakeJob(bpy.context.scene, [grid]).run()
    g0, msg = probes.load_grid(grid)
    assert msg == ""
    wagon.rotation_euler = (0.0, 0.0, 1.2)
    wagon.location = (5.0, 3.0, 0.0)
    outside.location.x -= 1.0                  # outside the wagon's environment: does not matter
    bpy.context.view_layer.update()
    g1, msg = probes.load_grid(grid)
    assert msg == "", msg
    np.testing.assert_allclose(g1.transfer, g0.transfer)
    # the grid's rotation now turns its SH: the wall side faces another way in the world
    sky = np.zeros((9, 3))
    sky[0] = 1.0
    sky[3] = 0.8                                 # brighter towards +x
    p0 = probe_grid.probe_positions(g0).reshape(-1, 3)[:1]
    p1 = probe_grid.probe_positions(g1).reshape(-1, 3)[:1]
    n0 = np.array([[1.0, 0.0, 0.0]])
    r = g1.rotation
    e0 = probe_grid.irradiance([g0], p0, n0, sh.sh9_rotate(sky, r.T @ g0.rotation))
    e1 = probe_grid.irradiance([g1], p1, n0 @ r.T, sky)
    np.testing.assert_allclose(e1, e0, rtol=1e-6)


def test_grid_settings_survive_save_and_reload(saved):
    grid = add_grid(res=(3, 4, 2), mode='BOTH')
    grid.firmament_probe.priority = 7
    grid.firmament_probe.fade = (0.2, 0.3, 0.4)
    uid, name = grid.firmament_probe.uid, grid.name
    path = bpy.data.filepath
    bpy.ops.wm.save_mainfile()
    bpy.ops.wm.open_mainfile(filepath=path)
    p = bpy.data.objects[name].firmament_probe
    assert p.is_grid and tuple(p.resolution) == (3, 4, 2) and p.mode == 'BOTH' and p.priority == 7
    assert tuple(round(x, 5) for x in p.fade) == (0.2, 0.3, 0.4) and p.uid == uid


def terrain(scene, n=24, size=12.0):
    xs = np.linspace(-size / 2, size / 2, n)
    verts = [(x, y, 0.4 * np.sin(x) + 0.15 * y) for y in xs for x in xs]
    faces = [(j * n + i, j * n + i + 1, (j + 1) * n + i + 1, (j + 1) * n + i) for j in range(n - 1) for i in range(n - 1)]
    mesh = bpy.data.meshes.new("terrain")
    mesh.from_pydata(verts, [], faces)
    obj = bpy.data.objects.new("terrain", mesh)
    scene.collection.objects.link(obj)
    return obj


def test_fit_to_terrain_puts_probes_at_their_heights_and_undoes(scene):
    ground = terrain(scene)
    grid = add_grid(res=(4, 3, 3))
    grid.scale = (3.0, 2.0, 1.0)
    grid.firmament_probe.height_bottom, grid.firmament_probe.height_top = 0.5, 2.5
    bpy.context.view_layer.update()
    bpy.ops.ed.undo_push(message="before fit")
    ground.select_set(True)
    bpy.context.view_layer.objects.active = grid
    assert bpy.ops.firmament.probe_grid_fit_terrain('EXEC_DEFAULT', True) == {'FINISHED'}
    bpy.context.view_layer.update()
    pos = probes.probe_world_positions(grid).reshape(4, 3, 3, 3)
    surface = 0.4 * np.sin(pos[..., 0]) + 0.15 * pos[..., 1]
    # the terrain is a 24 x 24 mesh: its facets are within ~3 cm of the analytic surface
    np.testing.assert_allclose(pos[..., 2] - surface, np.broadcast_to([0.5, 1.5, 2.5], (4, 3, 3)), atol=0.05)
    sig_before = probes.grid_signature(grid)
    bpy.ops.ed.undo()
    grid = bpy.data.objects["Probe Grid"]
    assert probes.column_heights(grid) is None
    assert probes.grid_signature(grid) != sig_before


def test_probe_grids_from_a_navigation_mesh(scene):
    nav = terrain(scene, n=10, size=20.0)
    bpy.context.view_layer.objects.active = nav
    assert bpy.ops.firmament.probe_grids_from_navmesh('EXEC_DEFAULT', True, cell_size=2.0, layers=3,
                                                      height_bottom=0.5, height_top=2.5, max_probes=150) == {'FINISHED'}
    grids = [o for o in bpy.data.objects if o.type == 'EMPTY' and o.firmament_probe.is_grid]
    assert len(grids) >= 2
    bpy.context.view_layer.update()
    for g in grids:
        assert probes.probe_count(g) <= 150 and probes.column_heights(g) is not None
        pos = probes.probe_world_positions(g)
        surface = 0.4 * np.sin(pos[:, 0]) + 0.15 * pos[:, 1]
        assert np.all(pos[:, 2] - surface > 0.3) and np.all(pos[:, 2] - surface < 2.8)


def test_probes_inside_geometry_are_flagged_and_take_their_neighbours_light(saved):
    grid = add_grid(res=(3, 2, 2))
    grid.location, grid.scale = (0.0, 0.0, 1.0), (2.0, 1.0, 1.0)
    # a closed box around the middle column of probes (x = 0), the rest in the open
    block = add_box("block", (0.0, 0.0, 1.0))
    block.scale = (0.6, 3.0, 3.0)
    bpy.context.view_layer.update()
    job = probes.BakeJob(bpy.context.scene, [grid])
    job.run()
    valid = job.grids[0]["valid"].reshape(3, 2, 2)
    assert not valid[1].any() and valid[0].all() and valid[2].all()
    raw = job.grids[0]["transfer"].reshape(3, 2, 2, 9, 9)
    assert np.abs(raw[1, ..., 0, 0]).max() < 0.05                 # what they read inside: darkness
    g, msg = probes.load_grid(grid)
    assert msg == ""
    inside = g.transfer[1, ..., 0, 0]
    outside = g.transfer[[0, 2], ..., 0, 0]
    assert inside.min() > 0.5 * outside.min()                     # filled from the valid neighbours
