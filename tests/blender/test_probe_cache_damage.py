"""A damaged or newer probe cache in Blender: the grid's panel shows what is wrong as a warning row,
the viewport's per-grid draw data falls back to grey dots, nothing raises; the bake operator
replaces a damaged manifest (entry or whole file) and refuses a newer Firmament's, losing nothing."""
import json
import os

import numpy as np
import pytest

import bpy

from bl_ext.user_default.firmament.addon import probe_draw, probes
from bl_ext.user_default.firmament.core import probe_cache
from test_probe_ops import add_grid, panel_labels

SKY = np.zeros((9, 3))
SKY[0] = 10.0

# name -> (manifest text from the baked manifest dict and the grid's uid, what the message says)
DAMAGE = {
    "truncated": (lambda m, uid: json.dumps(m)[:40], "not valid JSON"),
    "null": (lambda m, uid: "null", "is null, expected an object"),
    "nested too deeply": (lambda m, uid: "[" * 100000, "nested too deeply"),
    "grids a number": (lambda m, uid: json.dumps({**m, "grids": 5}), "'grids' is a number (5)"),
    "entry a list": (lambda m, uid: json.dumps({**m, "grids": {uid: [1]}}), "is a list, expected an object"),
    "probes a string": (lambda m, uid: json.dumps({**m, "grids": {uid: {**m["grids"][uid], "probes": "8"}}}),
                        "'probes' is a string ('8')"),
    "done null": (lambda m, uid: json.dumps({**m, "grids": {uid: {**m["grids"][uid], "done": None}}}),
                  "'done' is null"),
}


@pytest.fixture
def baked(scene, tmp_path):
    """A saved file with a 2 x 2 x 2 grid whose cache holds a bake under the scene's signatures
    (written by core.probe_cache as BakeJob writes it, without the Cycles bake)."""
    bpy.ops.wm.save_as_mainfile(filepath=str(tmp_path / "damage.blend"))
    grid = add_grid(res=(2, 2, 2), samples=4)
    bpy.context.view_layer.update()
    folder = probes.cache_folder()
    transfer = np.tile(np.eye(9), (8, 1, 1))
    probe_cache.write_grid(folder, grid.firmament_probe.uid, transfer, np.zeros((8, 9, 3)), 8, 8,
                           *probes.signatures(bpy.context.scene, grid))
    with open(os.path.join(folder, probe_cache.MANIFEST), encoding="utf-8") as f:
        manifest = json.load(f)
    assert probes.load_grid(grid)[0] is not None
    return grid, folder, manifest


def put(folder, text):
    with open(os.path.join(folder, probe_cache.MANIFEST), "w", encoding="utf-8") as f:
        f.write(text)


def falls_back_with_a_warning(grid, says):
    """load_grid, the panel and the viewport's draw data on a damaged cache: no exception, the
    message in a warning row, grey dots."""
    g, msg = probes.load_grid(grid)
    assert g is None and probe_cache.MANIFEST in msg and says in msg, msg
    assert any(says in text for text in panel_labels(grid)), panel_labels(grid)
    pos, col, lit = probe_draw.grid_draw_data(grid, bpy.context.scene, SKY)
    assert not lit and len(pos) == 8
    np.testing.assert_allclose(col, np.tile(probe_draw.UNBAKED_RGBA, (8, 1)))
    return msg


def test_damaged_manifests_fall_back_in_panel_and_viewport(baked):
    grid, folder, manifest = baked
    for case in sorted(DAMAGE):
        text, says = DAMAGE[case]
        put(folder, text(manifest, grid.firmament_probe.uid))
        falls_back_with_a_warning(grid, says)


@pytest.mark.parametrize("case", ["nested too deeply", "probes a string"])
def test_the_bake_operator_repairs_a_damaged_manifest(baked, case):
    grid, folder, manifest = baked
    uid = grid.firmament_probe.uid
    text, says = DAMAGE[case]
    put(folder, text(manifest, uid))
    falls_back_with_a_warning(grid, says)
    assert bpy.ops.firmament.probe_bake(scope='ALL') == {'FINISHED'}
    g, msg = probes.load_grid(grid)
    assert g is not None and msg == ""
    assert not any("sky-only lighting" in text for text in panel_labels(grid))
    pos, col, lit = probe_draw.grid_draw_data(grid, bpy.context.scene, SKY)
    assert lit
    names = set(os.listdir(folder))
    expected = {probe_cache.MANIFEST, os.path.basename(probe_cache.entry_path(folder, uid))}
    if case == "nested too deeply":                  # the unreadable file is kept beside the new one
        expected.add(probe_cache.DAMAGED_MANIFEST)
    assert names == expected, names


def test_a_newer_format_is_refused_by_the_bake_and_left_alone(baked):
    grid, folder, manifest = baked
    manifest["version"] = probe_cache.FORMAT_VERSION + 1
    put(folder, json.dumps(manifest))
    before = {n: open(os.path.join(folder, n), "rb").read() for n in os.listdir(folder)}
    g, msg = probes.load_grid(grid)
    assert g is None and "newer Firmament" in msg
    assert any("newer Firmament" in text for text in panel_labels(grid))
    assert not probe_draw.grid_draw_data(grid, bpy.context.scene, SKY)[2]
    # an operator's ERROR report reaches a Python caller as RuntimeError (the UI shows it as a report)
    with pytest.raises(RuntimeError, match="newer Firmament"):
        bpy.ops.firmament.probe_bake(scope='ALL')
    assert {n: open(os.path.join(folder, n), "rb").read() for n in os.listdir(folder)} == before
