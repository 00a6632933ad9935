"""Golden images of the Firmament engine on llvmpipe: scenes with no outside oracle (forward and
textured materials, the debug views), compared as displayed (Standard view transform).

Tolerance: mean |difference| <= 0.01 and 99th percentile <= 0.08 of display values (drivers and
float16 round differently; a broken pass moves far more). On failure a golden | got | x4 diff PNG
goes to out/test-diffs/. Regenerate after an intended change with FIRMAMENT_UPDATE_GOLDENS=1
(and look at the pictures before committing them)."""
import os

import numpy as np
import pytest

import engine_scenes as es
import harness

from bl_ext.user_default.firmament.core import exr

GOLDEN_DIR = os.path.join(os.path.dirname(os.path.abspath(__file__)), "golden")
DIFF_DIR = os.path.join(harness.ROOT, "out", "test-diffs")
MEAN_TOL, P99_TOL = 0.01, 0.08


def _materials(scene):
    return es.materials_scene(scene)


def _cascades(scene):
    scene = es.shadow_scene(scene, lights=("SUN",))
    scene.camera.data.clip_end = 60.0
    scene.firmament_render.debug_view = "CASCADES"
    return scene


def _clusters(scene):
    scene = es.many_lights_scene(scene)
    scene.firmament_render.debug_view = "LIGHT_COUNT"
    return scene


def _shadows(scene):
    return es.shadow_scene(scene)


SCENES = {"materials": _materials, "cascades_debug": _cascades, "clusters_debug": _clusters, "shadows": _shadows}


@pytest.mark.parametrize("name", sorted(SCENES))
def test_golden_image(tmp_path, name):
    scene = SCENES[name](harness.new_scene())
    got = es.render(scene, "FIRMAMENT", str(tmp_path / f"{name}.exr"))[::-1]      # bottom row first
    path = os.path.join(GOLDEN_DIR, f"{name}.exr")
    if os.environ.get("FIRMAMENT_UPDATE_GOLDENS"):
        exr.write_rgb(path, got, half=True)
        print(f"wrote golden {path}")
    assert os.path.exists(path), f"no golden image {path}: run with FIRMAMENT_UPDATE_GOLDENS=1"
    want = exr.read_rgb(path)
    assert want.shape == got.shape
    diff = np.abs(es.display(got) - es.display(want))
    mean, p99 = float(diff.mean()), float(np.percentile(diff, 99))
    print(f"golden {name}: mean {mean:.4f} p99 {p99:.4f}")
    if mean > MEAN_TOL or p99 > P99_TOL:
        out = os.path.join(DIFF_DIR, f"golden_{name}.png")
        es.comparison_png(out, [want[::-1], got[::-1]])
        pytest.fail(f"{name}: mean {mean:.4f} (<= {MEAN_TOL}), p99 {p99:.4f} (<= {P99_TOL}) vs the golden; see {out}")
    assert got.max() > 0.05        # never a black frame
