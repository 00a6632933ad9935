"""tests/blender: real Blender (bpy 5.3) headless, with the built extension installed and enabled.

Blender writes its messages to fd 2; pytest captures fd 2 per test and prints it with a failure.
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
