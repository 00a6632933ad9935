"""`make bench-gi`: the engine's global illumination and EEVEE's on the engine GI acceptance's scenes,
against Cycles with full GI, same process, same metric.

A benchmark, not a test: it prints numbers side by side. The scenes are tests/gpu/gi_scenes.py's
(imported, not copied): the yard (ground, wall, blocks) and the closed room with one window, the
rig's sun and sky, at the resolutions, grid boxes and samples tests/gpu/test_engine_gi.py uses, so
the engine's rows reproduce the test's numbers. Full images are compared, the sun's direct light
included in every renderer, as the acceptance asks. For each scene it renders

  - Cycles with full GI (gi_scenes.cycles_gi: 6 diffuse bounces): the reference;
  - the Firmament engine with the sky alone, then with a probe grid over gi_scenes.YARD_GRID /
    ROOM_GRID baked by the project's operator (bpy.ops.firmament.probe_bake); in the room also with
    the grid's Sun Bounce off, as the test does;
  - EEVEE without any probe (its world light), then with a Light Probe Volume of the same lattice
    over the same box, baked by bpy.ops.object.lightprobe_cache_bake (EEVEE's defaults but for the
    bake samples, --eevee-bake-samples 256 instead of 2048: the room's bake takes ~10 min at 2048 here
    and the scores are the same within 0.02 dB), rendered with ray tracing off (its light-probe
    pipeline), on (Screen-Trace; EEVEE's default max roughness 0.5 sends every surface here, all
    rough, to the horizon-scan "fast GI"), and on for every surface (trace_max_roughness = 1);

and prints, per renderer, the acceptance's metric (gi_scenes.indirect_mask / scores / mean_ratio,
shared with the test): whole-image display PSNR, mean relative error over the indirect-lit pixels
(those the sun does not reach directly), their mean radiance over Cycles', and the render time
(warm: each engine renders once first; bakes timed apart).

First it checks what a baked volume brings in EEVEE on this machine (eevee_volume_check): a floor
lit only by an emissive panel, which EEVEE can only light through its probes. Headless on llvmpipe
(bpy 5.3) the baked volume gives that floor under 1 % of Cycles' light, and the volume changes the
room by 5 %: EEVEE's volume bake does not work here, so its rows measure its world light and
screen-space effects, not its probes. Writes out/bench/gi.png (per scene: Cycles | Firmament grid |
EEVEE volume + ray tracing, x3) and out/bench/gi.tsv.

Usage: python tools/bench_gi.py [--eevee-samples 16] [--engine-samples 4] [--eevee-bake-samples 256]
                                [--out out/bench]
"""
import argparse
import os
import sys
import tempfile
import time

HERE = os.path.dirname(os.path.abspath(__file__))
ROOT = os.path.dirname(HERE)
sys.path.insert(0, HERE)
sys.path.insert(0, os.path.join(ROOT, "tests", "gpu"))
import blender_env  # noqa: E402

# what tests/gpu/test_engine_gi.py renders: scene builder, resolution, grid, grid bake samples, Cycles spp
SCENES = (("yard", "yard", (80, 48), "YARD_GRID", 32, 128),
          ("room", "room", (64, 40), "ROOM_GRID", 32, 128))


def timed(fn):
    t = time.perf_counter()
    out = fn()
    return out, time.perf_counter() - t


def eevee_volume(bpy, scene, centre, half, res, bake_samples):
    """A Light Probe Volume of resolution `res` over the box (centre, half extents), baked; bake seconds."""
    lp = bpy.data.lightprobes.new("bench volume", 'VOLUME')
    lp.resolution_x, lp.resolution_y, lp.resolution_z = res
    lp.bake_samples = bake_samples
    obj = bpy.data.objects.new("bench volume", lp)
    obj.location, obj.scale = centre, half
    scene.collection.objects.link(obj)
    scene.render.engine = 'BLENDER_EEVEE'
    for o in scene.objects:
        o.select_set(o == obj)
    bpy.context.view_layer.objects.active = obj
    _, dt = timed(lambda: bpy.ops.object.lightprobe_cache_bake(subset='ACTIVE'))
    return obj, dt


def eevee_volume_check(bpy, es, tmp):
    """What a baked Light Probe Volume brings in EEVEE on this machine: a grey floor under a downward
    emissive panel (5 W/m2 sr, 2 x 2 m, 1 m up) in a black world, which EEVEE lights only through
    its probes (an emissive mesh is no lamp there); Cycles lights it directly. (mean floor radiance:
    EEVEE without the volume, EEVEE with it baked, Cycles)."""
    import math
    scene = blender_env.new_scene()
    es._base(scene, 48, 32)
    es.add_mesh(scene, "primitive_plane_add", es.principled("check floor", (0.8, 0.8, 0.8), 1.0, specular=0.0),
                size=6.0)
    mat = bpy.data.materials.new("check emitter")
    mat.use_nodes = True
    nt = mat.node_tree
    nt.nodes.clear()
    emit = nt.nodes.new("ShaderNodeEmission")
    emit.inputs["Strength"].default_value = 5.0
    nt.links.new(emit.outputs[0], nt.nodes.new("ShaderNodeOutputMaterial").inputs["Surface"])
    es.add_mesh(scene, "primitive_plane_add", mat, size=2.0, location=(0, 0, 1.0), rotation=(math.pi, 0, 0))
    es.camera(scene, (0, -5, 3), (math.radians(60), 0, 0), lens=30.0)
    scene.eevee.taa_render_samples = 2
    floor = lambda img: float(img[img.shape[0] // 2:].mean())   # noqa: E731 - the lower half: the floor
    before = floor(es.render(scene, "BLENDER_EEVEE", os.path.join(tmp, "check_a.exr")))
    eevee_volume(bpy, scene, (0, 0, 0.6), (3, 3, 0.6), (6, 6, 3), 256)
    after = floor(es.render(scene, "BLENDER_EEVEE", os.path.join(tmp, "check_b.exr")))
    scene.cycles.max_bounces = scene.cycles.diffuse_bounces = 4
    cycles = floor(es.render(scene, "CYCLES", os.path.join(tmp, "check_c.exr")))
    return before, after, cycles


def run_scene(bpy, es, gs, name, build, size, grid, bake_samples, spp, args, tmp, warm):
    scene = getattr(gs, build)(blender_env.new_scene(), *size)
    path = lambda tag: os.path.join(tmp, f"{name}_{tag}.exr")   # noqa: E731
    mask = gs.indirect_mask(scene, tmp)
    gs.cycles_gi(scene, spp)
    ref, t_ref = timed(lambda: es.render(scene, "CYCLES", path("cycles")))
    rows = [("Cycles, full GI (reference)", ref, t_ref, None)]
    scene.firmament_render.samples = args.engine_samples
    if "firmament" not in warm:
        es.render(scene, "FIRMAMENT", path("warm"))          # shader compiles, the BRDF table
        warm.add("firmament")
    img, dt = timed(lambda: es.render(scene, "FIRMAMENT", path("sky_only")))
    rows.append(("Firmament, sky only", img, dt, None))
    centre, half, res = getattr(gs, grid)
    g = gs.add_grid(scene, centre, half, res, samples=bake_samples)
    _, t_bake = timed(lambda: gs.bake(tmp))
    bpy.context.view_layer.update()
    firmament, dt = timed(lambda: es.render(scene, "FIRMAMENT", path("grid")))
    from bl_ext.user_default.firmament.addon.engine import render_engine
    stale = [w for w in render_engine.last_report.get(scene.name, {}).get("warnings", []) if "probe grid" in w]
    if stale:
        raise RuntimeError(f"{name}: the engine did not use the bake: {stale}")
    rows.append((f"Firmament, probe grid {'x'.join(map(str, res))}", firmament, dt, t_bake))
    if name == "room":
        g.firmament_probe.use_sun_bounce = False
        img, dt = timed(lambda: es.render(scene, "FIRMAMENT", path("grid_no_sun_bounce")))
        rows.append(("Firmament, probe grid, Sun Bounce off", img, dt, None))

    ee = scene.eevee
    ee.taa_render_samples = args.eevee_samples
    if "eevee" not in warm:
        scene.render.engine = 'BLENDER_EEVEE'
        es.render(scene, "BLENDER_EEVEE", path("eevee_warm"))
        warm.add("eevee")
    ee.use_raytracing = False
    img, dt = timed(lambda: es.render(scene, "BLENDER_EEVEE", path("eevee_world")))
    rows.append(("EEVEE, no volume probe, ray tracing off", img, dt, None))
    _, t_vol = eevee_volume(bpy, scene, centre, half, res, args.eevee_bake_samples)
    img, dt = timed(lambda: es.render(scene, "BLENDER_EEVEE", path("eevee_probes")))
    rows.append(("EEVEE, volume probe, ray tracing off", img, dt, t_vol))
    ee.use_raytracing = True
    ee.ray_tracing_method = 'SCREEN'
    ee.use_fast_gi = True
    ee.fast_gi_method = 'GLOBAL_ILLUMINATION'
    eevee_rt, dt = timed(lambda: es.render(scene, "BLENDER_EEVEE", path("eevee_rt")))
    rows.append(("EEVEE, volume probe + ray tracing (fast GI)", eevee_rt, dt, None))
    ee.ray_tracing_options.trace_max_roughness = 1.0
    img, dt = timed(lambda: es.render(scene, "BLENDER_EEVEE", path("eevee_rt_all")))
    rows.append(("EEVEE, volume probe + ray tracing (all traced)", img, dt, None))
    return rows, ref, mask, [ref, firmament, eevee_rt]


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--eevee-samples", type=int, default=16)
    ap.add_argument("--engine-samples", type=int, default=4, help="jittered frames (the test's 4)")
    ap.add_argument("--eevee-bake-samples", type=int, default=256,
                    help="the Light Probe Volume's bake samples (EEVEE's default 2048 takes ~10 min for the room "
                         "here and changes nothing measurable: see the check this prints)")
    ap.add_argument("--out", default=os.path.join(ROOT, "out", "bench"))
    args = ap.parse_args()
    blender_env.install_extension()
    import bpy
    import numpy as np
    import engine_scenes as es
    import gi_scenes as gs

    t_all = time.perf_counter()
    os.makedirs(args.out, exist_ok=True)
    warm, pictures, tsv = set(), [], ["scene\trenderer\tpsnr_db\trel_err_indirect\tmean_ratio_indirect\trender_s\tbake_s"]
    with tempfile.TemporaryDirectory(prefix="firmament-bench-gi-") as tmp:
        before, after, cycles = eevee_volume_check(bpy, es, tmp)
    print(f"EEVEE volume-bake check: a floor lit only by an emissive panel, which EEVEE draws through its probes "
          f"alone: EEVEE {before:.4f} without the volume, {after:.4f} with it baked; Cycles {cycles:.4f} "
          f"(EEVEE / Cycles = {after / cycles:.3f}: "
          f"{'the bake works' if after > 0.5 * cycles else 'the baked volume brings almost no light here'})",
          flush=True)
    for name, build, size, grid, bake_samples, spp in SCENES:
        with tempfile.TemporaryDirectory(prefix="firmament-bench-gi-") as tmp:
            rows, ref, mask, shown = run_scene(bpy, es, gs, name, build, size, grid, bake_samples, spp, args, tmp, warm)
        print(f"\n{name}, {size[0]}x{size[1]}, {100 * mask.mean():.0f} % of the pixels indirect-lit; "
              f"Cycles {spp} spp, Firmament {args.engine_samples} frames, EEVEE {args.eevee_samples} samples")
        print(f"  {'renderer':<48}{'PSNR dB':>8}{'rel err':>9}{'mean':>7}{'render s':>10}{'bake s':>8}")
        for label, img, dt, bake in rows:
            db, rel = gs.scores(img, ref, mask)
            ratio = gs.mean_ratio(img, ref, mask)
            b = f"{bake:8.1f}" if bake is not None else f"{'':>8}"
            if img is ref:
                print(f"  {label:<48}{'':>8}{'':>9}{'':>7}{dt:10.2f}{b}")
            else:
                print(f"  {label:<48}{db:8.2f}{100 * rel:8.1f}%{ratio:7.2f}{dt:10.2f}{b}")
            tsv.append(f"{name}\t{label}\t{db:.2f}\t{rel:.4f}\t{ratio:.4f}\t{dt:.3f}\t{'' if bake is None else f'{bake:.2f}'}")
        pictures.append(np.concatenate([es.display(i) for i in shown], 1))
        sys.stdout.flush()
    width = max(p.shape[1] for p in pictures)
    pictures = [np.pad(p, ((0, 0), (0, width - p.shape[1]), (0, 0))) for p in pictures]
    picture = os.path.join(args.out, "gi.png")
    es.write_png(picture, np.repeat(np.repeat(np.concatenate(pictures, 0), 3, 0), 3, 1))
    with open(os.path.join(args.out, "gi.tsv"), "w") as f:
        f.write("\n".join(tsv) + "\n")
    print("\nPSNR: whole image as displayed (Standard view, peak 1); rel err: mean |image - Cycles| / mean Cycles "
          "over the indirect-lit pixels; mean: the image's mean radiance there over Cycles'. Full images: the "
          "sun's direct light is in every renderer.")
    print(f"picture (per scene: Cycles | Firmament grid | EEVEE volume + ray tracing, fast GI): {picture}")
    print(f"bench-gi: {time.perf_counter() - t_all:.0f} s")


if __name__ == "__main__":
    main()
