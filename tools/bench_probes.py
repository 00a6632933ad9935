"""`make bench-probes`: Firmament's probe grids against EEVEE's volume probes, same grids, same run.

Scene: a white diffuse ground, a wall and three blocks under the Firmament rig (tests/gpu/gi_scenes.rig:
Kyoto's latitude at the March equinox, clouds off; the clock set so that the sun stands at 30 deg).
The picture compared is the sky's light alone (the talk's indirect diffuse): the rig's sun and moon
lamps are off (hide_render) in every renderer, Cycles' reference included, so no one draws the
sun's direct light or its bounce; the engine's direct sun (shadow maps, scored in test_engine_oracle)
is not what a probe grid is for, and a full image against a full Cycles render is bench_gi's job.
The rig is used (not a bare sky world, as before issue 14) because the engine draws the Firmament
sky and lights its grids with it only under the rig's world. For grids of 64, 512 and 4096 probes over the same box it bakes
  - Firmament: a grid object baked by the project's operator (bpy.ops.firmament.probe_bake, 64 spp,
    the whole grid in one step: the PRT sky transfer and the sun transfer; probes inside geometry
    flagged and dilated), and
  - EEVEE: a Light Probe Volume of the same resolution (bpy.ops.object.lightprobe_cache_bake),
then compares the indirect diffuse each gives at the camera's visible surfaces with a Cycles path
traced reference (1024 spp): mean relative error of the rendered radiance over the pixels Cycles'
normal pass says are a surface. Three Firmament / EEVEE pictures:
  - Firmament, numpy: albedo/pi x the grid's irradiance (probes.load_grid, core.probe_grid.irradiance
    under the sky SH the engine uses, addon.probe_draw.sky_sh_of_frame) at each pixel's position and
    normal (Cycles' position and normal passes): the grid itself, no renderer in between;
  - Firmament, engine: the Firmament render engine (scene.render.engine = 'FIRMAMENT', 16 jittered
    frames) lit by the same bake read through sync.probe_grids_of (passes/probes.py), with its SSAO;
  - EEVEE: its render with the baked volume (16 samples; its own screen-space effects included);
    once also without any volume, to show what the bake adds (headless on llvmpipe little, and at
    sun 10 deg it adds error: bench_gi's check finds EEVEE's baked volume bringing an emitter's light
    at under 1 % of Cycles').
Then the sun moves to elevation 10 deg: Firmament relights the same bake (no re-bake), EEVEE must
re-bake (its volume stores the lighting, not a transfer): both are timed and scored again.
Writes out/bench/probes.png (per grid and sun: Cycles | Firmament numpy | Firmament engine | EEVEE,
the surfaces only, each row exposed alike from the reference's mean) and out/bench/probes.tsv.
A benchmark, not a test: it prints numbers.

Usage: python tools/bench_probes.py [--sizes 4 8 16] [--spp 1024] [--eevee-bake-samples 2048] [--out out/bench]
"""
import argparse
import math
import os
import sys
import tempfile
import time

HERE = os.path.dirname(os.path.abspath(__file__))
ROOT = os.path.dirname(HERE)
sys.path.insert(0, HERE)
sys.path.insert(0, os.path.join(ROOT, "tests", "gpu"))
import blender_env  # noqa: E402

RES = (160, 90)
BOX = ((0.0, 0.0, 1.5), (5.0, 4.0, 1.5))     # grid centre, half extents: from the ground (z = 0) to 3 m
ALBEDO = 0.8
ELEVATIONS = (30.0, 10.0)
ENGINE_FRAMES = 16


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
    d.inputs["Color"].default_value = (ALBEDO, ALBEDO, ALBEDO, 1.0)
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
    elif engine == 'FIRMAMENT':
        scene.firmament_render.samples = samples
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


def set_sun(bpy, scene, elevation):
    """Set the rig's clock (morning) so that the sun's apparent elevation is `elevation` degrees;
    returns the sky's radiance SH the probes' transfers take (as the engine's probes pass does)."""
    from bl_ext.user_default.firmament.addon import evaluation
    from bl_ext.user_default.firmament.addon.probe_draw import sky_sh_of_frame
    props = scene.firmament
    lo, hi = 3.0, 12.0                     # the sun rises in between and climbs through the morning
    for _ in range(40):
        props.time_of_day = 0.5 * (lo + hi)
        if evaluation.evaluate_scene(scene, scene.frame_current).sun_elevation < elevation:
            lo = props.time_of_day
        else:
            hi = props.time_of_day
    scene.frame_set(scene.frame_current)   # the frame handler applies it to the world (and the engine's evaluation)
    ev = evaluation.current(scene)
    return sky_sh_of_frame(ev.lighting.frame, evaluation.sky_luts()[0]), ev


def surfaces(layers):
    """(H*W,) bool: the pixels Cycles' normal pass says are a surface (not the sky)."""
    import numpy as np
    return np.linalg.norm(pick(layers, "Normal").reshape(-1, 3), axis=1) > 0.5


def rel_err(img, ref, valid):
    import numpy as np
    return float(np.mean(np.abs(img[valid] - ref[valid])) / np.mean(ref[valid]))


def rgb(layers):
    return pick(layers, "Combined").reshape(-1, 4)[:, :3]


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--sizes", type=int, nargs="+", default=[4, 8, 16], help="probes per axis of each grid")
    ap.add_argument("--spp", type=int, default=1024, help="Cycles samples of the reference")
    ap.add_argument("--eevee-bake-samples", type=int, default=2048, help="the volume's bake samples (EEVEE's default)")
    ap.add_argument("--out", default=os.path.join(ROOT, "out", "bench"))
    args = ap.parse_args()
    blender_env.install_extension()
    import bpy
    import numpy as np
    import engine_scenes as es
    import gi_scenes as gs
    from bl_ext.user_default.firmament.addon import probes
    from bl_ext.user_default.firmament.addon.engine import render_engine
    from bl_ext.user_default.firmament.core import probe_grid

    t_all = time.perf_counter()
    scene = build(bpy)
    gs.rig(scene, hour=9.0, month=3, day=20)
    scene.firmament.sun_object.hide_render = True           # the sky's light alone, in every renderer
    scene.firmament.moon_object.hide_render = True
    work = tempfile.mkdtemp(prefix="firmament-bench-probes-")
    bpy.ops.wm.save_as_mainfile(filepath=os.path.join(work, "bench_probes.blend"))   # //firmament_cache/

    results = []
    for el in ELEVATIONS:
        coeffs, ev = set_sun(bpy, scene, el)
        ref, t_ref = render(bpy, scene, 'CYCLES', args.spp, passes=True)
        results.append({"el": el, "hour": scene.firmament.time_of_day, "coeffs": coeffs, "ref": ref})
        print(f"reference: Cycles {args.spp} spp at sun {el:.0f} deg (azimuth {ev.sun_azimuth:.0f} deg, "
              f"{scene.firmament.time_of_day:.2f} h) in {t_ref:.1f} s", flush=True)
    # EEVEE with no volume probe at all (its world light, unoccluded but for its screen-space effects):
    # what a baked volume must improve on
    no_volume = []
    for r in results:
        set_sun(bpy, scene, r["el"])
        layers, _ = render(bpy, scene, 'BLENDER_EEVEE', 16)
        no_volume.append(rel_err(rgb(layers), rgb(r["ref"]), surfaces(r["ref"])))
    print(f"EEVEE without a volume probe: err {100 * no_volume[0]:.1f} % at sun {ELEVATIONS[0]:.0f} deg, "
          f"{100 * no_volume[1]:.1f} % at {ELEVATIONS[1]:.0f} deg", flush=True)
    set_sun(bpy, scene, ELEVATIONS[0])
    render(bpy, scene, 'FIRMAMENT', 1)                       # warm-up: shader compiles, the BRDF table

    centre, half = BOX
    header = (f"{'probes':>7} | {'Firmament bake':>14} | {'numpy 30':>8} {'engine 30':>9} | {'numpy 10':>8} "
              f"{'engine 10':>9} (relit, 0 s) | {'EEVEE bake':>10} {'err 30':>7} {'re-bake':>8} {'err 10':>7}")
    print(header)
    rows, tsv, engine_times = [], ["probes\tfirmament_bake_s\tnumpy_err_30\tengine_err_30\tnumpy_err_10\t"
                                   "engine_err_10\teevee_bake_30_s\teevee_err_30\teevee_bake_10_s\teevee_err_10\t"
                                   "engine_render_s"], []
    for k in args.sizes:
        res = (k, k, k)
        n = k ** 3
        set_sun(bpy, scene, ELEVATIONS[0])
        obj = gs.add_grid(scene, centre, half, res, samples=64, mode='SKY')
        obj.firmament_probe.fade = (0.05, 0.05, 0.05)
        bpy.context.view_layer.update()
        t = time.perf_counter()
        assert bpy.ops.firmament.probe_bake(scope='ALL', chunk=n) == {'FINISHED'}
        t_fm = time.perf_counter() - t
        fm_err, en_err, shown = [], [], []
        for r in results:
            set_sun(bpy, scene, r["el"])
            grid, msg = probes.load_grid(obj, scene)
            if grid is None:
                raise RuntimeError(f"the bake is not usable at sun {r['el']}: {msg}")
            valid = surfaces(r["ref"])
            pos = pick(r["ref"], "Position").reshape(-1, 3)
            nor = pick(r["ref"], "Normal").reshape(-1, 3)
            ref_rgb = rgb(r["ref"])
            numpy_img = np.zeros_like(ref_rgb)
            numpy_img[valid] = ALBEDO / math.pi * probe_grid.irradiance([grid], pos[valid], nor[valid], r["coeffs"])
            fm_err.append(rel_err(numpy_img, ref_rgb, valid))
            layers, dt = render(bpy, scene, 'FIRMAMENT', ENGINE_FRAMES)
            engine_times.append(dt)
            warnings = render_engine.last_report.get(scene.name, {}).get("warnings", [])
            if any("probe grid" in w for w in warnings):
                raise RuntimeError(f"the engine did not use the bake: {warnings}")
            engine_img = rgb(layers)
            en_err.append(rel_err(engine_img, ref_rgb, valid))
            shown.append([ref_rgb, numpy_img, engine_img])
        bpy.data.objects.remove(obj)
        # EEVEE: a volume probe of the same lattice over the same box
        lp = bpy.data.lightprobes.new("vol", 'VOLUME')
        lp.resolution_x, lp.resolution_y, lp.resolution_z = res
        lp.bake_samples = args.eevee_bake_samples
        vol = bpy.data.objects.new("vol", lp)
        vol.location, vol.scale = centre, half
        scene.collection.objects.link(vol)
        ee_err, ee_bake = [], []
        for r, pics in zip(results, shown):
            set_sun(bpy, scene, r["el"])
            scene.render.engine = 'BLENDER_EEVEE'
            for o in scene.objects:
                o.select_set(o == vol)
            bpy.context.view_layer.objects.active = vol
            t = time.perf_counter()
            bpy.ops.object.lightprobe_cache_bake(subset='ACTIVE')
            ee_bake.append(time.perf_counter() - t)
            layers, _ = render(bpy, scene, 'BLENDER_EEVEE', 16, passes=True)
            img = rgb(layers)
            ee_err.append(rel_err(img, rgb(r["ref"]), surfaces(r["ref"])))
            pics.append(img)
        bpy.ops.object.lightprobe_cache_free(subset='ACTIVE')
        bpy.data.objects.remove(vol)
        bpy.data.lightprobes.remove(lp)
        print(f"{n:7d} | {t_fm:12.1f} s | {100 * fm_err[0]:7.1f}% {100 * en_err[0]:8.1f}% | "
              f"{100 * fm_err[1]:7.1f}% {100 * en_err[1]:8.1f}%             | "
              f"{ee_bake[0]:8.1f} s {100 * ee_err[0]:6.1f}% {ee_bake[1]:6.1f} s {100 * ee_err[1]:6.1f}%", flush=True)
        tsv.append("\t".join(f"{v:.4f}" for v in (n, t_fm, fm_err[0], en_err[0], fm_err[1], en_err[1], ee_bake[0],
                                                   ee_err[0], ee_bake[1], ee_err[1], engine_times[-1])))
        for r, pics in zip(results, shown):
            valid = surfaces(r["ref"])
            exposure = math.log2(0.18 / float(rgb(r["ref"])[valid].mean()))
            row = []
            for img in pics:
                img = np.where(valid[:, None], img, 0.0).reshape(RES[1], RES[0], 3)
                row.append(es.display(img, exposure))
            rows.append(np.concatenate(row, 1))
    print("err: mean relative error of the sky-lit picture (the rig's sun and moon lamps off everywhere) vs Cycles "
          f"{args.spp} spp over the visible surfaces; numpy: albedo/pi x the grid's irradiance at Cycles' positions "
          "and normals; engine: the Firmament engine's render with the same bake; Firmament relights its bake for "
          "the new sun, EEVEE re-bakes.")
    print(f"engine render ({RES[0]}x{RES[1]}, {ENGINE_FRAMES} frames, warm): "
          f"median {sorted(engine_times)[len(engine_times) // 2]:.2f} s")
    os.makedirs(args.out, exist_ok=True)
    picture = os.path.join(args.out, "probes.png")
    es.write_png(picture, np.concatenate(rows, 0))
    with open(os.path.join(args.out, "probes.tsv"), "w") as f:
        f.write("\n".join(tsv) + "\n")
    print(f"picture (rows: each grid at sun {ELEVATIONS[0]:.0f} and {ELEVATIONS[1]:.0f} deg; Cycles | Firmament "
          f"numpy | Firmament engine | EEVEE): {picture}")
    print(f"bench-probes: {time.perf_counter() - t_all:.0f} s")


if __name__ == "__main__":
    main()
