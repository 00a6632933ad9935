"""core/ is pure numpy: it imports with bpy, gpu, mathutils and bmesh absent, and never names them."""
import ast
import os
import pkgutil
import subprocess
import sys

from conftest import ROOT

BLENDER_MODULES = ("bpy", "gpu", "mathutils", "bmesh", "gpu_extras", "bpy_extras", "bl_math", "aud", "blf")


def core_modules():
    import core
    return sorted("core." + m.name for m in pkgutil.iter_modules(core.__path__))


def test_core_has_modules():
    mods = core_modules()
    for name in ("core.astronomy", "core.weather", "core.weather_file", "core.weather_params", "core.sunlight"):
        assert name in mods


def test_core_imports_with_blender_modules_blocked():
    code = (
        "import sys\n"
        f"for m in {BLENDER_MODULES!r}: sys.modules[m] = None  # any import of them raises ImportError\n"
        f"for m in {core_modules()!r}: __import__(m)\n"
        "loaded = [m for m in sys.modules if m.split('.')[0] in "
        f"{BLENDER_MODULES!r} and sys.modules[m] is not None]\n"
        "assert not loaded, loaded\n"
        "print('ok')\n"
    )
    proc = subprocess.run([sys.executable, "-c", code], cwd=ROOT, capture_output=True, text=True)
    assert proc.returncode == 0 and proc.stdout.strip() == "ok", proc.stderr


def test_core_source_never_imports_blender():
    offenders = []
    for dirpath, _, files in os.walk(os.path.join(ROOT, "core")):
        for fn in files:
            if not fn.endswith(".py"):
                continue
            path = os.path.join(dirpath, fn)
            tree = ast.parse(open(path, encoding="utf-8").read(), path)
            for node in ast.walk(tree):
                names = []
                if isinstance(node, ast.Import):
                    names = [a.name for a in node.names]
                elif isinstance(node, ast.ImportFrom) and node.level == 0 and node.module:
                    names = [node.module]
                offenders += [(path, node.lineno, n) for n in names if n.split(".")[0] in BLENDER_MODULES]
    assert offenders == []
