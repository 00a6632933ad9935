import addon_utils
import bpy

import harness


def test_installed_as_user_extension(ext):
    assert ext.__name__ == harness.PKG
    assert ext.__file__.startswith(harness.user_folder())
    assert harness.PKG in bpy.context.preferences.addons


def test_survives_read_homefile(scene):
    assert harness.PKG in bpy.context.preferences.addons
    loaded, enabled = addon_utils.check(harness.PKG)
    assert loaded and enabled
