"""Scenes for the engine's global illumination against Cycles with full GI (issue 14): a closed grey
room with one window lit by the rig's late-morning sun and sky, and an outdoor yard, each with a
probe grid baked by the project's own operator. Cycles renders with several diffuse bounces, the
same sky world and sun lamp; the engine renders with its probes (or without, as before)."""
import math
import os

import bpy
import numpy as np

import engine_scenes as es


def grey(name="room grey", albedo=0.5):
    return es.principled(name, (albedo, albedo, albedo), 1.0, specular=0.0)


def slab(scene, name, centre, size, mat):
    bpy.ops.mesh.primitive_cube_add(size=1.0, location=centre)
    o = bpy.context.active_object
    o.name = name
    o.scale = size
    o.data.materials.append(mat)
    return o


def rig(scene, hour=10.5, month=6, day=21, clouds_at_start=True):
    props = scene.firmament
    props.latitude, props.longitude = 35.0, 135.0
    props.year, props.month, props.day = 2016, month, day
    props.utc_offset, props.use_dst = 9.0, False
    props.time_mode = 'RATE'
    props.time_of_day = hour
    props.hours_per_second = 0.0
    if not clouds_at_start:
        # rig_add draws a cloud dome first otherwise; one drawn there crashed llvmpipe after some
        # sequences of earlier tests (the fog tests ask for none)
        props.use_clouds = False
    bpy.ops.firmament.rig_add()
    scene.firmament.use_clouds = False
    scene.frame_set(1)


def cycles_gi(scene, samples=256, bounces=6):
    scene.cycles.samples = samples
    scene.cycles.max_bounces = bounces
    scene.cycles.diffuse_bounces = bounces
    scene.cycles.glossy_bounces = 2
    scene.cycles.transparent_max_bounces = 2
    scene.cycles.transmission_bounces = 2
    scene.cycles.use_denoising = False


def room(scene, width=96, height=64, north_window=False, month=6):
    """A closed 4 x 4 x 3 m room (walls 0.2 m), a 1.2 x 1.2 m window in its south wall (-y), the sun
    from the south-east at late morning; the camera inside near the north-west corner looking south-east.
    north_window: the room mirrored (the window in the north wall, +y; the camera in the south-west
    corner looking north-east), which a winter sun never shines through."""
    es._base_render_settings(scene)
    scene.render.resolution_x, scene.render.resolution_y = width, height
    scene.render.resolution_percentage = 100
    mat = grey()
    t = 0.2
    slab(scene, "floor", (0, 0, -t / 2), (4 + 2 * t, 4 + 2 * t, t), mat)
    slab(scene, "ceiling", (0, 0, 3 + t / 2), (4 + 2 * t, 4 + 2 * t, t), mat)
    slab(scene, "north", (0, 2 + t / 2, 1.5), (4 + 2 * t, t, 3), mat)
    slab(scene, "east", (2 + t / 2, 0, 1.5), (t, 4, 3), mat)
    slab(scene, "west", (-2 - t / 2, 0, 1.5), (t, 4, 3), mat)
    # the south wall with a window 1.2 m wide, from 0.9 m to 2.1 m high, centred
    y = -2 - t / 2
    slab(scene, "south left", (-1.3, y, 1.5), (1.4, t, 3), mat)
    slab(scene, "south right", (1.3, y, 1.5), (1.4, t, 3), mat)
    slab(scene, "south low", (0, y, 0.45), (1.2, t, 0.9), mat)
    slab(scene, "south high", (0, y, 2.55), (1.2, t, 0.9), mat)
    if north_window:
        for o in scene.objects:
            if o.type == 'MESH':
                o.location.y = -o.location.y
    es.add_mesh(scene, "primitive_plane_add", grey("ground", 0.3), size=60.0, location=(0, 0, -t - 0.001))
    if north_window:
        es.camera(scene, (-1.7, -1.7, 1.6), (math.radians(80), 0, math.radians(-40)), lens=16.0)
    else:
        es.camera(scene, (-1.7, 1.7, 1.6), (math.radians(80), 0, math.radians(-140)), lens=16.0)
    rig(scene, month=month)
    return scene


# the probe grids the GI tests bake over each scene: (centre, half extents, probes per axis)
YARD_GRID = ((0, 0.5, 1.6), (4.5, 4.0, 1.6), (5, 5, 2))
ROOM_GRID = ((0, 0, 1.5), (2.02, 2.02, 1.52), (4, 4, 3))


def add_grid(scene, centre, half, res, samples=64, mode='SKY'):
    assert bpy.ops.firmament.probe_grid_add('EXEC_DEFAULT', True, resolution_x=res[0], resolution_y=res[1],
                                            resolution_z=res[2]) == {'FINISHED'}
    g = bpy.context.view_layer.objects.active
    g.location = centre
    g.scale = half
    g.firmament_probe.samples = samples
    g.firmament_probe.mode = mode
    g.firmament_probe.fade = (0.1, 0.1, 0.1)
    bpy.context.view_layer.update()
    return g


def bake(tmp_path):
    bpy.ops.wm.save_as_mainfile(filepath=os.path.join(str(tmp_path), "gi.blend"))
    assert bpy.ops.firmament.probe_bake(scope='ALL') == {'FINISHED'}


def yard(scene, width=96, height=64):
    """Outdoors: a grey ground, a wall and three blocks (the bench-probes layout) under the rig's
    late-morning sun and sky; the camera looks at the blocks' shaded sides and the wall's shadow."""
    es._base_render_settings(scene)
    scene.render.resolution_x, scene.render.resolution_y = width, height
    scene.render.resolution_percentage = 100
    mat = grey("yard grey", 0.6)
    es.add_mesh(scene, "primitive_plane_add", grey("yard ground", 0.4), size=60.0)
    slab(scene, "wall", (2.5, 0.5, 1.5), (0.6, 6.0, 3.0), mat)
    slab(scene, "block a", (-2.0, 1.5, 0.5), (1.0, 1.0, 1.0), mat)
    slab(scene, "block b", (0.0, -1.0, 0.35), (1.6, 0.7, 0.7), mat)
    slab(scene, "block c", (-1.0, 2.5, 1.0), (0.8, 0.8, 2.0), mat)
    es.camera(scene, (3.0, -6.5, 3.0), (math.radians(68), 0, math.radians(20)), lens=24.0)
    rig(scene, hour=15.5)
    return scene


# --------------------------------------------------------------------------------------------
# The GI metrics (tests/gpu/test_engine_gi.py and tools/bench_gi.py score with these)
# --------------------------------------------------------------------------------------------

def indirect_mask(scene, tmp_dir):
    """(H, W) bool: pixels the sun does not light directly: Cycles' direct light (no bounces) with
    and without the rig's sun lamp differ by less than 2 % of the sunlit ground's radiance there."""
    sun = scene.firmament.sun_object
    saved = (scene.cycles.samples, scene.cycles.max_bounces)
    scene.cycles.samples, scene.cycles.max_bounces = 16, 0
    with_sun = es.render(scene, "CYCLES", os.path.join(str(tmp_dir), "direct.exr"))
    sun.hide_render = True
    without = es.render(scene, "CYCLES", os.path.join(str(tmp_dir), "direct_no_sun.exr"))
    sun.hide_render = False
    scene.cycles.samples, scene.cycles.max_bounces = saved
    sun_direct = (with_sun - without).mean(-1)
    return sun_direct < 0.02 * max(float(np.percentile(sun_direct, 99)), 1e-6)


def surface_mask(scene, tmp_dir):
    """(H, W) bool: pixels that see a surface, not the sky (a Cycles render with a transparent film:
    alpha > 0.5), so a metric over "indirect-lit" pixels does not count the background."""
    import OpenEXR
    saved = (scene.cycles.samples, scene.cycles.max_bounces, scene.render.film_transparent)
    scene.cycles.samples, scene.cycles.max_bounces, scene.render.film_transparent = 4, 0, True
    path = os.path.join(str(tmp_dir), "alpha.exr")
    try:
        es.render(scene, "CYCLES", path)
    finally:
        scene.cycles.samples, scene.cycles.max_bounces, scene.render.film_transparent = saved
    with OpenEXR.File(path) as f:
        ch = f.channels()
        alpha = np.asarray(ch["RGBA"].pixels, float)[..., 3] if "RGBA" in ch else np.asarray(ch["A"].pixels, float)
    return alpha[::-1] > 0.5 if alpha.ndim == 2 else alpha > 0.5


def scores(img, ref, mask):
    """(whole-image display PSNR in dB (es.psnr), mean relative error over `mask`) of `img` vs `ref`."""
    rel = float(np.abs(img[mask] - ref[mask]).mean() / ref[mask].mean())
    return es.psnr(img, ref), rel


def mean_ratio(img, ref, mask):
    """Mean radiance of `img` over `mask` divided by `ref`'s (1: as bright as the reference there)."""
    return float(img[mask].mean() / ref[mask].mean())
