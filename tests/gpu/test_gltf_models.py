"""The engine on content nobody on the project made (issue 13): each Khronos glTF sample model in
tests/assets/gltf (licences in its LICENSE.md), imported with Blender's own glTF importer under a
sun and a grey world (tests/gpu/gltf_scenes.py), rendered by the engine, by EEVEE and by Cycles
(direct light only, glTF's rules: emission seen by the camera only, single-sided materials culled
for camera rays). The bound: the engine at >= 28 dB against Cycles with the mean within 10 %; where
EEVEE itself stays below 29 dB in the same test, at least EEVEE's score minus 1 dB. And nothing the
importer makes may read "not supported": every node is compiled (addon/engine/node_compiler.py).

Measured at 192x108 on llvmpipe (engine / EEVEE dB, engine mean ratio), next to what the issue
measured before the node compiler (engine, EEVEE):"""
import os

import bpy
import numpy as np
import pytest

import engine_scenes as es
import gltf_scenes as gs
import harness
from bl_ext.user_default.firmament.addon.engine import render_engine

MEASURED = {
    # name: (engine dB, EEVEE dB, engine mean ratio) measured here; the "today" in the comment
    "AlphaBlendModeTest": (35.2, 37.3, 1.012),       # was 21.0 (26.7)
    "EmissiveStrengthTest": (31.9, 33.2, 1.020),     # was 44.0 (51.5), against a Cycles that let emission light
    "MultiUVTest": (36.0, 35.0, 1.035),              # was 13.3 (31.7)
    "NegativeScaleTest": (29.7, 36.0, 1.025),        # was 23.1 (29.9)
    "NormalTangentMirrorTest": (40.1, 40.9, 1.009),  # was 10.6 (29.6)
    "TextureCoordinateTest": (38.4, 43.5, 1.007),    # was 4.5 (32.5)
    "TextureTransformTest": (35.7, 31.9, 1.004),     # was 8.6 (21.4)
    "VertexColorTest": (34.7, 37.1, 1.019),          # was 4.0 (31.7)
    "WaterBottle": (45.2, 44.1, 1.001),              # was 25.5 (50.1)
}
DIFF_DIR = os.path.join(harness.ROOT, "out", "test-diffs")


@pytest.mark.parametrize("name", sorted(gs.MODELS))
def test_gltf_model_matches_cycles(tmp_path, name):
    scene = harness.new_scene()
    gs.import_model(scene, name)
    got = es.render(scene, "FIRMAMENT", str(tmp_path / "firmament.exr"))
    report = render_engine.last_report[scene.name]
    eevee = es.render(scene, "BLENDER_EEVEE", str(tmp_path / "eevee.exr"))
    gs.cycles_reference(scene)
    ref = es.render(scene, "CYCLES", str(tmp_path / "cycles.exr"))
    p, p_eevee = es.psnr(ref, got), es.psnr(ref, eevee)
    ratio = float(got.mean() / ref.mean())
    print(f"{name}: engine {p:.1f} dB, EEVEE {p_eevee:.1f} dB, mean ratio {ratio:.3f} "
          f"(measured {MEASURED[name]})")
    assert report["error"] is None
    silent = [w for w in report["warnings"] if "not supported" in w]
    assert not silent, silent
    bound = 28.0 if p_eevee >= 29.0 else min(28.0, p_eevee - 1.0)
    if p < bound or abs(ratio - 1.0) > 0.10:
        os.makedirs(DIFF_DIR, exist_ok=True)
        es.comparison_png(os.path.join(DIFF_DIR, f"gltf_{name}.png"), [ref[::-1], got[::-1], eevee[::-1]])
    assert p >= bound, (p, bound)
    assert abs(ratio - 1.0) <= 0.10, ratio
    assert np.isfinite(got).all()
