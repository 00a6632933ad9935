"""Where weather presets live: the shipped ones in the extension's presets/weathers/, the user's own
in Blender's user presets folder (scripts/presets/firmament/weathers), as weather files."""
import os

import bpy

PRESET_SUBDIR = os.path.join("firmament", "weathers")
PRESET_EXTENSIONS = {".tsv", ".csv"}
SHIPPED_DIR = os.path.join(os.path.dirname(os.path.dirname(os.path.abspath(__file__))), "presets", "weathers")


def user_dir(create=False):
    return bpy.utils.user_resource('SCRIPTS', path=os.path.join("presets", PRESET_SUBDIR), create=create)


def search_dirs():
    """Shipped presets first, then the user's, then any other preset paths Blender knows."""
    dirs = [SHIPPED_DIR, user_dir()]
    for d in bpy.utils.preset_paths(PRESET_SUBDIR):
        if d not in dirs:
            dirs.append(d)
    return [d for d in dirs if d and os.path.isdir(d)]


def preset_files():
    """(label, path) of every preset, shipped ones first; a user preset shadows a shipped one of the same file name."""
    seen = {}
    for d in search_dirs():
        for fn in sorted(os.listdir(d)):
            stem, ext = os.path.splitext(fn)
            if ext.lower() in PRESET_EXTENSIONS:
                seen[stem] = os.path.join(d, fn)
    return [(bpy.path.display_name(stem), path) for stem, path in seen.items()]


def preset_file_name(weather_name):
    """A safe file name for a user preset from a weather name."""
    safe = bpy.path.clean_name(weather_name.strip().lower()).strip("_") or "weather"
    return safe + ".tsv"
