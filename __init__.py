# SPDX-License-Identifier: GPL-3.0-or-later
"""Firmament: time of day, weather, a physically based sky and probe lighting for Blender.

This file only registers and unregisters; the work lives in core/ (pure numpy),
addon/ (the Blender side) and operators/. See docs/ARCHITECTURE.md.
"""


def register():
    from . import addon
    addon.register()


def unregister():
    from . import addon
    addon.unregister()
