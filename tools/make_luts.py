"""`make luts`: fit the sky and aerial-perspective tables to the reference atmosphere and write data/.

For every haziness slice g of core.sky_lut.HAZINESS: build the ray-traced reference
core.atmosphere.Atmosphere with Blender's default atmosphere and aerosol density
sky_lut.aerosol_density_for_haziness(g), HG aerosol g = g; fit LutR/LutM/LutT (core.sky_lut.fit_slice),
tabulate the ground radiance and the sun's direct irradiance, fit the aerial-perspective mid-ground
tables (core.aerial.fit_midground) and the ground-level extinction. Writes
data/sky_lut_{rayleigh,mie,twilight,aux}.exr, data/sky_ap.exr and data/sky_lut_report.tsv (the fit
residual per sun elevation). Deterministic: a regeneration reproduces the committed files.

Usage: python tools/make_luts.py [out_dir] [--quality default|test] [--slices 0,2,...]
"""
import argparse
import os
import sys
import time

import numpy as np

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
sys.path.insert(0, ROOT)

from core import aerial, atmosphere, exr, sky_lut  # noqa: E402




def atmosphere_for(g, quality):
    params = atmosphere.AtmosphereParams(aerosol_density=sky_lut.aerosol_density_for_haziness(g), aerosol_g=g)
    return atmosphere.Atmosphere(params, quality=quality)


def fit_one(g, quality, azimuth_count=32):
    """All tables of one haziness slice: (rayleigh, mie, twilight, residual, ground, sun_irradiance,
    sun_transmittance, ap tables, ap residual)."""
    atm = atmosphere_for(g, quality)
    radiance = lambda el, dirs: atm.sky_radiance(el, dirs)          # noqa: E731
    r, m, tw, residual = sky_lut.fit_slice(radiance, g, azimuth_count)
    down = np.array([[0.0, 0.0, -1.0]])
    ground = np.stack([atm.sky_radiance(el, down)[0] for el in sky_lut.sun_elevations_deg()])
    sun = np.stack([np.asarray(atm.sun_irradiance(el), float).reshape(3) for el in sky_lut.sun_elevations_deg()])
    sun_t = np.stack([np.asarray(atm.sun_transmittance(el), float).reshape(3) for el in sky_lut.sun_elevations_deg()])

    def inscatter(el, dirs, d):
        return atm.sky_radiance(el, dirs, max_distance_km=d / 1000.0)
    mid_r, mid_m, ap_residual = aerial.fit_midground(inscatter, r[0], m[0], g)
    horizontal = np.array([[0.0, 1.0, 0.0]])
    d_km = 1.0
    t1 = np.asarray(atm.transmittance(horizontal, max_distance_km=d_km), float).reshape(3)
    extinction_per_m = -np.log(np.clip(t1, 1e-30, 1.0)) / (d_km * 1000.0)
    return r, m, tw, residual, ground, sun, sun_t, (mid_r, mid_m, extinction_per_m), ap_residual


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("out_dir", nargs="?", default=os.path.join(ROOT, "data"))
    ap.add_argument("--quality", default="default")
    args = ap.parse_args(argv)
    slices, ap_slices = [], []
    t0 = time.perf_counter()
    for g in sky_lut.HAZINESS:
        t = time.perf_counter()
        r, m, tw, res, ground, sun, sun_t, ap_tables, ap_res = fit_one(g, args.quality)
        slices.append((r, m, tw, res, ground, sun, sun_t))
        ap_slices.append(ap_tables)
        print(f"luts: g={g:.2f} fitted in {time.perf_counter() - t:.1f} s; sky residual max {res.max():.4f} "
              f"median {np.median(res):.4f}; aerial residual max {ap_res.max():.4f}", flush=True)
    luts = sky_lut.assemble(slices)
    sky_lut.save_luts(luts, args.out_dir)
    exr.write_rgb(os.path.join(args.out_dir, aerial.AP_FILE), aerial.pack_ap_table(ap_slices))
    print(f"luts: wrote {args.out_dir} in {time.perf_counter() - t0:.1f} s")


if __name__ == "__main__":
    main()
