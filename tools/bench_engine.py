"""`make bench-engine`: the Firmament engine against EEVEE on the demo scene, same process, llvmpipe.

A benchmark, not a test. Renders the demo scene (tools/demo_scene.py, the rig at noon) at
640x360 with `bpy.ops.render.render()`: first one warm-up frame per engine (shader compiles),
then FRAMES timed frames each - Firmament with 1 frame per render (no TAA accumulation) and EEVEE
with 1 sample - and prints both medians, their ratio, and Firmament's per-pass times (a separate
profiled run: the GPU is waited for after every pass). The goal is Firmament >= 20x faster
per frame. Also renders three of the engine tests' scenes (tests/gpu/engine_scenes.py: spheres
over roughness x metallic, shadows, textures) with Cycles and Firmament and prints their display
PSNR, so speed and quality are read side by side; writes out/bench/engine.tsv and
out/bench/engine_vs_cycles.png (Cycles | Firmament | x4 difference).

Usage: python tools/bench_engine.py [--width 640] [--height 360] [--frames 5] [--out out/bench]
"""
import argparse
import os
import statistics
import sys
import time

HERE = os.path.dirname(os.path.abspath(__file__))
ROOT = os.path.dirname(HERE)
sys.path.insert(0, HERE)
sys.path.insert(0, os.path.join(ROOT, "tests", "gpu"))
import blender_env  # noqa: E402

FRAME = 121      # the demo day's noon


def timed_renders(bpy, scene, engine, frames):
    scene.render.engine = engine
    t0 = time.perf_counter()
    bpy.ops.render.render()
    warm = time.perf_counter() - t0
    times = []
    for _ in range(frames):
        t0 = time.perf_counter()
        bpy.ops.render.render()
        times.append(time.perf_counter() - t0)
    return warm, times


def sky_env_costs(bpy, scene, width, height):
    """(full, one level) seconds of the sky_env pass: a new sky drawn whole, then amortised."""
    from bl_ext.user_default.firmament.addon.engine import pipeline, sync
    pipe = pipeline.Pipeline(pipeline.Settings(taa=False, profile=True, amortise_sky_env=True))
    fulls, levels = [], []
    for k in range(4):
        scene.frame_set(FRAME + k)
        depsgraph = bpy.context.evaluated_depsgraph_get()
        cam = sync.camera_from_object(scene.camera.evaluated_get(depsgraph), depsgraph, width, height)
        data = sync.SceneSync().sync(depsgraph, cam)
        if k == 0:
            pipe.render_frame(data, width, height)                     # warm-up (compiles)
            fresh = pipeline.Pipeline(pipeline.Settings(taa=False, profile=True))
            fresh.render_frame(data, width, height)
            continue
        fresh = pipeline.Pipeline(pipeline.Settings(taa=False, profile=True))
        fresh.render_frame(data, width, height)
        fulls.append(fresh.timings["sky_env"])
        pipe.render_frame(data, width, height)
        levels.append(pipe.timings["sky_env"])
    scene.frame_set(FRAME)
    return statistics.median(fulls), statistics.median(levels)


def fog_costs(bpy, scene, frames, fog_off_median, eevee_median):
    """The froxel fog's passes with the weather's near fog on (the Fog preset's 10:00 density),
    against the frame without it (issue 15's goal: fog on costs at most 40 % of the frame)."""
    o = scene.firmament.overrides
    saved = (o.use_vollight_fog_density, o.vollight_fog_density)
    o.use_vollight_fog_density, o.vollight_fog_density = True, 0.015
    scene.frame_set(scene.frame_current)
    try:
        scene.firmament_render.show_timings = False
        _, times = timed_renders(bpy, scene, "FIRMAMENT", frames)
        fog_ms = _fog_pass_times(bpy, scene, frames)
    finally:
        o.use_vollight_fog_density, o.vollight_fog_density = saved
        scene.frame_set(scene.frame_current)
    on = statistics.median(times)
    share = (on - fog_off_median) / on if on > 0 else 0.0
    print(f"froxel fog on (density 0.015 /m): frame {on:.3f} s vs {fog_off_median:.3f} s off; fog pass "
          f"{statistics.median(fog_ms) * 1000:.1f} ms profiled (froxels computed; a 1-sample F12 render computes "
          f"them in its SSR priming frame and reuses them); fog's share of the frame {share * 100:.0f} % "
          f"(goal <= 40 %: {'met' if share <= 0.40 else 'NOT met'}); EEVEE / Firmament with the fog "
          f"{eevee_median / on:.1f}x")


def _fog_pass_times(bpy, scene, frames):
    """Seconds of the fog pass when it computes its froxels: a fresh profiled pipeline's first frame."""
    from bl_ext.user_default.firmament.addon.engine import pipeline, sync
    depsgraph = bpy.context.evaluated_depsgraph_get()
    w, h = scene.render.resolution_x, scene.render.resolution_y
    cam = sync.camera_from_object(scene.camera.evaluated_get(depsgraph), depsgraph, w, h)
    data = sync.SceneSync().sync(depsgraph, cam)
    out = []
    for _ in range(frames):
        pipe = pipeline.Pipeline(pipeline.Settings(taa=False, profile=True))
        pipe.render_frame(data, w, h)
        out.append(pipe.timings["fog"])
    return out


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--width", type=int, default=640)
    ap.add_argument("--height", type=int, default=360)
    ap.add_argument("--frames", type=int, default=5)
    ap.add_argument("--out", default=os.path.join(ROOT, "out", "bench"))
    args = ap.parse_args()
    blender_env.install_extension()
    import bpy
    import demo_scene
    from bl_ext.user_default.firmament.addon.engine import render_engine

    scene = demo_scene.build(bpy, resolution=(args.width, args.height))
    scene.frame_set(FRAME)
    scene.eevee.taa_render_samples = 1
    props = scene.firmament_render
    props.samples = 1
    props.show_timings = False
    fw, ft = timed_renders(bpy, scene, "FIRMAMENT", args.frames)
    report = render_engine.last_report.get(scene.name, {})
    ew, et = timed_renders(bpy, scene, "BLENDER_EEVEE", args.frames)
    props.show_timings = True
    scene.render.engine = "FIRMAMENT"
    passes = []
    for _ in range(args.frames):
        bpy.ops.render.render()
        passes.append(dict(render_engine.last_report[scene.name]["timings"]))
    fm, em = statistics.median(ft), statistics.median(et)
    print(f"\nbench-engine: demo scene frame {FRAME}, {args.width}x{args.height}, llvmpipe, {args.frames} warm frames each")
    print(f"{'engine':<28}{'warm-up s':>10}{'median s':>10}{'min s':>9}{'max s':>9}")
    print(f"{'Firmament (1 frame)':<28}{fw:>10.3f}{fm:>10.3f}{min(ft):>9.3f}{max(ft):>9.3f}")
    print(f"{'EEVEE (1 sample)':<28}{ew:>10.3f}{em:>10.3f}{min(et):>9.3f}{max(et):>9.3f}")
    ratio = em / fm
    print(f"ratio EEVEE / Firmament: {ratio:.1f}x  (goal >= 20x: {'met' if ratio >= 20 else 'NOT met'})")
    print("\nFirmament per pass (median of the profiled frames, GPU waited for after each pass):")
    names = list(passes[0])
    for n in names:
        print(f"  {n:<12}{statistics.median(p[n] for p in passes) * 1000:>9.1f} ms")
    if report.get("warnings"):
        print("warnings:", *report["warnings"], sep="\n  ")
    fog_costs(bpy, scene, args.frames, fm, em)
    full, level = sky_env_costs(bpy, scene, args.width, args.height)
    print(f"sky environment: full redraw {full * 1000:.1f} ms (a final render, every frame whose sky changed); "
          f"amortised in the viewport {level * 1000:.1f} ms per frame (one level of 6)")

    # quality beside the speed: three of the engine tests' scenes against Cycles, and a picture
    import engine_scenes as es
    import numpy as np
    import tempfile
    os.makedirs(args.out, exist_ok=True)
    rows, qualities = [], {}
    for name, build in (("spheres", es.spheres_scene), ("shadows", es.shadow_scene), ("textures", es.textures_scene)):
        sc = build(blender_env.new_scene())
        sc.render.resolution_x, sc.render.resolution_y = 192, 108
        with tempfile.TemporaryDirectory() as tmp:
            ref = es.render(sc, "CYCLES", os.path.join(tmp, "c.exr"))
            got = es.render(sc, "FIRMAMENT", os.path.join(tmp, "f.exr"))
        qualities[name] = es.psnr(ref, got)
        shown = [es.display(ref), es.display(got)]
        rows.append(np.concatenate(shown + [np.clip(np.abs(shown[0] - shown[1]) * 4, 0, 1)], 1))
    picture = os.path.join(args.out, "engine_vs_cycles.png")
    es.write_png(picture, np.concatenate(rows, 0))
    print("\nCycles-oracle quality (display PSNR, Cycles direct light only; the tests ask >= 30 dB):")
    for name, q in qualities.items():
        print(f"  {name:<10}{q:>6.1f} dB")
    print(f"picture (Cycles | Firmament | x4 difference): {picture}")
    os.makedirs(args.out, exist_ok=True)
    with open(os.path.join(args.out, "engine.tsv"), "w") as f:
        f.write("engine\twarmup_s\tmedian_s\n")
        f.write(f"firmament\t{fw:.4f}\t{fm:.4f}\neevee\t{ew:.4f}\t{em:.4f}\n")
        for n in names:
            f.write(f"pass_{n}\t\t{statistics.median(p[n] for p in passes):.4f}\n")
        for name, q in qualities.items():
            f.write(f"{name}_psnr_db\t\t{q:.2f}\n")


if __name__ == "__main__":
    main()
