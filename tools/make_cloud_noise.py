"""`make cloud-noise`: generate the clouds' tileable 3D Perlin-Worley noise texture into data/.

Deterministic (core.cloud_noise: fixed seed, elementwise float64 arithmetic): a regeneration
reproduces the committed data/cloud_noise.exr bit for bit (tests/core/test_clouds.py checks it).

Usage: python tools/make_cloud_noise.py [out_dir]
"""
import os
import sys
import time

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
sys.path.insert(0, ROOT)

from core import cloud_noise  # noqa: E402


def main(argv=None):
    argv = sys.argv[1:] if argv is None else argv
    out_dir = argv[0] if argv else os.path.join(ROOT, "data")
    t0 = time.perf_counter()
    tex = cloud_noise.generate()
    os.makedirs(out_dir, exist_ok=True)
    path = os.path.join(out_dir, cloud_noise.NOISE_FILE)
    cloud_noise.save_cloud_noise(tex, path)
    print(f"cloud noise: {tex.shape} written to {path} in {time.perf_counter() - t0:.2f} s "
          f"({os.path.getsize(path)} bytes)")


if __name__ == "__main__":
    main()
