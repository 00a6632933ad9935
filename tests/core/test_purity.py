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


def _files_containing(folders, markers, skip):
    """(file, marker) for every .py file under ROOT/folders (but the paths ending in `skip`) that
    contains one of `markers`."""
    found = []
    for folder in folders:
        for dirpath, _, files in os.walk(os.path.join(ROOT, folder)):
            for name in files:
                path = os.path.join(dirpath, name)
                if not name.endswith(".py") or path.endswith(skip):
                    continue
                with open(path, encoding="utf-8") as fh:
                    text = fh.read()
                found += [(os.path.relpath(path, ROOT), m) for m in markers if m in text]
    return found


def test_colour_constants_live_in_core_colour_only():
    """One CIE observer, one XYZ -> Rec.709 matrix, one set of luminance weights (core.colour):
    a second copy drifts (they were in five files)."""
    copies = _files_containing(("core", "addon", "tools"), ("3.2404542", "0.2126, 0.7152, 0.0722", "599.8, 37.9, 31.0"),
                               os.path.join("core", "colour.py"))
    assert not copies, copies


def test_celestial_and_stars_do_not_import_each_other_at_load():
    """core.celestial gets its colours and zero point from core.colour, so the celestial <-> stars
    import circle is gone (stars still asks celestial lazily, inside two functions)."""
    for name, other in (("celestial.py", "stars"),):
        with open(os.path.join(ROOT, "core", name), encoding="utf-8") as fh:
            tree = ast.parse(fh.read())
        top = [n for n in tree.body if isinstance(n, (ast.Import, ast.ImportFrom))]
        names = {a.name for n in top for a in n.names} | {n.module or "" for n in top if isinstance(n, ast.ImportFrom)}
        assert other not in names and f".{other}" not in names, names


def test_node_trees_are_made_in_one_place():
    """Every world and material the add-on makes comes from addon/nodes/builder.py (there were
    seven copies of new datablock + use_nodes + clear)."""
    copies = _files_containing(("addon",), ("use_nodes = True", "worlds.new(", "materials.new("),
                               os.path.join("nodes", "builder.py"))
    assert not copies, copies
