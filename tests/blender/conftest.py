"""tests/blender: real Blender (bpy 5.3) headless, with the built extension installed and enabled.

bpy writes its log to fd 1 and the GL/EGL layer to fd 2; pytest captures both fds per test
and prints them with a failure, so Blender's own messages show next to the assertion.
"""
import os
import sys

sys.path.insert(0, os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
import harness  # noqa: E402

harness.install_extension()

import pytest  # noqa: E402


@pytest.fixture
def ext():
    return harness.install_extension()


@pytest.fixture
def scene():
    return harness.new_scene()
