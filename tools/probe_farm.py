"""Probe bakes spread over processes or machines (a render farm, e.g. Blender's Flamenco).

    python tools/probe_farm.py plan  scene.blend [--chunks N]           one command line per chunk, then the merge
    python tools/probe_farm.py bake  scene.blend --grid NAME --range A:B bake probes [A, B) of a grid
    python tools/probe_farm.py merge scene.blend [--grid NAME]           assemble the chunks into the cache

Each `bake` is an independent headless process: it opens the saved .blend (read-only), bakes its
range with Cycles and writes `//firmament_cache/<uid>.chunk-A-B.exr` (+ .json with the scene and
grid signatures it saw). `merge` checks that the chunks cover every probe exactly once, come from
the same scene and grid, and are undamaged, then writes the grid's regular cache file and manifest
entry (core.probe_cache), the same result as a bake from the UI. The processes need the extension
(tools/blender_env.install_extension) and a shared folder next to the .blend.
"""
import argparse
import os
import shlex
import sys

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import blender_env  # noqa: E402


def _open(path):
    blender_env.install_extension()
    import bpy
    bpy.ops.wm.open_mainfile(filepath=os.path.abspath(path))
    return bpy


def _grids(bpy, name=None):
    from bl_ext.user_default.firmament.addon import probes
    objs = probes.grid_objects(bpy.context.scene)
    if name is not None:
        objs = [o for o in objs if o.name == name]
        if not objs:
            raise SystemExit(f"probe_farm: no Firmament probe grid named {name!r} in {bpy.data.filepath}")
    return objs


def plan(args):
    bpy = _open(args.blend)
    from bl_ext.user_default.firmament.addon import probes
    from bl_ext.user_default.firmament.core import probe_cache
    py = shlex.quote(sys.executable)
    me = shlex.quote(os.path.abspath(__file__))
    blend = shlex.quote(os.path.abspath(args.blend))
    lines = []
    for obj in _grids(bpy):
        if not obj.firmament_probe.uid:
            raise SystemExit(f"probe_farm: grid {obj.name!r} has no cache ID yet; open the file in Blender "
                             "(or add the grid with Add > Firmament Probe Grid) and save it")
        for a, b in probe_cache.chunk_ranges(probes.probe_count(obj), args.chunks):
            lines.append(f"{py} {me} bake {blend} --grid {shlex.quote(obj.name)} --range {a}:{b}")
    for line in lines:
        print(line)
    print(f"{py} {me} merge {blend}")
    return lines


def bake(args):
    bpy = _open(args.blend)
    from bl_ext.user_default.firmament.addon import probes
    from bl_ext.user_default.firmament.core import probe_cache
    (obj,) = _grids(bpy, args.grid)
    if not obj.firmament_probe.uid:
        raise SystemExit(f"probe_farm: grid {obj.name!r} has no cache ID; run `plan` and save first")
    start, stop = (int(x) for x in args.range.split(":"))
    n = probes.probe_count(obj)
    if not 0 <= start < stop <= n:
        raise SystemExit(f"probe_farm: range {start}:{stop} is outside the grid's {n} probes")
    bpy.context.view_layer.update()
    scene_sig, grid_sig = probes.signatures(bpy.context.scene, obj)
    transfer, local, sun, valid = probes.bake_range(bpy.context.scene, obj, start, stop)
    path = probe_cache.write_chunk(probes.cache_folder(), obj.firmament_probe.uid, start, stop, transfer, local,
                                   n, scene_sig, grid_sig, validity=valid, sun=sun)
    print(f"probe_farm: baked {obj.name} probes {start}:{stop} -> {path}")


def merge(args):
    bpy = _open(args.blend)
    from bl_ext.user_default.firmament.addon import probes
    from bl_ext.user_default.firmament.core import probe_cache
    bpy.context.view_layer.update()
    for obj in _grids(bpy, args.grid):
        p = obj.firmament_probe
        scene_sig, grid_sig = probes.signatures(bpy.context.scene, obj)
        try:
            n = probe_cache.merge_chunks(probes.cache_folder(), p.uid, probes.probe_count(obj), scene_sig, grid_sig,
                                         info={"mode": p.mode, "samples": p.samples, "object": obj.name})
        except ValueError as exc:
            raise SystemExit(f"probe_farm: {obj.name}: {exc}")
        print(f"probe_farm: merged {n} probes of {obj.name}")


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    sub = ap.add_subparsers(dest="cmd", required=True)
    a = sub.add_parser("plan")
    a.add_argument("blend")
    a.add_argument("--chunks", type=int, default=4)
    a = sub.add_parser("bake")
    a.add_argument("blend")
    a.add_argument("--grid", required=True)
    a.add_argument("--range", required=True)
    a = sub.add_parser("merge")
    a.add_argument("blend")
    a.add_argument("--grid")
    args = ap.parse_args(argv)
    {"plan": plan, "bake": bake, "merge": merge}[args.cmd](args)


if __name__ == "__main__":
    main()
