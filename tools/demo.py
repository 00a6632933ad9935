"""`make demo`: build the demo scene headless, run its weather day, and write a labelled contact sheet.

First bakes a light-probe grid over the scene in two local processes (the farm path,
tools/probe_farm.py) and a time-of-day reflection probe around the objects (baked once, at 06:30).
Then renders the scene with Cycles, EEVEE and the Firmament engine at several hours of the day
through the installed extension (the Firmament row lit by that grid and reflecting that probe,
relit at every hour without a re-bake; EEVEE with its own defaults, Cycles path traced), each frame
labelled (Blender's render stamp) with the local time, sun and moon positions, moon phase and the
weather state, and tiles them into out/demo/contact_sheet.png (one row per engine). Then the grid
lit at every demo hour: out/demo/probes_day.png; last, light shafts in a fog volume in the three
renderers (tools/fog_picture.py): out/demo/fog_shafts.png.
"""
import os
import sys
import time

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import blender_env  # noqa: E402

FRAMES = (51, 66, 91, 121, 151, 171, 181, 186, 196, 231)   # 05:00 ... 23:00
SAMPLES = 16
ENGINES = (("CYCLES", "Cycles"), ("BLENDER_EEVEE", "EEVEE"), ("FIRMAMENT", "Firmament"))


def label(props):
    st = props.state
    w = st.weather
    return (f"{int(st.hour):02d}:{int(round(st.hour * 60)) % 60:02d}  {st.weather_label}\n"
            f"sun {st.sun_azimuth:3.0f}/{st.sun_elevation:+5.1f}  "
            f"moon {st.moon_azimuth:3.0f}/{st.moon_elevation:+5.1f} {100 * st.moon_fraction:.0f}%\n"
            f"haze {w.sky_haziness:.2f} overcast {w.overcast_amount:.2f} cloud {w.cloud_coverage:.2f}\n"
            f"rain {w.rain_particle_emit_rate:d}/s fog {w.vollight_farfog_extinction:.2f} wet {w.wetness:.2f}")


def contact_sheet(bpy, paths, out_path, columns=5):
    import numpy as np
    tiles = []
    for p in paths:
        img = bpy.data.images.load(p)
        w, h = img.size
        px = np.empty(w * h * 4, np.float32)
        img.pixels.foreach_get(px)
        tiles.append(px.reshape(h, w, 4))
        bpy.data.images.remove(img)
    h, w = tiles[0].shape[:2]
    rows = (len(tiles) + columns - 1) // columns
    gap = 4
    sheet = np.ones(((h + gap) * rows - gap, (w + gap) * columns - gap, 4), np.float32)
    sheet[..., :3] = 0.08
    for i, t in enumerate(tiles):
        r, c = divmod(i, columns)
        y0 = (rows - 1 - r) * (h + gap)          # Blender images start at the bottom row
        sheet[y0:y0 + h, c * (w + gap):c * (w + gap) + w] = t
    out = bpy.data.images.new("contact_sheet", sheet.shape[1], sheet.shape[0], alpha=False)
    out.pixels.foreach_set(sheet.ravel())
    out.filepath_raw = out_path
    out.file_format = 'PNG'
    out.save()


def main(out_dir):
    out_dir = os.path.abspath(out_dir)
    os.makedirs(out_dir, exist_ok=True)
    blender_env.install_extension()
    import bpy
    import demo_scene
    scene = demo_scene.build(bpy, resolution=(400, 225))
    scene.cycles.device = 'CPU'
    scene.cycles.samples = SAMPLES
    scene.cycles.use_denoising = True
    scene.eevee.taa_render_samples = SAMPLES
    scene.firmament_render.samples = SAMPLES
    scene.render.image_settings.file_format = 'PNG'
    r = scene.render
    r.use_stamp = True
    for flag in ("date", "time", "render_time", "frame", "frame_range", "memory", "hostname", "camera",
                 "lens", "scene", "marker", "filename", "sequencer_strip", "note"):
        if hasattr(r, "use_stamp_" + flag):
            setattr(r, "use_stamp_" + flag, flag == "note")
    r.stamp_font_size = 12
    r.stamp_background = (0.0, 0.0, 0.0, 0.6)
    grid = bake_grid(bpy, scene, out_dir)
    bake_reflection(bpy, scene)
    paths = []
    for engine, engine_label in ENGINES:
        scene.render.engine = engine
        t0 = time.perf_counter()
        for frame in FRAMES:
            scene.frame_set(frame)
            r.stamp_note_text = f"{engine_label}  " + label(scene.firmament)
            path = os.path.join(out_dir, f"{engine_label.lower()}_{frame:04d}.png")
            r.filepath = path
            bpy.ops.render.render(write_still=True)
            paths.append(path)
            print(f"demo: {engine_label} frame {frame}: {r.stamp_note_text.splitlines()[0]}", flush=True)
        print(f"demo: {len(FRAMES)} {engine_label} renders in {time.perf_counter() - t0:.1f} s", flush=True)
    sheet = os.path.join(out_dir, "contact_sheet.png")
    contact_sheet(bpy, paths, sheet, columns=len(FRAMES))
    print(f"demo: contact sheet -> {sheet}")
    probes_day(bpy, scene, out_dir, grid)
    import fog_picture
    print(f"demo: fog shafts -> {fog_picture.render_fog_shafts(bpy, out_dir)}")


PROBE_GRID = (12, 8, 2)
REFLECTION_FRAME = 66          # 06:30, clear: the reflection probe's bake (relit at every other hour)


def bake_grid(bpy, scene, out_dir):
    """Bake a probe grid over the demo scene in two local processes (tools/probe_farm.py, as a farm
    would); the file is saved as out_dir/probes.blend (the cache lives beside it)."""
    import shlex
    import subprocess
    from bl_ext.user_default.firmament.addon import probes
    bpy.ops.firmament.probe_grid_add('EXEC_DEFAULT', resolution_x=PROBE_GRID[0], resolution_y=PROBE_GRID[1],
                                     resolution_z=PROBE_GRID[2])
    grid = bpy.context.view_layer.objects.active
    grid.location, grid.scale = (0.0, 0.5, 1.0), (4.5, 3.0, 0.7)
    grid.firmament_probe.mode = 'SKY'
    grid.firmament_probe.samples = 64
    blend = os.path.join(out_dir, "probes.blend")
    bpy.ops.wm.save_as_mainfile(filepath=blend)
    farm = os.path.join(os.path.dirname(os.path.abspath(__file__)), "probe_farm.py")
    t0 = time.perf_counter()
    plan = subprocess.run([sys.executable, farm, "plan", blend, "--chunks", "2"], check=True,
                          capture_output=True, text=True).stdout.splitlines()
    bakes = [shlex.split(line) for line in plan if " bake " in line]
    procs = [subprocess.Popen(cmd) for cmd in bakes]
    if any(p.wait() != 0 for p in procs):
        raise SystemExit("demo: a probe bake process failed")
    subprocess.run([sys.executable, farm, "merge", blend], check=True)
    print(f"demo: {probes.probe_count(grid)} probes baked by {len(bakes)} processes in "
          f"{time.perf_counter() - t0:.1f} s", flush=True)
    g, msg = probes.load_grid(grid, scene)
    if g is None:
        raise SystemExit(f"demo: probe grid not usable after the merge: {msg}")
    return grid


def bake_reflection(bpy, scene):
    """A reflection probe in front of the sphere, its box the objects' area from the ground up
    (the ground on its bottom face), baked once at REFLECTION_FRAME."""
    frame = scene.frame_current
    scene.frame_set(REFLECTION_FRAME)
    bpy.ops.firmament.reflection_probe_add('EXEC_DEFAULT')
    probe = bpy.context.view_layer.objects.active
    probe.location, probe.scale = (0.0, -1.5, 1.5), (5.0, 4.0, 1.5)
    probe.firmament_reflection.size, probe.firmament_reflection.samples = 32, 64
    bpy.context.view_layer.update()
    t0 = time.perf_counter()
    if bpy.ops.firmament.reflection_probe_bake() != {'FINISHED'}:
        raise SystemExit("demo: the reflection probe bake failed")
    print(f"demo: reflection probe baked in {time.perf_counter() - t0:.1f} s", flush=True)
    bpy.ops.wm.save_mainfile()
    scene.frame_set(frame)
    return probe


def probes_day(bpy, scene, out_dir, grid):
    """The demo's probe grid lit from the sky at every demo hour without re-baking: one tile per
    hour, the lower layer of probes seen from above, each dot the irradiance an upward surface gets."""
    import numpy as np
    from bl_ext.user_default.firmament.addon import evaluation, probes
    from bl_ext.user_default.firmament.core import probe_fit, probe_grid, sky
    g, msg = probes.load_grid(grid, scene)
    if g is None:
        raise SystemExit(f"demo: probe grid not usable: {msg}")
    luts, _ap = evaluation.sky_luts()
    pos = probe_grid.probe_positions(g)[:, :, 0].reshape(-1, 3)
    up = np.tile([0.0, 0.0, 1.0], (len(pos), 1))
    cell, pad = 14, 6
    nx, ny = PROBE_GRID[0], PROBE_GRID[1]
    tile_w, tile_h = nx * cell + 2 * pad, ny * cell + 2 * pad
    strip = np.zeros((tile_h, (tile_w + 4) * len(FRAMES) - 4, 4), np.float32)
    strip[..., 3] = 1.0
    for t, frame in enumerate(FRAMES):
        scene.frame_set(frame)
        ev = evaluation.evaluate_scene(scene)
        fr = ev.lighting.frame
        coeffs = probe_fit.sky_sh(lambda d: sky.sky_radiance(d, fr, luts, camera=False), 24)
        e = probe_grid.irradiance([g], pos, up, coeffs).reshape(nx, ny, 3)
        rgb = np.clip(e * (0.18 / np.pi), 0.0, 1.0) ** (1 / 2.2)
        x0 = t * (tile_w + 4)
        strip[:, x0:x0 + tile_w, :3] = 0.08
        for i in range(nx):
            for j in range(ny):
                y = pad + j * cell
                x = x0 + pad + i * cell
                strip[y + 2:y + cell - 2, x + 2:x + cell - 2, :3] = rgb[i, j]
    img = bpy.data.images.new("probes_day", strip.shape[1], strip.shape[0], alpha=False)
    img.pixels.foreach_set(strip.ravel())
    img.filepath_raw = os.path.join(out_dir, "probes_day.png")
    img.file_format = 'PNG'
    img.save()
    print(f"demo: probe grid across the day -> {img.filepath_raw}")


if __name__ == "__main__":
    main(sys.argv[1] if len(sys.argv) > 1 else "out/demo")
