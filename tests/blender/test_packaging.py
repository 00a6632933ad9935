"""The extension as users get it: Blender's validator on the tree and every zip, and what the zips hold."""
import os
import subprocess
import sys
import tomllib
import zipfile

import bpy

import harness

ROOT = harness.ROOT


def manifest():
    with open(os.path.join(ROOT, "blender_manifest.toml"), "rb") as fh:
        return tomllib.load(fh)


def cli():
    return os.path.join(bpy.utils.system_resource('SCRIPTS'), "addons_core", "bl_pkg", "cli", "blender_ext.py")


def validate(path):
    return subprocess.run([sys.executable, cli(), "validate", path], capture_output=True, text=True)


def zips():
    d = os.path.dirname(harness.build_zip())
    return sorted(os.path.join(d, n) for n in os.listdir(d) if n.endswith(".zip"))


def test_validator_passes_on_tree():
    proc = validate(ROOT)
    assert proc.returncode == 0, proc.stdout + proc.stderr


def test_one_valid_zip_per_platform_with_its_wheel():
    m = manifest()
    found = zips()
    assert len(found) == len(m["platforms"]) == 4
    wheel_tag = {"linux_x64": "manylinux", "macos_arm64": "arm64", "macos_x64": "macosx_10_15_x86_64",
                 "windows_x64": "win_amd64"}
    for z in found:
        proc = validate(z)
        assert proc.returncode == 0, (z, proc.stdout + proc.stderr)
        names = zipfile.ZipFile(z).namelist()
        plat = next(k for k in wheel_tag if k in os.path.basename(z))
        wheels = [n for n in names if n.endswith(".whl")]
        assert len(wheels) == 1 and wheel_tag[plat] in wheels[0], (z, wheels)
        assert "__init__.py" in names and "blender_manifest.toml" in names
        assert any(n.startswith("presets/weathers/") for n in names)
        assert any(n.startswith("shaders_glsl/") for n in names)
        # test-only shaders live in tests/gpu/glsl, not in what users get
        assert not any(n.startswith("shaders_glsl/test") or "two_sampler" in n for n in names), z
        for excluded in ("tests/", "tools/", ".ci/", ".venv/", "Makefile", "requirements-dev.txt", ".git/"):
            assert not any(n.startswith(excluded) for n in names), (z, excluded)
        assert not any("__pycache__" in n for n in names)


def test_manifest_fields():
    m = manifest()
    assert m["id"] == "firmament"
    assert m["license"] == ["SPDX:GPL-3.0-or-later"]
    assert m["permissions"]["files"]
    # blender_version_min is the Blender these tests run on
    assert tuple(int(x) for x in m["blender_version_min"].split(".")) == tuple(bpy.app.version)
    assert "paths_exclude_pattern" in m["build"]


def test_no_binaries_committed():
    proc = subprocess.run(["git", "ls-files"], cwd=ROOT, capture_output=True, text=True)
    assert proc.returncode == 0, proc.stderr
    tracked = proc.stdout.split()
    assert not [f for f in tracked if f.endswith((".whl", ".zip", ".so", ".dll", ".dylib"))]
