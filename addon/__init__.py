"""The Blender side of Firmament: properties, handlers, rig, UI and operators, registered in rank order."""
import importlib

# Registration order follows the import ranks (docs/ARCHITECTURE.md); unregister reverses it.
_MODULE_NAMES = ()


def _modules():
    return [importlib.import_module(f"{__package__}.{name}") for name in _MODULE_NAMES]


def register():
    for mod in _modules():
        mod.register()


def unregister():
    for mod in reversed(_modules()):
        mod.unregister()
