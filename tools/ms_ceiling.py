"""The multiple-scattering ceiling of any model that sees only the light's optical depth.

Wrenninge's octaves make the in-scatter at a cloud sample a function of the sun's optical depth
there, sum_i a^i phase_i exp(-b^i tau_sun). On the oracle's orthographic view (one view direction,
so each octave's phase is a constant) every such model is a linear combination of
K_beta = sum_steps w exp(-beta tau_sun). This tool renders the oracle's cloud in Cycles
(tests/blender/test_clouds_oracle.py's scene, 64 volume bounces, --spp samples), marches K_beta for
15 betas in 0..1 with exact shadows, and prints the PSNR of the least-squares best combination: no
octave setting, phase or count, can beat it. Then the same with a second feature, the smallest
optical depth to escape over the 6 axis directions within 1 km (how deep in the cloud the sample
sits), which such a model cannot see. And Cycles' own noise at --spp (a 128 spp render with another
seed against it), which caps every PSNR measured against that reference.

Usage: python tools/ms_ceiling.py [--spp 512]      (~2 min here)
"""
import argparse
import math
import os
import sys
import tempfile

HERE = os.path.dirname(os.path.abspath(__file__))
ROOT = os.path.dirname(HERE)
sys.path.insert(0, HERE)
sys.path.insert(0, os.path.join(ROOT, "tests", "blender"))
import blender_env  # noqa: E402

BETAS = (0.0, 0.002, 0.005, 0.01, 0.02, 0.035, 0.05, 0.075, 0.1, 0.15, 0.2, 0.3, 0.5, 0.7, 1.0)
AXES = ((1, 0, 0), (-1, 0, 0), (0, 1, 0), (0, -1, 0), (0, 0, 1), (0, 0, -1))


def features(field, origins, dirs, sun, np, clouds, steps=192, shadow_steps=96, escape_m=1000.0, taps=8):
    """(K (betas, R), K x (1 - exp(-0.05 escape)) (betas, R)) marched along the view rays."""
    t0, t1 = clouds.ray_box(origins, dirs, field.box_min, field.box_max)
    t0 = np.maximum(t0, 0.0)
    hit = t1 > t0
    dt = np.where(hit, t1 - t0, 0.0) / steps
    trans = np.ones(len(origins))
    k_sun = np.zeros((len(BETAS), len(origins)))
    k_esc = np.zeros_like(k_sun)
    for k in range(steps):
        live = np.flatnonzero(hit & (trans > 1e-5))
        if not live.size:
            break
        x = origins[live] + dirs[live] * (t0[live] + (k + 0.5) * dt[live])[:, None]
        sigma = field.extinction(x)
        has = sigma > 0
        idx, x, sigma = live[has], x[has], sigma[has]
        if not len(idx):
            continue
        seg = np.exp(-sigma * dt[idx])
        w = trans[idx] * (1.0 - seg)
        tau = clouds._exact_optical_depth(field, x, sun, shadow_steps)
        escape = np.full(len(x), np.inf)
        step = escape_m / taps
        for axis in AXES:
            acc = np.zeros(len(x))
            for q in range(taps):
                acc += field.extinction(x + np.array(axis, float) * (q + 0.5) * step) * step
            escape = np.minimum(escape, acc)
        for j, b in enumerate(BETAS):
            k_sun[j, idx] += w * np.exp(-b * tau)
            k_esc[j, idx] += w * np.exp(-b * tau) * (1.0 - np.exp(-0.05 * escape))
        trans[idx] *= seg
    return k_sun, k_esc


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--spp", type=int, default=512)
    args = ap.parse_args()
    blender_env.install_extension()
    import numpy as np
    import test_clouds_oracle as oracle
    from bl_ext.user_default.firmament.core import clouds
    scene = blender_env.new_scene()
    values, origin = oracle._cloud_grid()
    with tempfile.TemporaryDirectory() as tmp:
        oracle._scene(scene, tmp, values, origin)
        ref = oracle._render(scene, tmp, "ms_ref", args.spp, 64)[..., 0]
        scene.cycles.seed = 99
        other = oracle._render(scene, tmp, "ms_128", 128, 64)[..., 0]
    p_noise = oracle.psnr(other, ref)
    # var(128) = (spp / 128) var(spp): mse(128 vs spp) = (spp / 128 + 1) var(spp)
    floor = p_noise + 10.0 * math.log10(args.spp / 128 + 1.0)
    field = clouds.grid_field(values, origin, oracle.VOXEL_M)
    o, d = oracle._rays()
    k_sun, k_esc = features(field, o, np.ascontiguousarray(d), oracle.SUN_DIR, np, clouds)
    r = ref.reshape(-1)
    print(f"Cycles' own noise at {args.spp} spp: {floor:.1f} dB")
    for name, basis in (("any function of the sun's optical depth (octaves included)", k_sun),
                        ("... plus the escape depth", np.concatenate([k_sun, k_esc]))):
        coef, *_ = np.linalg.lstsq(basis.T, r, rcond=None)
        fit = basis.T @ coef
        print(f"ceiling, {name}: {oracle.psnr(fit.reshape(ref.shape), ref):.1f} dB "
              f"(mean ratio {fit.mean() / r.mean():.3f})")
    ours = clouds.march_clouds(o, d, None, None, [oracle.SUN_DIR], [[1.0, 1.0, 1.0]], field=field,
                               lighting=clouds.CloudLighting(phase=((oracle.G, 1.0),)), shadow="exact",
                               steps=192, shadow_steps=96)[0][:, 0]
    print(f"the shipped octaves (a, b, c = {clouds.MS_A}, {clouds.MS_B}, {clouds.MS_C}): "
          f"{oracle.psnr(ours.reshape(ref.shape), ref):.1f} dB")


if __name__ == "__main__":
    main()
