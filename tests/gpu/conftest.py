"""tests/gpu: the gpu module (Mesa llvmpipe, OpenGL 4.5) under bpy 5.3 headless, extension installed.

Like tests/blender: the built extension is installed and enabled before `import bpy`, then
`gpu.init()` runs once. bpy 5.3 as a module writes its log (CLG, including the shader compiler's
messages) to fd 1 and EGL/driver chatter to fd 2; pytest's default fd capture keeps both per test
and prints them with a failure ("Captured stdout/stderr call"). shaders.load_shader captures both
fds around a compile and writes what it caught back, so the driver's own text is never lost.
"""
import importlib
import os
import sys

import pytest

sys.path.insert(0, os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
import harness  # noqa: E402

harness.install_extension()

import gpu  # noqa: E402

gpu.init()  # once per process (this conftest is imported once); a second call is harmless


@pytest.fixture(scope="session")
def shaders():
    """The installed shader loader, bl_ext.user_default.firmament.addon.engine.shaders."""
    return importlib.import_module(harness.PKG + ".addon.engine.shaders")
