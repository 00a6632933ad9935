"""`make bench-sky`: how close Firmament's fitted sky and Blender's own skies are to the reference atmosphere.

A benchmark, not a test: it prints a table and writes out/bench/ (sky_rmse.tsv, sky_rmse.png,
sky_luminance.png). For each sun elevation in ELEVATIONS it renders Blender's
MULTIPLE_SCATTERING and SINGLE_SCATTERING Sky Texture (air, aerosol, ozone 1, altitude 0,
no sun disc, sun at azimuth 0 = north +Y) as world-only Cycles panoramas
(tools/sky_render.py), converts them to the reference's units (linear Rec.709, Y in
W m^-2 sr^-1 = luminance / 683; Blender's factor is 1, see sky_render), and compares Rec.709
luminance Y with the reference over the upper hemisphere:

    relative RMSE = sqrt(sum_i w_i (Y_i - Yref_i)^2 / sum_i w_i) / (sum_i w_i Yref_i / sum_i w_i)

over the panorama's pixel centres above the horizon, w_i = cos(elevation_i) (solid angle).
The same metric is printed for Firmament's sky (the fitted LUT sky, clear, haziness of
Blender's default atmosphere, exposure 1). The reference and Firmament's sky are reached
through two hooks, `reference_sky` and `firmament_sky` (the marked block below): when their
modules or data are missing the table says "not available" and why, and the Blender columns
still run. Timings: wall time of each Blender panorama (scene set-up, the sky model's
precomputation, render, EXR read-back), and of each evaluation of ours.

Usage: python tools/bench_sky.py [--width 128] [--height 64] [--samples 16] [--out out/bench]
"""
import argparse
import math
import os
import sys
import time
import traceback

import numpy as np

HERE = os.path.dirname(os.path.abspath(__file__))
ROOT = os.path.dirname(HERE)
sys.path.insert(0, HERE)
import blender_env  # noqa: E402

ELEVATIONS = (-6, -3, 0, 2, 5, 10, 20, 30, 45, 60, 75, 90)
BLENDER_SKIES = ('MULTIPLE_SCATTERING', 'SINGLE_SCATTERING')


# =============================================================================================
# HOOKS: the one place to change when core's API moves. Both take a sun elevation (degrees)
# and unit view directions (N, 3) in a frame with the sun at azimuth 0 (north, +Y):
# sun_dir = (0, cos el, sin el); both return (N, 3) linear Rec.709 RGB, Y in W m^-2 sr^-1.
# They import lazily; any ImportError / missing attribute / missing data file makes the
# column "not available" with the reason.
# =============================================================================================
FIRMAMENT_HAZINESS = 0.8     # core.sky_lut: g = 0.8 is Blender's default atmosphere (aerosol 1)
_cache = {}


def _core():
    if ROOT not in sys.path:
        sys.path.insert(0, ROOT)      # core/ is pure numpy with relative imports: a top-level package


def sun_direction(sun_elevation_deg):
    el = math.radians(sun_elevation_deg)
    return np.array([0.0, math.cos(el), math.sin(el)])


def reference_sky(sun_elevation_deg, dirs):
    """The ray-traced reference, core.atmosphere, with its default (Blender's) atmosphere."""
    _core()
    if "atmosphere" not in _cache:
        from core.atmosphere import Atmosphere, AtmosphereParams
        _cache["atmosphere"] = Atmosphere(AtmosphereParams())
    return _cache["atmosphere"].sky_radiance(sun_elevation_deg, dirs)


def firmament_sky(sun_elevation_deg, dirs):
    """Firmament's fitted LUT sky (core.sky, tables in data/), clear, exposure 1."""
    _core()
    from core import sky, sky_lut
    if "luts" not in _cache:
        folder = os.path.join(ROOT, "data")
        try:
            _cache["luts"] = sky_lut.load_luts(folder)
        except (OSError, ValueError) as exc:
            raise FileNotFoundError(f"no fitted tables in {folder} (`make luts` writes them): {exc}") from None
    luts = _cache["luts"]
    frame = sky.sky_frame(sun_direction(sun_elevation_deg), FIRMAMENT_HAZINESS, luts)
    return sky.sky_radiance(dirs, frame, luts)
# =============================================================================================


class Hook:
    """Call a hook, time it, and turn 'not there yet' into a reason instead of a crash."""
    UNAVAILABLE = (ImportError, AttributeError, FileNotFoundError, NotImplementedError)

    def __init__(self, name, fn):
        self.name, self.fn = name, fn
        self.reason = None           # set once the hook is known to be unavailable
        self.errors = {}             # elevation -> error text (hook there, but failed)
        self.first_call_s = None     # the first call includes set-up (tables, precomputation)

    def __call__(self, el, dirs):
        if self.reason is not None:
            return None, None
        t = time.perf_counter()
        try:
            rgb = np.asarray(self.fn(el, dirs), np.float64)
        except self.UNAVAILABLE as exc:
            self.reason = f"{type(exc).__name__}: {exc}"
            return None, None
        except Exception as exc:     # the hook exists but broke: report, keep benchmarking
            if not self.errors:
                traceback.print_exc()
            self.errors[el] = f"{type(exc).__name__}: {exc}"
            return None, None
        dt = time.perf_counter() - t
        if rgb.shape != dirs.shape:
            self.errors[el] = f"returned shape {rgb.shape}, expected {dirs.shape}"
            return None, None
        if self.first_call_s is None:
            self.first_call_s = dt
            # time a second, warm call so set-up is not counted as evaluation
            t = time.perf_counter()
            self.fn(el, dirs)
            dt = time.perf_counter() - t
        return rgb, dt

    def status(self):
        if self.reason is not None:
            return f"not available ({self.reason})"
        if self.errors:
            messages = sorted(set(self.errors.values()))
            if len(messages) == 1:
                return f"failed at {len(self.errors)} elevation(s): {messages[0]}"
            return f"failed at {len(self.errors)} elevation(s): " + "; ".join(
                f"{el}: {msg}" for el, msg in sorted(self.errors.items()))
        return "ok"


def relative_rmse(y, y_ref, w):
    """Solid-angle weighted luminance RMSE relative to the weighted mean of the reference."""
    mean_ref = np.sum(w * y_ref) / np.sum(w)
    rmse = math.sqrt(np.sum(w * (y - y_ref) ** 2) / np.sum(w))
    return rmse / mean_ref if mean_ref > 0 else float("inf")


def weighted_mean(y, w):
    return float(np.sum(w * y) / np.sum(w))


# --------------------------------------------------------------------------------- plotting
# A tiny line plotter on a numpy canvas with a 5x7 bitmap font (no plotting dependency).

_FONT = {  # rows top to bottom, 5 bits each (bit 4 = left column)
    "0": (14, 17, 19, 21, 25, 17, 14), "1": (4, 12, 4, 4, 4, 4, 14), "2": (14, 17, 1, 2, 4, 8, 31),
    "3": (31, 2, 4, 2, 1, 17, 14), "4": (2, 6, 10, 18, 31, 2, 2), "5": (31, 16, 30, 1, 1, 17, 14),
    "6": (6, 8, 16, 30, 17, 17, 14), "7": (31, 1, 2, 4, 8, 8, 8), "8": (14, 17, 17, 14, 17, 17, 14),
    "9": (14, 17, 17, 15, 1, 2, 12), "A": (14, 17, 17, 31, 17, 17, 17), "B": (30, 17, 17, 30, 17, 17, 30),
    "C": (14, 17, 16, 16, 16, 17, 14), "D": (28, 18, 17, 17, 17, 18, 28), "E": (31, 16, 16, 30, 16, 16, 31),
    "F": (31, 16, 16, 30, 16, 16, 16), "G": (14, 17, 16, 23, 17, 17, 15), "H": (17, 17, 17, 31, 17, 17, 17),
    "I": (14, 4, 4, 4, 4, 4, 14), "J": (7, 2, 2, 2, 2, 18, 12), "K": (17, 18, 20, 24, 20, 18, 17),
    "L": (16, 16, 16, 16, 16, 16, 31), "M": (17, 27, 21, 21, 17, 17, 17), "N": (17, 17, 25, 21, 19, 17, 17),
    "O": (14, 17, 17, 17, 17, 17, 14), "P": (30, 17, 17, 30, 16, 16, 16), "Q": (14, 17, 17, 17, 21, 18, 13),
    "R": (30, 17, 17, 30, 20, 18, 17), "S": (15, 16, 16, 14, 1, 1, 30), "T": (31, 4, 4, 4, 4, 4, 4),
    "U": (17, 17, 17, 17, 17, 17, 14), "V": (17, 17, 17, 17, 17, 10, 4), "W": (17, 17, 17, 21, 21, 21, 10),
    "X": (17, 17, 10, 4, 10, 17, 17), "Y": (17, 17, 17, 10, 4, 4, 4), "Z": (31, 1, 2, 4, 8, 16, 31),
    " ": (0,) * 7, "-": (0, 0, 0, 31, 0, 0, 0), ".": (0, 0, 0, 0, 0, 12, 12), "(": (2, 4, 8, 8, 8, 4, 2),
    ")": (8, 4, 2, 2, 2, 4, 8), "%": (24, 25, 2, 4, 8, 19, 3), "/": (0, 1, 2, 4, 8, 16, 0),
    ":": (0, 12, 12, 0, 12, 12, 0), ",": (0, 0, 0, 0, 12, 4, 8), "=": (0, 0, 31, 0, 31, 0, 0),
    "+": (0, 4, 4, 31, 4, 4, 0), "^": (4, 10, 17, 0, 0, 0, 0),
}
COLOURS = {"Firmament": (0.85, 0.33, 0.10), "Blender MS": (0.00, 0.45, 0.74), "Blender SS": (0.47, 0.67, 0.19),
           "reference": (0.2, 0.2, 0.2)}


def _text(canvas, x, y, s, colour=(0, 0, 0), scale=2, vertical=False):
    """Draw text with its top-left at (x, y) (pixels, y down); vertical = rotated 90 degrees CCW."""
    for k, ch in enumerate(s.upper()):
        rows = _FONT.get(ch, _FONT[" "])
        for r, bits in enumerate(rows):
            for c in range(5):
                if bits >> (4 - c) & 1:
                    if vertical:   # reading bottom to top
                        px, py = x + r * scale, y - (k * 6 + c) * scale
                    else:
                        px, py = x + (k * 6 + c) * scale, y + r * scale
                    canvas[max(py, 0):max(py + scale, 0), max(px, 0):max(px + scale, 0)] = colour


def _text_width(s, scale=2):
    return len(s) * 6 * scale


def _segment(canvas, p0, p1, colour, width=2):
    n = int(max(abs(p1[0] - p0[0]), abs(p1[1] - p0[1])) * 2) + 1
    for t in np.linspace(0.0, 1.0, n):
        x = int(round(p0[0] + t * (p1[0] - p0[0])))
        y = int(round(p0[1] + t * (p1[1] - p0[1])))
        canvas[max(y - width // 2, 0):y + (width + 1) // 2, max(x - width // 2, 0):x + (width + 1) // 2] = colour


def line_plot(series, title, xlabel, ylabel, xticks, size=(860, 440)):
    """series: [(label, colour, xs, ys)], log10 y axis, legend on the right; an (H, W, 3) float canvas."""
    w, h = size
    canvas = np.ones((h, w, 3))
    legend_w = max([_text_width(s[0]) for s in series] + [0]) + 60
    left, right, top, bottom = 100, w - 20 - legend_w, 44, h - 60
    ys = np.array([v for _, _, _, vals in series for v in vals if v is not None and np.isfinite(v) and v > 0])
    if ys.size == 0:
        ys = np.array([1e-3, 1.0])
    lo, hi = math.floor(math.log10(ys.min())), math.ceil(math.log10(ys.max()))
    if hi <= lo:
        hi = lo + 1
    x0, x1 = min(xticks), max(xticks)

    def to_px(x, y):
        return (left + (x - x0) / (x1 - x0) * (right - left),
                bottom - (math.log10(y) - lo) / (hi - lo) * (bottom - top))

    grid = (0.88, 0.88, 0.88)
    for e in range(lo, hi + 1):
        _, py = to_px(x0, 10.0 ** e)
        canvas[int(py), left:right] = grid
        label = f"{10.0 ** e:g}"
        _text(canvas, left - 8 - _text_width(label), int(py) - 7, label)
        for m in range(2, 10):
            if e < hi:
                _, pm = to_px(x0, m * 10.0 ** e)
                canvas[int(pm), left:left + 6] = (0.5, 0.5, 0.5)
    for xt in xticks:
        px, _ = to_px(xt, 10.0 ** lo)
        canvas[top:bottom, int(px)] = grid
        label = f"{xt:g}"
        _text(canvas, int(px) - _text_width(label) // 2, bottom + 8, label)
    canvas[top:bottom + 1, left] = 0.0
    canvas[bottom, left:right + 1] = 0.0
    _text(canvas, (left + right - _text_width(xlabel)) // 2, h - 26, xlabel)
    _text(canvas, 12, (top + bottom + _text_width(ylabel)) // 2, ylabel, vertical=True)
    _text(canvas, (left + right - _text_width(title)) // 2, 12, title)
    for k, (label, colour, xs, vals) in enumerate(series):
        pts = [to_px(x, v) if v is not None and np.isfinite(v) and v > 0 else None for x, v in zip(xs, vals)]
        for a, b in zip(pts, pts[1:]):
            if a is not None and b is not None:
                _segment(canvas, a, b, colour)
        for p in pts:
            if p is not None:
                canvas[int(p[1]) - 3:int(p[1]) + 4, int(p[0]) - 3:int(p[0]) + 4] = colour
        ly = top + 10 + 22 * k
        lx = right + 20
        canvas[ly + 5:ly + 9, lx:lx + 24] = colour
        _text(canvas, lx + 32, ly, label)
    return canvas


def save_png(bpy, canvas, path):
    h, w = canvas.shape[:2]
    rgba = np.ones((h, w, 4), np.float32)
    rgba[..., :3] = np.clip(canvas, 0.0, 1.0)
    img = bpy.data.images.new("bench_sky_plot", w, h, alpha=False)
    img.pixels.foreach_set(rgba[::-1].ravel())      # Blender images start at the bottom row
    img.filepath_raw = path
    img.file_format = 'PNG'
    img.save()
    bpy.data.images.remove(img)


# --------------------------------------------------------------------------------- main

def _fmt(v, spec, suffix=""):
    """Format v with spec (width first, e.g. '10.4f'); 'n/a' right-aligned to the same width."""
    width = int(spec.split(".")[0]) + len(suffix)
    return f"{'n/a':>{width}}" if v is None else format(v, spec) + suffix


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--width", type=int, default=128)
    ap.add_argument("--height", type=int, default=64)
    ap.add_argument("--samples", type=int, default=16)
    ap.add_argument("--out", default=os.path.join(ROOT, "out", "bench"))
    args = ap.parse_args(argv)
    os.makedirs(args.out, exist_ok=True)

    blender_env.install_extension()
    import bpy
    import sky_render as sr

    W, H = args.width, args.height
    dirs_img = sr.panorama_directions(W, H)
    upper = H // 2                                      # rows 0 .. H/2-1 are above the horizon
    dirs = dirs_img[:upper].reshape(-1, 3)
    w = np.repeat(sr.panorama_row_weights(H)[:upper], W)
    ref_hook, fm_hook = Hook("reference", reference_sky), Hook("firmament", firmament_sky)

    # cost floor of a probe render (scene set-up, render, EXR round trip) without a sky model
    dw = sr.direction_world()
    sr.render_world_panorama(dw, W, H, args.samples)
    _, floor_s = sr.render_seconds(sr.render_world_panorama, dw, W, H, args.samples)
    bpy.data.worlds.remove(dw)

    rows = []
    for el in ELEVATIONS:
        row = {"el": el}
        ref, row["ref_s"] = ref_hook(el, dirs)
        y_ref = sr.luminance(ref) if ref is not None else None
        row["mean_ref"] = weighted_mean(y_ref, w) if y_ref is not None else None
        fm, row["fm_s"] = fm_hook(el, dirs)
        row["fm"] = relative_rmse(sr.luminance(fm), y_ref, w) if fm is not None and y_ref is not None else None
        row["mean_fm"] = weighted_mean(sr.luminance(fm), w) if fm is not None else None
        for sky_type in BLENDER_SKIES:
            world = sr.blender_sky_world(sky_type, el, 0.0, air=1.0, aerosol=1.0, ozone=1.0, altitude_m=0.0,
                                         sun_disc=False)
            img, dt = sr.render_seconds(sr.render_world_panorama, world, W, H, args.samples)
            bpy.data.worlds.remove(world)
            y = sr.luminance(sr.to_reference_units(img[:upper].reshape(-1, 3)))
            key = "ms" if sky_type == 'MULTIPLE_SCATTERING' else "ss"
            row[key + "_s"] = dt
            row["mean_" + key] = weighted_mean(y, w)
            row[key] = relative_rmse(y, y_ref, w) if y_ref is not None else None
        rows.append(row)
        print(f"bench-sky: sun {el:+3d} deg done", flush=True)

    print()
    print(f"Sky luminance vs the reference atmosphere: relative RMSE over the upper hemisphere "
          f"(cos-weighted), Cycles panoramas {W}x{H}, {args.samples} spp, CPU")
    print(f"  reference (core.atmosphere): {ref_hook.status()}")
    print(f"  Firmament (core.sky, haziness {FIRMAMENT_HAZINESS}): {fm_hook.status()}")
    print(f"  mean Y: solid-angle weighted mean luminance / 683 (W m^-2 sr^-1) of each sky above the horizon")
    print()
    head = (f"{'sun':>5} | {'RMSE Firmament':>14} {'Blender MS':>10} {'Blender SS':>10} | "
            f"{'mean Y ref':>10} {'Firmament':>10} {'MS':>10} {'SS':>10} | "
            f"{'MS render':>9} {'SS render':>9} {'ours eval':>9} {'ref eval':>9}")
    print(head)
    print("-" * len(head))
    for r in rows:
        print(f"{r['el']:>+5d} | {_fmt(r['fm'], '14.4f')} {_fmt(r['ms'], '10.4f')} {_fmt(r['ss'], '10.4f')} | "
              f"{_fmt(r['mean_ref'], '10.4g')} {_fmt(r['mean_fm'], '10.4g')} {_fmt(r['mean_ms'], '10.4g')} "
              f"{_fmt(r['mean_ss'], '10.4g')} | {r['ms_s']:8.2f}s {r['ss_s']:8.2f}s "
              f"{_fmt(None if r['fm_s'] is None else r['fm_s'] * 1e3, '7.1f', 'ms')} "
              f"{_fmt(r['ref_s'], '8.3f', 's')}")
    ms_t = [r["ms_s"] for r in rows]
    ss_t = [r["ss_s"] for r in rows]
    print()
    print(f"Blender panorama wall time: MULTIPLE_SCATTERING median {np.median(ms_t):.2f} s "
          f"(min {min(ms_t):.2f}, max {max(ms_t):.2f}); SINGLE_SCATTERING median {np.median(ss_t):.2f} s "
          f"(min {min(ss_t):.2f}, max {max(ss_t):.2f}); a probe render without a sky model costs {floor_s:.3f} s")
    if fm_hook.first_call_s is not None:
        print(f"Firmament: first call (loads the tables) {fm_hook.first_call_s:.3f} s; warm evaluations above, "
              f"{len(dirs)} directions each")
    if ref_hook.first_call_s is not None:
        print(f"Reference: first call (set-up) {ref_hook.first_call_s:.2f} s")
    have = [r for r in rows if r["fm"] is not None and r["ms"] is not None]
    if len(have) == len(rows):
        beat = [r["el"] for r in rows if r["fm"] < r["ms"]]
        ok = len(beat) == len(rows)
        print(f"Goal (Firmament below Blender MS at every elevation): {'met' if ok else 'NOT met'}"
              + ("" if ok else f" (lost at {[r['el'] for r in rows if r['fm'] >= r['ms']]})"))
    else:
        print("Goal (Firmament below Blender MS at every elevation): not measurable yet")

    # files
    tsv = os.path.join(args.out, "sky_rmse.tsv")
    keys = ("el", "fm", "ms", "ss", "mean_ref", "mean_fm", "mean_ms", "mean_ss", "ms_s", "ss_s", "fm_s", "ref_s")
    with open(tsv, "w", encoding="utf-8") as f:
        f.write("\t".join(keys) + "\n")
        for r in rows:
            f.write("\t".join("" if r[k] is None else f"{r[k]:.6g}" for k in keys) + "\n")
    els = [r["el"] for r in rows]
    xticks = (-10, 0, 10, 20, 30, 45, 60, 75, 90)
    lum = [(name, COLOURS[name], els, [r[k] for r in rows]) for name, k in
           (("reference", "mean_ref"), ("Firmament", "mean_fm"), ("Blender MS", "mean_ms"), ("Blender SS", "mean_ss"))
           if any(r[k] is not None for r in rows)]
    lum_png = os.path.join(args.out, "sky_luminance.png")
    save_png(bpy, line_plot(lum, "MEAN SKY LUMINANCE / 683 ABOVE THE HORIZON", "SUN ELEVATION (DEG)",
                            "MEAN Y (W M^-2 SR^-1)", xticks), lum_png)
    rmse = [(name, COLOURS[name], els, [r[k] for r in rows]) for name, k in
            (("Firmament", "fm"), ("Blender MS", "ms"), ("Blender SS", "ss")) if any(r[k] is not None for r in rows)]
    rmse_png = os.path.join(args.out, "sky_rmse.png")
    if rmse:
        save_png(bpy, line_plot(rmse, "SKY LUMINANCE RMSE VS REFERENCE (UPPER HEMISPHERE)", "SUN ELEVATION (DEG)",
                                "RELATIVE RMSE", xticks), rmse_png)
        print(f"wrote {tsv}, {rmse_png}, {lum_png}")
    else:
        if os.path.exists(rmse_png):
            os.remove(rmse_png)                       # never leave a stale plot behind
        print(f"wrote {tsv}, {lum_png}; no {os.path.basename(rmse_png)}: the reference is not available")


if __name__ == "__main__":
    main()
