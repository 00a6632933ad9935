"""`make bench-probes`: Firmament's probe grids against EEVEE's volume probes, same grids, same run.

Scene: a grey ground, a wall and three blocks, lit by the Firmament sky only (sun elevation 30 deg;
the sun's direct light is dynamic in both engines and left out). For grids of 64, 512 and 4096
probes over the same box, it bakes
  - Firmament: the PRT sky transfer with Cycles (addon.probe_bake, 64 spp; probes inside
    geometry flagged and dilated as addon.probes does), and
  - EEVEE: a Light Probe Volume of the same resolution (bpy.ops.object.lightprobe_cache_bake),
then compares the indirect diffuse each gives at the camera's visible surfaces with a Cycles path
traced reference (white diffuse everything, 1024 spp): mean relative error of the rendered
radiance. Firmament's picture is albedo/pi x the grid's irradiance at each pixel's position and
normal (Cycles position and normal passes); EEVEE's is its render with the baked volume. Then the
sun moves to elevation 10 deg: Firmament relights the same bake (no re-bake), EEVEE must re-bake
(its volume stores the lighting, not a transfer): both are timed and scored again.
A benchmark, not a test: it prints numbers.
"""
import math
import os
import sys
import tempfile
import time

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import blender_env  # noqa: E402

SIZES = ((4, 4, 4), (8, 8, 8), (16, 16, 16))
RES = (160, 90)
BOX = ((0.0, 0.0, 1.5), (5.0, 4.0, 1.5))     # grid centre, half extents: from the ground (z = 0) to 3 m


def direction(az_deg, el_deg):
    import numpy as np
    az, el = math.radians(az_deg), math.radians(el_deg)
    return np.array([math.sin(az) * math.cos(el), math.cos(az) * math.cos(el), math.sin(el)])


def build(bpy):
    bpy.ops.wm.read_homefile(use_empty=True)
    scene = bpy.context.scene
    scene.render.resolution_x, scene.render.resolution_y = RES
    scene.render.resolution_percentage = 100
    scene.view_settings.view_transform = 'Standard'
    mat = bpy.data.materials.new("white")
    nt = mat.node_tree
    nt.nodes.clear()
    d = nt.nodes.new("ShaderNodeBsdfDiffuse")
    d.inputs["Color"].default_value = (0.8, 0.8, 0.8, 1.0)
    out = nt.nodes.new("ShaderNodeOutputMaterial")
    nt.links.new(d.outputs[0], out.inputs["Surface"])

    def box(loc, size, name):
        bpy.ops.mesh.primitive_cube_add(location=loc)
        o = bpy.context.object
        o.name = name
        o.scale = size
        o.data.materials.append(mat)
    bpy.ops.mesh.primitive_plane_add(size=40.0)
    bpy.context.object.data.materials.append(mat)
    box((2.5, 0.5, 1.5), (0.3, 3.0, 1.5), "wall")
    box((-2.0, 1.5, 0.5), (0.5, 0.5, 0.5), "block a")
    box((0.0, -1.0, 0.35), (0.8, 0.35, 0.35), "block b")
    box((-1.0, 2.5, 1.0), (0.4, 0.4, 1.0), "block c")
    cam_data = bpy.data.cameras.new("cam")
    cam = bpy.data.objects.new("cam", cam_data)
    cam.location = (-7.0, -7.5, 4.5)
    cam.rotation_euler = (math.radians(68), 0.0, math.radians(-42))
    scene.collection.objects.link(cam)
    scene.camera = cam
    return scene


def read_exr_layers(path):
    """{pass name: (H, W, C) array} of a multilayer EXR (one part per pass in 5.3), rows top-down."""
    import OpenEXR
    import numpy as np
    out = {}
    with OpenEXR.File(path) as f:
        for part in f.parts:
            names = sorted(part.channels)
            if len(names) == 1:
                out[names[0]] = np.asarray(part.channels[names[0]].pixels, np.float32)
            else:
                base = names[0].rsplit(".", 1)[0]
                out[base] = np.stack([np.asarray(part.channels[n].pixels, np.float32) for n in names], -1)
    return out


def render(bpy, scene, engine, samples, passes=False):
    import numpy as np
    scene.render.engine = engine
    if engine == 'CYCLES':
        scene.cycles.samples = samples
        scene.cycles.use_denoising = False
        scene.cycles.device = 'CPU'
    else:
        scene.eevee.taa_render_samples = samples
    vl = scene.view_layers[0]
    vl.use_pass_normal = passes
    vl.use_pass_position = passes
    tmp = tempfile.mkdtemp(prefix="firmament-bench-")
    scene.render.image_settings.media_type = 'MULTI_LAYER_IMAGE'
    scene.render.image_settings.file_format = 'OPEN_EXR_MULTILAYER'
    scene.render.image_settings.color_depth = '32'
    scene.render.filepath = os.path.join(tmp, "r.exr")
    t = time.perf_counter()
    bpy.ops.render.render(write_still=True)
    dt = time.perf_counter() - t
    layers = read_exr_layers(scene.render.filepath)
    return layers, dt


def pick(layers, suffix):
    for k, v in layers.items():
        if k.endswith(suffix):
            return v
    raise KeyError(f"no layer ending in {suffix}: {sorted(layers)}")


def main():
    blender_env.install_extension()
    import bpy
    import numpy as np
    from bl_ext.user_default.firmament.addon import probe_bake
    from bl_ext.user_default.firmament.addon.nodes import sky_group
    from bl_ext.user_default.firmament.core import probe_fit, probe_grid, sky, sky_lut

    luts = sky_lut.load_luts(sky_group.DATA_DIR)
    scene = build(bpy)
    world, _ = sky_group.sky_world()
    scene.world = world

    def set_sun(el):
        frame = sky.sky_frame(direction(120.0, el), 0.78, luts, exposure=1.0)
        sky_group.set_frame(world, frame)
        return probe_fit.sky_sh(lambda d: sky.sky_radiance(d, frame, luts, camera=False), 48)

    results = []
    for el in (30.0, 10.0):
        coeffs = set_sun(el)
        ref, t_ref = render(bpy, scene, 'CYCLES', 1024, passes=True)
        results.append({"el": el, "coeffs": coeffs, "ref": ref, "t_ref": t_ref})
        print(f"reference: Cycles 1024 spp at sun {el:.0f} deg in {t_ref:.1f} s", flush=True)

    centre, half = BOX
    m = np.diag([*half, 1.0])
    m[:3, 3] = centre
    print(f"{'probes':>7} | {'Firmament bake':>14} {'err 30':>7} {'err 10 (relit)':>15} | "
          f"{'EEVEE bake':>10} {'err 30':>7} {'re-bake':>8} {'err 10':>7}")
    for res in SIZES:
        n = res[0] * res[1] * res[2]
        grid = probe_grid.ProbeGrid(resolution=res, matrix_world=m, fade=(0.05, 0.05, 0.05))
        pts = probe_grid.probe_positions(grid).reshape(-1, 3)
        t = time.perf_counter()
        transfer, _ = probe_bake.bake_probes(scene, pts, samples=64, local=False)
        valid = probe_bake.probe_validity(scene, pts).reshape(res)      # as BakeJob / load_grid do
        t_fm = time.perf_counter() - t
        grid.transfer = probe_grid.dilate_invalid(transfer.reshape(*res, 9, 9), valid)
        fm_err = []
        for r in results:
            pos = pick(r["ref"], "Position").reshape(-1, 3)
            nor = pick(r["ref"], "Normal").reshape(-1, 3)
            ref_rgb = pick(r["ref"], "Combined").reshape(-1, 4)[:, :3]
            valid = np.linalg.norm(nor, axis=1) > 0.5
            e = probe_grid.irradiance([grid], pos[valid], nor[valid], r["coeffs"])
            img = 0.8 / math.pi * e
            fm_err.append(float(np.mean(np.abs(img - ref_rgb[valid])) / np.mean(ref_rgb[valid])))
        # EEVEE: a volume probe of the same lattice over the same box
        lp = bpy.data.lightprobes.new("vol", 'VOLUME')
        lp.resolution_x, lp.resolution_y, lp.resolution_z = res
        obj = bpy.data.objects.new("vol", lp)
        obj.location, obj.scale = centre, half
        scene.collection.objects.link(obj)
        ee_err, ee_bake = [], []
        for r in results:
            set_sun(r["el"])
            scene.render.engine = 'BLENDER_EEVEE'
            for o in scene.objects:
                o.select_set(o == obj)
            bpy.context.view_layer.objects.active = obj
            t = time.perf_counter()
            bpy.ops.object.lightprobe_cache_bake(subset='ACTIVE')
            ee_bake.append(time.perf_counter() - t)
            layers, _ = render(bpy, scene, 'BLENDER_EEVEE', 16, passes=True)
            img = pick(layers, "Combined").reshape(-1, 4)[:, :3]
            nor = pick(r["ref"], "Normal").reshape(-1, 3)
            valid = np.linalg.norm(nor, axis=1) > 0.5
            ref_rgb = pick(r["ref"], "Combined").reshape(-1, 4)[:, :3]
            ee_err.append(float(np.mean(np.abs(img[valid] - ref_rgb[valid])) / np.mean(ref_rgb[valid])))
        bpy.ops.object.lightprobe_cache_free(subset='ACTIVE')
        bpy.data.objects.remove(obj)
        bpy.data.lightprobes.remove(lp)
        print(f"{n:7d} | {t_fm:12.1f} s {100 * fm_err[0]:6.1f}% {100 * fm_err[1]:8.1f}% (0 s) | "
              f"{ee_bake[0]:8.1f} s {100 * ee_err[0]:6.1f}% {ee_bake[1]:6.1f} s {100 * ee_err[1]:6.1f}%", flush=True)
    print("err: mean relative error of the indirect-only picture vs Cycles 1024 spp; Firmament relights its "
          "bake for the new sun, EEVEE re-bakes.")


if __name__ == "__main__":
    main()
