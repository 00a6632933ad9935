"""`make gltf-gallery`: the Khronos glTF sample models (tests/assets/gltf) rendered by Cycles (glTF's
rules, direct light), the Firmament engine and EEVEE, side by side, one row per model, into
docs/images/gltf_models.png, with each one's PSNR against Cycles printed (the setup of
tests/gpu/test_gltf_models.py). ~2 min here.

Usage: python tools/gltf_gallery.py [--out docs/images/gltf_models.png]
"""
import argparse
import os
import sys
import tempfile

HERE = os.path.dirname(os.path.abspath(__file__))
ROOT = os.path.dirname(HERE)
sys.path.insert(0, HERE)
sys.path.insert(0, os.path.join(ROOT, "tests", "gpu"))
import blender_env  # noqa: E402


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", default=os.path.join(ROOT, "docs", "images", "gltf_models.png"))
    args = ap.parse_args()
    blender_env.install_extension()
    import numpy as np
    import engine_scenes as es
    import gltf_scenes as gs
    rows = []
    with tempfile.TemporaryDirectory() as tmp:
        for name in sorted(gs.MODELS):
            scene = blender_env.new_scene()
            gs.import_model(scene, name)
            got = es.render(scene, "FIRMAMENT", os.path.join(tmp, "f.exr"))
            eevee = es.render(scene, "BLENDER_EEVEE", os.path.join(tmp, "e.exr"))
            gs.cycles_reference(scene)
            ref = es.render(scene, "CYCLES", os.path.join(tmp, "c.exr"))
            print(f"{name}: engine {es.psnr(ref, got):.1f} dB, EEVEE {es.psnr(ref, eevee):.1f} dB", flush=True)
            gap = np.ones((ref.shape[0], 4, 3))
            rows.append(np.concatenate([es.display(ref), gap, es.display(got), gap, es.display(eevee)], 1))
            rows.append(np.ones((4, rows[-1].shape[1], 3)))
    os.makedirs(os.path.dirname(args.out), exist_ok=True)
    es.write_png(args.out, np.concatenate(rows[:-1], 0))
    print(args.out)


if __name__ == "__main__":
    main()
