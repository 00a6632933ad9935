"""Test-side name for tools/blender_env.py (install the built extension before importing bpy)."""
import os
import sys

sys.path.insert(0, os.path.join(os.path.dirname(os.path.dirname(os.path.abspath(__file__))), "tools"))
from blender_env import PKG, ROOT, build_zip, install_extension, new_scene, user_folder  # noqa: E402,F401
