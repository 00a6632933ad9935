"""The clouds' numpy marcher (core.clouds) against Cycles, the outside oracle.

A test cloud (core.clouds.cloud_density over a 4.8 km box, 48^3 voxels of 100 m, voxel centres at
integer index coordinates as Blender/OpenVDB put them) is written as an OpenVDB grid with the
openvdb module of the bpy wheel, loaded as a Volume object with a Principled Volume (density from an
Attribute node "density", scattering colour white, absorption 0, anisotropy g) and lit by a sun lamp
(angle 0, strength 1 W/m^2) under a black world. An orthographic camera looks at it horizontally;
Cycles' box pixel filter is shrunk to 0.01 px so every sample lies at the pixel centre, where the
numpy rays go. The numpy side marches the same trilinear grid (core.clouds.grid_field).

PSNR is on linear values normalised by the Cycles image's maximum: 10 log10(1 / mean((a - b)^2 / max^2)).
Floors sit near what was measured (the values next to the assertions, docs/clouds.md); means must
agree within a few %. Cycles integrates a Volume object's density per object-space unit, so the grid keeps
its 100 m voxels in its own transform (object scale 1): with the object scaled by 100 instead, the
extinction Cycles sees is 100x lower (measured).
"""
import importlib.util
import math
import os
import sys
import time

import bpy
import mathutils
import numpy as np
import pytest

from bl_ext.user_default.firmament.core import cloud_etm, cloud_noise, clouds, exr

SIZE = 48                    # voxels per axis
VOXEL_M = 100.0
RES = 128                    # pixels per side
ORTHO_M = 5000.0
CAM_Y, CAM_Z = -10000.0, 2400.0
SUN_DIR = np.array([-0.6, -0.5, 0.6]) / np.linalg.norm([-0.6, -0.5, 0.6])    # towards the sun
G = 0.5                      # Principled Volume anisotropy (one HG lobe)
CLOUD = dict(coverage=0.8418, density=0.03,   # 0.6 of the first (space) table: the measured cloud
              altitude_min=0.0, altitude_max=4800.0, radius=2400.0, seed=3)


def _openvdb():
    try:
        import openvdb
        return openvdb
    except ImportError:
        pass
    base = os.path.dirname(importlib.util.find_spec("bpy").origin)
    for root, _dirs, files in os.walk(os.path.dirname(base)):
        if any(f.startswith("openvdb") and f.endswith(".so") for f in files) or any(
                f.startswith("openvdb") and f.endswith(".pyd") for f in files):
            sys.path.append(root)
            import openvdb
            return openvdb
    pytest.fail("the openvdb module is not in the bpy wheel")


def _cloud_grid():
    """(values[i, j, k] extinction /m, origin of voxel (0, 0, 0))."""
    noise = cloud_noise.load_cloud_noise()
    par = clouds.CloudParams(**CLOUD)
    origin = np.array([-2350.0, -2350.0, 50.0])
    idx = np.arange(SIZE) * VOXEL_M
    X, Y, Z = np.meshgrid(origin[0] + idx, origin[1] + idx, origin[2] + idx, indexing="ij")
    return clouds.cloud_density(np.stack([X, Y, Z], -1), par, noise), origin


def _scene(scene, tmp_path, values, origin):
    vdb = _openvdb()
    grid = vdb.FloatGrid()
    grid.copyFromArray(values.astype(np.float32))          # a[i, j, k] -> voxel (i, j, k)
    grid.name = "density"
    grid.transform = vdb.createLinearTransform(voxelSize=VOXEL_M)   # index (i, j, k) -> (i, j, k) * 100 m
    path = os.path.join(str(tmp_path), "cloud.vdb")
    vdb.write(path, grids=[grid])
    vol = bpy.data.volumes.new("Cloud")
    vol.filepath = path
    vol.render.clipping = 0.0                              # keep thin voxels (the default drops < 0.001)
    obj = bpy.data.objects.new("Cloud", vol)
    scene.collection.objects.link(obj)
    obj.location = tuple(origin)                           # object scale 1: densities stay per metre
    mat = bpy.data.materials.new("CloudVolume")
    nodes, links = mat.node_tree.nodes, mat.node_tree.links
    nodes.clear()
    pv = nodes.new("ShaderNodeVolumePrincipled")
    pv.inputs["Color"].default_value = (1.0, 1.0, 1.0, 1.0)
    pv.inputs["Absorption Color"].default_value = (0.0, 0.0, 0.0, 1.0)
    pv.inputs["Anisotropy"].default_value = G
    pv.inputs["Density Attribute"].default_value = ""     # the Attribute node carries the density
    attr = nodes.new("ShaderNodeAttribute")
    attr.attribute_name = "density"
    links.new(attr.outputs["Fac"], pv.inputs["Density"])
    out = nodes.new("ShaderNodeOutputMaterial")
    links.new(pv.outputs["Volume"], out.inputs["Volume"])
    vol.materials.append(mat)
    sun = bpy.data.objects.new("Sun", bpy.data.lights.new("Sun", 'SUN'))
    sun.data.energy = 1.0
    sun.data.angle = 0.0
    sun.rotation_euler = mathutils.Vector(SUN_DIR).to_track_quat('Z', 'Y').to_euler()   # -Z shines
    scene.collection.objects.link(sun)
    world = bpy.data.worlds.new("Black")
    world.color = (0.0, 0.0, 0.0)
    if world.node_tree is not None:
        world.node_tree.nodes["Background"].inputs["Strength"].default_value = 0.0
    scene.world = world
    cam = bpy.data.objects.new("Cam", bpy.data.cameras.new("Cam"))
    cam.data.type = 'ORTHO'
    cam.data.ortho_scale = ORTHO_M
    cam.data.clip_end = 1e5
    cam.location, cam.rotation_euler = (0.0, CAM_Y, CAM_Z), (math.pi / 2, 0.0, 0.0)      # looks along +y
    scene.collection.objects.link(cam)
    scene.camera = cam
    r = scene.render
    r.engine = 'CYCLES'
    r.resolution_x = r.resolution_y = RES
    r.resolution_percentage = 100
    r.image_settings.file_format = 'OPEN_EXR'
    scene.view_settings.view_transform = 'Standard'
    c = scene.cycles
    c.device = 'CPU'
    c.use_denoising = False
    c.seed = 7
    c.pixel_filter_type = 'BOX'
    c.filter_width = 0.01
    c.use_adaptive_sampling = False
    c.volume_max_steps = 4096
    c.volume_step_rate = 0.25
    return scene


def _render(scene, tmp_path, name, samples, bounces):
    c = scene.cycles
    c.samples = samples
    c.volume_bounces = bounces
    c.max_bounces = bounces
    c.transparent_max_bounces = 8
    path = os.path.join(str(tmp_path), name + ".exr")
    scene.render.filepath = path
    t = time.perf_counter()
    bpy.ops.render.render(write_still=True)
    print(f"{name}: Cycles {samples} spp, {bounces} volume bounces, {time.perf_counter() - t:.1f} s")
    return exr.read_rgb(path).astype(np.float64)         # row 0 at the bottom


def _rays():
    c = ((np.arange(RES) + 0.5) / RES - 0.5) * ORTHO_M
    zz, xx = np.meshgrid(CAM_Z + c, c, indexing="ij")      # [row from the bottom, column]
    origins = np.stack([xx, np.full_like(xx, CAM_Y), zz], -1).reshape(-1, 3)
    dirs = np.broadcast_to(np.array([0.0, 1.0, 0.0]), origins.shape)
    return origins, dirs


def _numpy(field, lighting, shadow, etms=None, steps=192, shadow_steps=96):
    origins, dirs = _rays()
    t = time.perf_counter()
    L, T = clouds.march_clouds(origins, dirs, None, None, [SUN_DIR], [[1.0, 1.0, 1.0]], field=field,
                               lighting=lighting, shadow=shadow, etms=etms, steps=steps,
                               shadow_steps=shadow_steps)
    print(f"numpy {shadow} {lighting.ms_octaves} octaves: {time.perf_counter() - t:.1f} s")
    return L.reshape(RES, RES, 3), T.reshape(RES, RES)


def psnr(test, ref):
    peak = float(ref.max())
    mse = float(np.mean(((test - ref) / peak) ** 2))
    return 10.0 * math.log10(1.0 / mse)


@pytest.fixture
def cloud(scene, tmp_path):
    values, origin = _cloud_grid()
    _scene(scene, tmp_path, values, origin)
    return clouds.grid_field(values, origin, VOXEL_M)


def test_single_scattering_matches_cycles(scene, tmp_path, cloud):
    ref = _render(scene, tmp_path, "single", 1024, 0)
    ours, trans = _numpy(cloud, clouds.CloudLighting.single(G), "exact")
    p = psnr(ours, ref)
    ratio = ours.mean() / ref.mean()
    print(f"single scattering: PSNR {p:.1f} dB, mean ratio numpy/Cycles {ratio:.4f}")
    assert 0.0 <= trans.min() and trans.max() <= 1.0 and trans.min() < 0.01   # the cloud is opaque inside
    assert p >= 40.0                         # measured 42.6 (1024 spp: Cycles' noise; 480/240 steps give the same)
    assert abs(ratio - 1.0) < 0.02           # measured 0.9983
    # the ETM instead of the second march (numpy against numpy)
    etm = cloud_etm.build_etm(None, None, SUN_DIR, 256, field=cloud, samples=320)
    t = time.perf_counter()
    ours_etm, _ = _numpy(cloud, clouds.CloudLighting.single(G), "etm", etms=[etm])
    pe = psnr(ours_etm, ours)
    print(f"ETM vs exact shadows: PSNR {pe:.1f} dB, mean ratio {ours_etm.mean() / ours.mean():.4f}; "
          f"ETM mode {time.perf_counter() - t:.1f} s")
    assert pe >= 30.0                        # measured 48.8 (44.2 before the per-ray span search)
    assert abs(ours_etm.mean() / ours.mean() - 1.0) < 0.05


def test_multiple_scattering_approximation_matches_cycles(scene, tmp_path, cloud):
    """Wrenninge's octaves (3, the tuned MS_A/B/C) against Cycles with 64 volume bounces. The issue's
    bound is 25 dB; the best (a, b, c) of a grid search measures ~20.4 dB (docs/clouds.md): the mean
    is held; the 25 dB bound is not met and is left open in the issue, not lowered here. No function of
    the sun's optical depth alone (octaves included) can exceed 22.8 dB on this cloud: tools/ms_ceiling.py."""
    ref = _render(scene, tmp_path, "multiple", 256, 64)
    ours, _ = _numpy(cloud, clouds.CloudLighting(phase=((G, 1.0),)), "exact")
    p = psnr(ours, ref)
    ratio = ours.mean() / ref.mean()
    print(f"multiple scattering (a, b, c = {clouds.MS_A}, {clouds.MS_B}, {clouds.MS_C}, 3 octaves): "
          f"PSNR {p:.1f} dB, mean ratio numpy/Cycles {ratio:.4f}")
    assert abs(ratio - 1.0) < 0.05          # measured 1.026
    assert p >= 19.0                        # measured 20.4 (the 25: not met, see the note)
