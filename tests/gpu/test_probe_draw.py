"""Probe grids drawn by the viewport handler's function on llvmpipe: unbaked grids grey, a baked grid
shaded with its SH under the sky (an occluded probe darker than an open one)."""
import importlib
import json
import os
import gpu
import numpy as np
from mathutils import Matrix

import bpy
import harness

probes = importlib.import_module(harness.PKG + ".addon.probes")
probe_draw = importlib.import_module(harness.PKG + ".addon.probe_draw")
probe_cache = importlib.import_module(harness.PKG + ".core.probe_cache")


def render_top_view(scene, w=64, h=64):
    """Orthographic view from above over [-2, 2]^2; returns RGBA pixels (H, W, 4)."""
    target = gpu.types.GPUTexture((w, h), format="RGBA32F")
    depth = gpu.types.GPUTexture((w, h), format="DEPTH_COMPONENT32F")
    fb = gpu.types.GPUFrameBuffer(color_slots=(target,), depth_slot=depth)
    view = Matrix.Translation((0.0, 0.0, -10.0))
    proj = Matrix(((0.5, 0.0, 0.0, 0.0), (0.0, 0.5, 0.0, 0.0), (0.0, 0.0, -0.05, 0.0), (0.0, 0.0, 0.0, 1.0)))
    with fb.bind():
        fb.clear(color=(0.0, 0.0, 0.0, 0.0), depth=1.0)
        with gpu.matrix.push_pop():
            gpu.matrix.load_matrix(view)
            gpu.matrix.load_projection_matrix(proj)
            n = probe_draw.draw_grids(scene)
        buf = fb.read_color(0, 0, w, h, 4, 0, "FLOAT")
    return n, np.array(buf.to_list(), dtype=np.float32).reshape(h, w, 4)


def test_unbaked_and_baked_grids_draw(tmp_path):
    bpy.ops.wm.read_homefile(use_empty=True)
    scene = bpy.context.scene
    bpy.ops.wm.save_as_mainfile(filepath=str(tmp_path / "draw.blend"))
    assert bpy.ops.firmament.probe_grid_add('EXEC_DEFAULT', resolution_x=2, resolution_y=2, resolution_z=2) == {'FINISHED'}
    grid = bpy.context.view_layer.objects.active
    grid.firmament_probe.mode = 'SKY'
    grid.firmament_probe.samples = 8
    n, img = render_top_view(scene)
    assert n == 8
    lit = img[..., 3] > 0
    assert lit.sum() >= 4
    np.testing.assert_allclose(img[lit][:, :3], probe_draw.UNBAKED_RGBA[0], atol=1e-3)
    # bake it under a plain sky with a wall over two of the probes' columns, and give the draw a sky
    mesh = bpy.data.meshes.new("roof")
    mesh.from_pydata([(-2, -2, 2.2), (0, -2, 2.2), (0, 2, 2.2), (-2, 2, 2.2)], [], [(0, 1, 2, 3)])
    black = bpy.data.materials.new("black")
    black.diffuse_color = (0.0, 0.0, 0.0, 1.0)
    if black.node_tree is None:
        black.use_nodes = True
    black.node_tree.nodes["Principled BSDF"].inputs["Base Color"].default_value = (0.0, 0.0, 0.0, 1.0)
    mesh.materials.append(black)
    roof = bpy.data.objects.new("roof", mesh)
    scene.collection.objects.link(roof)
    probes.BakeJob(scene, [grid]).run()
    sky = np.zeros((9, 3))
    sky[0] = 10.0
    pos, col, baked = probe_draw.grid_draw_data(grid, scene, sky)
    assert baked
    under_roof = pos[:, 0] < 0
    # probes under the roof receive less sky from above than the open ones
    assert col[under_roof, 1].mean() < 0.8 * col[~under_roof, 1].mean()
    assert not np.allclose(col[:, :3], probe_draw.UNBAKED_RGBA[0])


def test_a_damaged_cache_draws_grey_dots_and_never_raises(tmp_path):
    bpy.ops.wm.read_homefile(use_empty=True)
    scene = bpy.context.scene
    bpy.ops.wm.save_as_mainfile(filepath=str(tmp_path / "damaged.blend"))
    assert bpy.ops.firmament.probe_grid_add('EXEC_DEFAULT', resolution_x=2, resolution_y=2,
                                            resolution_z=2) == {'FINISHED'}
    grid = bpy.context.view_layer.objects.active
    bpy.context.view_layer.update()
    folder = probes.cache_folder()
    probe_cache.write_grid(folder, grid.firmament_probe.uid, np.tile(np.eye(9), (8, 1, 1)), np.zeros((8, 9, 3)),
                           8, 8, *probes.signatures(scene, grid))
    path = os.path.join(folder, probe_cache.MANIFEST)
    good = json.loads(open(path, encoding="utf-8").read())
    for text in ("[" * 100000, "null", json.dumps({**good, "grids": {grid.firmament_probe.uid: 3}}),
                 json.dumps({**good, "version": probe_cache.FORMAT_VERSION + 1})):
        with open(path, "w", encoding="utf-8") as f:
            f.write(text)
        n, img = render_top_view(scene)        # draw_grids itself: all 8 dots, grey (no sky rig here), no exception
        assert n == 8
        lit = img[..., 3] > 0
        assert lit.sum() >= 4
        np.testing.assert_allclose(img[lit][:, :3], probe_draw.UNBAKED_RGBA[0], atol=1e-3)
