"""Run Blender (bpy) with Firmament installed the way a user gets it: tests, demo and benchmarks.

`install_extension()` must run before the first `import bpy` of the process, because Blender
reads BLENDER_USER_RESOURCES once at start-up. It builds the Linux zip with tools/dist.py
(Blender's own extension CLI), points Blender at a fresh, isolated user-resources folder,
installs the zip into the `user_default` repository and enables it, so the add-on runs as
`bl_ext.user_default.firmament`, exactly as it does for a user.
"""
import glob
import os
import subprocess
import sys
import tempfile

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))  # the repo root
PKG = "bl_ext.user_default.firmament"
_state = {}


def build_zip():
    """Build the zips once per test session (reused via FIRMAMENT_TEST_DIST) and return the Linux one."""
    out = os.environ.get("FIRMAMENT_TEST_DIST")
    if not out:
        out = tempfile.mkdtemp(prefix="firmament-dist-")
        subprocess.run([sys.executable, os.path.join(ROOT, "tools", "dist.py"), out], check=True,
                       stdout=subprocess.DEVNULL)
        os.environ["FIRMAMENT_TEST_DIST"] = out
    zips = glob.glob(os.path.join(out, "firmament-*-linux_x64.zip"))
    if len(zips) != 1:
        raise RuntimeError(f"expected one linux zip in {out}, found {zips}")
    return zips[0]


def install_extension():
    """Install and enable the built extension in an isolated user folder; return the add-on module."""
    if "module" in _state:
        return _state["module"]
    if "bpy" in sys.modules:
        raise RuntimeError("install_extension() must run before bpy is imported")
    zip_path = build_zip()
    user = tempfile.mkdtemp(prefix="firmament-user-")
    os.environ["BLENDER_USER_RESOURCES"] = user
    import bpy
    import importlib
    result = bpy.ops.extensions.package_install_files(filepath=zip_path, repo="user_default",
                                                      enable_on_install=True)
    if result != {"FINISHED"}:
        raise RuntimeError(f"installing {zip_path} returned {result}")
    module = importlib.import_module(PKG)
    if PKG not in bpy.context.preferences.addons:
        raise RuntimeError(f"{PKG} is installed but not enabled")
    _state.update(module=module, user=user, zip=zip_path)
    return module


def user_folder():
    return _state["user"]


def new_scene():
    """An empty factory scene; the extension stays enabled."""
    import bpy
    bpy.ops.wm.read_homefile(use_empty=True)
    return bpy.context.scene
