# SPDX-License-Identifier: GPL-3.0-or-later
"""Firmament: time of day, weather, a physically based sky and probe lighting for Blender.

This file only registers and unregisters, in the import ranks of docs/ARCHITECTURE.md;
the work lives in core/ (pure numpy), addon/ (the Blender side) and operators/.
"""
import importlib

_MODULES = ("addon.props", "addon.probes", "addon.reflection_probes", "addon.fog_volumes", "addon.handlers", "operators", "addon.ui", "addon.probe_draw",
            "addon.engine.render_engine")


def _modules():
    return [importlib.import_module(f"{__package__}.{name}") for name in _MODULES]


def register():
    for mod in _modules():
        mod.register()


def unregister():
    for mod in reversed(_modules()):
        mod.unregister()
