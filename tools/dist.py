"""Build the extension zips with Blender's own extension CLI (`make dist`).

Fetches the OpenEXR wheels named in blender_manifest.toml from PyPI (never committed),
validates the source tree, builds one zip per platform (`--split-platforms`) into dist/,
and validates every zip. Prints the zip paths, one per line, on stdout.
"""
import os
import re
import subprocess
import sys
import tomllib

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
WHEEL_RE = re.compile(r"^(?P<name>[^-]+)-(?P<ver>[^-]+)-(?P<py>[^-]+)-(?P<abi>[^-]+)-(?P<plat>[^-]+)\.whl$")


def blender_ext_cli():
    import importlib.util
    spec = importlib.util.find_spec("bpy")
    if spec is None or not spec.submodule_search_locations:
        sys.exit("dist: bpy is not installed in this Python; run tools/bootstrap.sh first")
    base = spec.submodule_search_locations[0]
    for version in sorted(os.listdir(base)):
        cli = os.path.join(base, version, "scripts", "addons_core", "bl_pkg", "cli", "blender_ext.py")
        if os.path.isfile(cli):
            return cli
    sys.exit("dist: blender_ext.py not found inside the bpy package")


def fetch_wheels(manifest):
    for rel in manifest.get("wheels", []):
        path = os.path.normpath(os.path.join(ROOT, rel))
        if os.path.isfile(path):
            continue
        m = WHEEL_RE.match(os.path.basename(path))
        if not m:
            sys.exit(f"dist: cannot parse wheel file name {rel!r}")
        os.makedirs(os.path.dirname(path), exist_ok=True)
        # A platform tag like macosx_11_0_arm64 or manylinux_2_28_x86_64 is passed as is.
        cmd = [sys.executable, "-m", "pip", "download", "--quiet", "--no-deps", "--only-binary=:all:",
               "--python-version", f"{m['py'][2]}.{m['py'][3:]}",  # cp313 -> 3.13
               "--implementation", "cp", "--abi", m["abi"], "--platform", m["plat"],
               f"{m['name']}=={m['ver']}", "-d", os.path.dirname(path)]
        print("dist: fetching", os.path.basename(path), file=sys.stderr)
        subprocess.run(cmd, check=True)
        if not os.path.isfile(path):
            sys.exit(f"dist: pip did not produce {rel}")


def run_cli(cli, *args):
    proc = subprocess.run([sys.executable, cli, *args], capture_output=True, text=True)
    if proc.returncode != 0:
        sys.stderr.write(proc.stdout + proc.stderr)
        sys.exit(f"dist: blender_ext {' '.join(args[:1])} failed")
    return proc.stdout


def main(argv):
    out_dir = os.path.abspath(argv[1]) if len(argv) > 1 else os.path.join(ROOT, "dist")
    with open(os.path.join(ROOT, "blender_manifest.toml"), "rb") as fh:
        manifest = tomllib.load(fh)
    fetch_wheels(manifest)
    cli = blender_ext_cli()
    run_cli(cli, "validate", ROOT)
    os.makedirs(out_dir, exist_ok=True)
    for name in os.listdir(out_dir):
        if name.startswith(manifest["id"] + "-") and name.endswith(".zip"):
            os.remove(os.path.join(out_dir, name))
    run_cli(cli, "build", "--source-dir", ROOT, "--output-dir", out_dir, "--split-platforms")
    zips = sorted(os.path.join(out_dir, n) for n in os.listdir(out_dir) if n.endswith(".zip"))
    if len(zips) != len(manifest["platforms"]):
        sys.exit(f"dist: expected {len(manifest['platforms'])} zips, got {zips}")
    for z in zips:
        run_cli(cli, "validate", z)
        print(z)


if __name__ == "__main__":
    main(sys.argv)
