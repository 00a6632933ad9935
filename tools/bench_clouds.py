"""`make bench-clouds`: the clouds' cost and quality, side by side with EEVEE, scored against Cycles.

A benchmark, not a test (llvmpipe, 2 CPU cores here). Prints:
  1. the outside oracle's test cloud (tests/blender/test_clouds_oracle.py: the same density as an
     OpenVDB volume, 128x128, sun, black world): Cycles with 64 volume bounces (the reference),
     EEVEE rendering the VDB (volumes from 1 to 20 km, 2 px tiles, 256 steps; sun shadows on and
     off: on llvmpipe EEVEE draws a sun-lit volume black while they are on) and Firmament's march (core.clouds, the numpy twin of the GPU march
     at 118 dB: Wrenninge's octaves, exact shadows) - each one's PSNR against Cycles and its time;
  2. the engine's cloud cost per frame on the demo at noon: the whole dome (a final render, or a
     state change without amortisation), one of the 64 bands of the amortised viewport, the ETM
     build (CPU), the ground shadow map;
  3. the world's clouds for a Cycles/EEVEE animation frame (addon/clouds.py: dome + resampling +
     shadow plane), what a farm frame costs before it renders.
Writes out/bench/clouds.tsv.

Usage: python tools/bench_clouds.py [--out out/bench]
"""
import argparse
import os
import sys
import tempfile
import time

HERE = os.path.dirname(os.path.abspath(__file__))
ROOT = os.path.dirname(HERE)
sys.path.insert(0, HERE)
sys.path.insert(0, os.path.join(ROOT, "tests", "blender"))
import blender_env  # noqa: E402


def _timed(fn):
    t = time.perf_counter()
    out = fn()
    return out, time.perf_counter() - t


def oracle_rows(bpy, np):
    import test_clouds_oracle as oracle
    from bl_ext.user_default.firmament.core import clouds
    tmp = tempfile.mkdtemp(prefix="firmament-bench-clouds-")
    bpy.ops.wm.read_homefile(use_empty=True)
    scene = bpy.context.scene
    values, origin = oracle._cloud_grid()
    oracle._scene(scene, tmp, values, origin)
    ref, t_ref = _timed(lambda: oracle._render(scene, tmp, "cycles", 256, 64))
    rows = [("Cycles, 64 volume bounces, 256 spp (reference)", float("inf"), t_ref)]
    scene.render.engine = 'BLENDER_EEVEE'
    scene.eevee.taa_render_samples = 16
    # EEVEE's volumes end at 100 m by default: the cloud is 10 km away; its finest tiles and more steps
    ee = scene.eevee
    ee.volumetric_start, ee.volumetric_end = 1000.0, 20000.0
    ee.volumetric_tile_size = '2'
    ee.volumetric_samples = 256
    sun = scene.objects["Sun"]
    for shadows in (True, False):
        sun.data.use_shadow = shadows
        path = os.path.join(tmp, f"eevee_{shadows}.exr")
        scene.render.filepath = path
        bpy.ops.render.render(write_still=True)                      # warm-up (shader compiles)
        _none, t = _timed(lambda: bpy.ops.render.render(write_still=True))
        from bl_ext.user_default.firmament.core import exr
        img = exr.read_rgb(path).astype(np.float64)
        rows.append((f"EEVEE rendering the VDB, 16 samples, sun shadows {'on' if shadows else 'off'}",
                     oracle.psnr(img, ref), t))
    field = clouds.grid_field(values, origin, oracle.VOXEL_M)
    (ours, _tr), t = _timed(lambda: oracle._numpy(field, clouds.CloudLighting(phase=((oracle.G, 1.0),)), "exact"))
    rows.append(("Firmament's march (numpy twin of the GPU's; 3 Wrenninge octaves)", oracle.psnr(ours, ref), t))
    return rows


def engine_rows(bpy, np):
    import gpu
    sys.path.insert(0, HERE)
    import demo_scene
    from bl_ext.user_default.firmament.addon import clouds as world_clouds, evaluation
    from bl_ext.user_default.firmament.addon.engine.cloud_dome import CloudDome
    from bl_ext.user_default.firmament.addon.engine.passes import clouds as cloud_pass
    from bl_ext.user_default.firmament.core import cloud_etm
    bpy.ops.wm.read_homefile(use_empty=True)
    scene = demo_scene.build(bpy, resolution=(640, 360))
    scene.frame_set(121)
    ev = evaluation.current(scene)
    params = evaluation.cloud_params(scene, ev.params, evaluation.wind_offsets(scene, ev.frame))
    dirs, cols = world_clouds.frame_lights(ev)
    above, below = world_clouds.ambient(ev, evaluation.sky_luts()[0])
    size = cloud_pass.DOME_SIZE
    dome = CloudDome()
    dome.render(params, dirs, cols, above, below, size, 0.0)            # warm-up: compile, upload
    dome.read("current")

    def full(p):
        dome.render(p, dirs, cols, above, below, size, 0.0)
        return dome.read("current")
    moved = [params.__class__(**{**params.__dict__, "wind_offset": (params.wind_offset[0] + 50.0 * k, 0.0)})
             for k in range(1, 4)]
    times = [_timed(lambda p=p: full(p))[1] for p in moved]
    etm_t = _timed(lambda: cloud_etm.build_etm(params, dome.noise, dirs[0], dome.etm_size, samples=dome.etm_samples))[1]
    rows = [(f"engine: whole dome {size}^2 incl. ETM rebuild (state change, final render)", min(times)),
            (f"  of which the ETM ({dome.etm_size}^2 x {dome.etm_samples} samples, CPU)", etm_t)]
    # one band of the amortised viewport: a build started, bands timed
    dome.begin(moved[0], dirs, cols, above, below, size, 0.0, slices=64)
    band = []
    for k in range(8):
        t = time.perf_counter()
        dome.render_slices(k)
        dome.read("next")[:1]
        band.append(time.perf_counter() - t)
    rows.append(("engine: one of 64 bands per viewport frame (GPU, incl. a read-back to wait for it)", float(np.median(band))))
    m_t = _timed(lambda: cloud_etm.ground_shadow_map(dome.etms[0], (0.0, 0.0), cloud_pass.SHADOW_HALF_SIZE_M,
                                                     cloud_pass.SHADOW_SIZE))[1]
    rows.append((f"engine: ground shadow map {cloud_pass.SHADOW_SIZE}^2 (CPU, per ETM)", m_t))
    world_clouds.reset()                       # forget the handler's dome: time a frame from scratch
    w = _timed(lambda: world_clouds.update(scene, evaluation.current(scene)))[1]
    rows.append(("Cycles/EEVEE: the world's clouds for an animation frame (dome + images + shadow plane)", w))
    del gpu
    return rows


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--out", default=os.path.join(ROOT, "out", "bench"))
    args = ap.parse_args()
    os.makedirs(args.out, exist_ok=True)
    blender_env.install_extension()
    import bpy
    import gpu
    import numpy as np
    gpu.init()
    print("\nbench-clouds: the oracle's test cloud (48^3 VDB, 128x128), scored against Cycles")
    print(f"{'renderer':78s} {'PSNR dB':>8s} {'time s':>8s}")
    lines = []
    for name, db, t in oracle_rows(bpy, np):
        print(f"{name:78s} {db:8.1f} {t:8.2f}")
        lines.append(f"oracle\t{name}\t{db:.2f}\t{t:.3f}")
    print("\nthe engine's clouds on the demo at noon (partly cloudy), llvmpipe")
    for name, t in engine_rows(bpy, np):
        print(f"{name:88s} {1000 * t:8.1f} ms")
        lines.append(f"engine\t{name}\t\t{t:.4f}")
    with open(os.path.join(args.out, "clouds.tsv"), "w") as f:
        f.write("\n".join(lines) + "\n")


if __name__ == "__main__":
    main()
