"""make mutants: plausible regressions the test suite must notice.

Each mutant is one named, exact text edit of one file (a lamp unit constant x1.15, the sky group's
output x1.05, a smoothstep turned linear ...). For each, the working tree is copied to a scratch
folder (tracked and untracked files that git does not ignore, plus the fetched OpenEXR wheels), the
edit is applied there, and the tests that should notice run as their own pytest processes (one per
tier, as `make test` runs them). A mutant is KILLED when a test fails, and the first failing test is
named; it SURVIVES when every selected test passes. First the same selections run on an unmutated
copy: a selection that fails without a mutant would kill everything, so that is an error.

A check run by hand and before a release, not in every CI run (about 5 minutes on 2 cores):

    python tools/mutants.py              # all mutants, then the table
    python tools/mutants.py --list       # names and what each changes
    python tools/mutants.py --only NAME [NAME ...]

Exit status 0 only when every mutant is killed. An edit whose text is no longer found exactly once
is reported as STALE (the code moved: update the list), which also fails.
"""
import argparse
import dataclasses
import os
import re
import shutil
import subprocess
import sys
import tempfile
import time

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))

CORE = "tests/core"
BLENDER = "tests/blender"
GPU = "tests/gpu"


@dataclasses.dataclass(frozen=True)
class Mutant:
    name: str
    why: str                       # the regression, as a reviewer would put it
    path: str                      # file, relative to the repo root
    old: str                       # text that must occur exactly once
    new: str
    runs: tuple                    # ((tier folder, (pytest args ...)), ...) in order


MUTANTS = (
    Mutant("lamp-unit-constant-x1.15", "core.lights' point/spot unit constant 15 % too large",
           "core/lights.py", "POINT_INTENSITY_PER_WATT = 1.0 / (4.0 * np.pi)",
           "POINT_INTENSITY_PER_WATT = 1.15 / (4.0 * np.pi)",
           ((CORE, ("tests/core/test_brdf.py",)), (GPU, ("tests/gpu/test_engine_oracle.py", "-k", "point or spot")))),
    Mutant("engine-point-spot-x1.15", "the engine's point and spot lamps 15 % too bright (sync)",
           "addon/engine/sync.py", "intensity = strength * lights_mod.POINT_INTENSITY_PER_WATT",
           "intensity = strength * lights_mod.POINT_INTENSITY_PER_WATT * 1.15",
           ((GPU, ("tests/gpu/test_engine_oracle.py", "-k", "point or spot")),)),
    Mutant("engine-sun-x1.15", "the engine's sun 15 % too bright (sync)",
           "addon/engine/sync.py", "return LightData(kind=KIND_SUN, color=strength, **common)",
           "return LightData(kind=KIND_SUN, color=strength * 1.15, **common)",
           ((GPU, ("tests/gpu/test_engine_oracle.py", "-k", "spheres or sun_irradiance")),)),
    Mutant("rig-sun-irradiance-x2", "the rig's sun lamp carries twice the direct beam (core.sky)",
           "core/sky.py", "sun_e = [beam * v for v in", "sun_e = [2.0 * beam * v for v in",
           ((CORE, ("tests/core/test_rig_lighting.py",)),)),
    Mutant("sun-transmittance-x1.1", "the sun's transmittance towards its disk 10 % high (core.sky)",
           "core/sky.py", "sun_t = np.array(sky_lut.per_sun(transmittance, sun_el, haziness))",
           "sun_t = np.array(sky_lut.per_sun(transmittance, sun_el, haziness)) * 1.1",
           ((CORE, ("tests/core/test_rig_lighting.py",)),)),
    Mutant("sky-group-x1.05", "the sky node group's output 5 % too bright",
           "addon/nodes/sky_group.py", '"Exposure": float(frame.exposure),', '"Exposure": float(frame.exposure) * 1.05,',
           ((BLENDER, ("tests/blender/test_sky_nodes.py", "-k", "panorama")),)),
    Mutant("engine-dielectric-f0-0.05", "the engine's dielectric F0 0.04 -> 0.05 (material upload)",
           "addon/engine/gpu_scene.py", "f0 = brdf.dielectric_f0(mat.specular, mat.ior, mat.specular_tint)",
           "f0 = brdf.dielectric_f0(mat.specular, mat.ior, mat.specular_tint) * 1.25",
           ((GPU, ("tests/gpu/test_engine_oracle.py", "-k", "spheres or world or rigged")),)),
    Mutant("dielectric-f0-numpy-0.05", "the numpy twin's dielectric F0 0.04 -> 0.05 (core.brdf)",
           "core/brdf.py", "level = np.asarray(specular, np.float64) * 2.0", "level = np.asarray(specular, np.float64) * 2.5",
           ((CORE, ("tests/core/test_brdf.py",)),)),
    Mutant("sh-cosine-lobe", "the SH cosine-lobe factor of band 2 pi/4 -> pi/3 (core.sh)",
           "core/sh.py", "A = np.array([math.pi, 2.0 * math.pi / 3.0, math.pi / 4.0])",
           "A = np.array([math.pi, 2.0 * math.pi / 3.0, math.pi / 3.0])",
           ((CORE, ("tests/core/test_sh.py", "tests/core/test_probe_grid.py")),)),
    Mutant("cluster-sphere-shrunk", "the cluster culling's sphere test with a radius 10 % small",
           "core/clusters.py", "    r2 = r * r\n", "    r2 = (0.9 * r) * (0.9 * r)\n",
           ((CORE, ("tests/core/test_clusters.py",)),)),
    Mutant("cascade-split-lambda", "the cascades' practical-split lambda 0.75 -> 0.5",
           "core/csm.py", "def cascade_splits(near, far, n=4, lam=0.75):", "def cascade_splits(near, far, n=4, lam=0.5):",
           ((CORE, ("tests/core/test_csm.py",)), (GPU, ("tests/gpu/test_engine_oracle.py", "-k", "shadow")),
            (GPU, ("tests/gpu/test_engine_golden.py", "-k", "cascades")))),
    Mutant("weather-blend-linear", "the weather transition's smoothstep replaced by a linear ramp",
           "core/weather.py", "w = s * s * (3.0 - 2.0 * s)", "w = s",
           ((CORE, ("tests/core/test_weather.py",)),)),
    Mutant("exposure-knee", "the night exposure knee at EV -2 instead of -3",
           "core/exposure.py", "NIGHT_KNEE_EV = -3.0", "NIGHT_KNEE_EV = -2.0",
           ((CORE, ("tests/core/test_exposure.py",)),)),
    Mutant("probe-fade-weight", "a probe grid's fade weight squared (not linear over the margin)",
           "core/probe_grid.py", "per_axis = np.clip((1.0 + fade - q) / fade, 0.0, 1.0)",
           "per_axis = np.clip((1.0 + fade - q) / fade, 0.0, 1.0) ** 2",
           ((CORE, ("tests/core/test_probe_grid.py", "tests/core/test_probe_placement.py")),)),
    Mutant("moon-phase-law", "the moon lamp's phase law 0.026 -> 0.028 mag/deg (core.sunlight)",
           "core/sunlight.py", "return 10.0 ** (-0.4 * (0.026 * alpha + 4e-9 * alpha ** 4))",
           "return 10.0 ** (-0.4 * (0.028 * alpha + 4e-9 * alpha ** 4))",
           ((CORE, ("tests/core/test_rig_lighting.py", "tests/core/test_sunlight.py")),)),
    Mutant("moon-disk-phase-law", "the moon disk's phase law 0.026 -> 0.028 mag/deg (core.celestial)",
           "core/celestial.py", "return 10.0 ** (-0.4 * (0.026 * gd + 4e-9 * gd ** 4))",
           "return 10.0 ** (-0.4 * (0.028 * gd + 4e-9 * gd ** 4))",
           ((CORE, ("tests/core/test_celestial.py", "tests/core/test_rig_lighting.py")),)),
    Mutant("engine-mirrored-winding", "mirrored (negative-scale) instances drawn with the default winding",
           "addon/engine/gpu_scene.py", "gpu.state.front_facing_set(mirrored)", "gpu.state.front_facing_set(False)",
           ((GPU, ("tests/gpu/test_engine_edges.py", "-k", "mirrored")),)),
    Mutant("gn-instances-owner-key", "Geometry Nodes instances keyed by their owner's geometry again",
           "addon/engine/sync.py", "if instance_object is not None and data is not None and data != instance_object.data:",
           "if False:",
           ((GPU, ("tests/gpu/test_engine_edges.py", "-k", "geometry_nodes")),)),
    Mutant("lamp-temperature-ignored", "a lamp's colour temperature ignored (sync.light_strength)",
           "addon/engine/sync.py", 'if getattr(light, "use_temperature", False):', "if False:",
           ((GPU, ("tests/gpu/test_engine_edges.py", "-k", "temperature")),)),
    Mutant("equirect-longitude-origin", "the equirectangular panorama centred on the camera's back",
           "core/panorama.py", "phi = uv[..., 0] * (lo[0] - lo[1]) + (math.pi / 2 - lo[0])",
           "phi = uv[..., 0] * (lo[0] - lo[1]) + (-math.pi / 2 - lo[0])",
           ((CORE, ("tests/core/test_panorama.py",)), (GPU, ("tests/gpu/test_engine_edges.py", "-k", "EQUIRECT")))),
    Mutant("ies-normalisation", "the IES candela-to-watt factor 10 % off Cycles' 4 pi / 177.83",
           "core/ies.py", "CYCLES_CANDELA_TO_WATT = 0.0706650768394", "CYCLES_CANDELA_TO_WATT = 0.0706650768394 * 1.1",
           ((CORE, ("tests/core/test_ies.py",)), (GPU, ("tests/gpu/test_engine_oracle.py", "-k", "ies")))),
)


def scratch_copy():
    """The working tree as the tests see it, in a fresh folder (tracked + untracked, not ignored)."""
    files = subprocess.run(["git", "ls-files", "-z", "--cached", "--others", "--exclude-standard"], cwd=ROOT,
                           check=True, capture_output=True).stdout.decode().split("\0")
    dest = tempfile.mkdtemp(prefix="firmament-mutant-")
    for rel in filter(None, files):
        src = os.path.join(ROOT, rel)
        if os.path.isfile(src):
            os.makedirs(os.path.dirname(os.path.join(dest, rel)), exist_ok=True)
            shutil.copy2(src, os.path.join(dest, rel))
    if os.path.isdir(os.path.join(ROOT, "wheels")):          # fetched by tools/dist.py, not committed
        shutil.copytree(os.path.join(ROOT, "wheels"), os.path.join(dest, "wheels"))
    return dest


def apply(mutant, folder):
    path = os.path.join(folder, mutant.path)
    with open(path, encoding="utf-8") as f:
        text = f.read()
    if text.count(mutant.old) != 1:
        return False
    with open(path, "w", encoding="utf-8") as f:
        f.write(text.replace(mutant.old, mutant.new))
    return True


def run_tests(folder, args):
    """(passed, first failing test or '', seconds) of one pytest process in `folder`."""
    env = {k: v for k, v in os.environ.items() if k not in ("FIRMAMENT_TEST_DIST", "PYTEST_ADDOPTS")}
    env["PYTHONDONTWRITEBYTECODE"] = "1"
    t = time.perf_counter()
    r = subprocess.run([sys.executable, "-m", "pytest", "-q", "-x", "-p", "no:cacheprovider", "-rf", *args],
                       cwd=folder, env=env, capture_output=True, text=True)
    failed = re.findall(r"^FAILED (\S+)", r.stdout, re.M) or re.findall(r"^ERROR (\S+)", r.stdout, re.M)
    if r.returncode not in (0, 1) and not failed:
        failed = [f"pytest exit {r.returncode}: " + (r.stdout + r.stderr).strip().splitlines()[-1][:120]]
    return r.returncode == 0, (failed[0] if failed else ""), time.perf_counter() - t


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--list", action="store_true", help="list the mutants and exit")
    ap.add_argument("--only", nargs="+", metavar="NAME", help="run only these mutants")
    args = ap.parse_args(argv)
    if args.list:
        for m in MUTANTS:
            print(f"{m.name:28s} {m.path:28s} {m.why}")
        return 0
    chosen = [m for m in MUTANTS if not args.only or m.name in args.only]
    unknown = set(args.only or ()) - {m.name for m in MUTANTS}
    if unknown:
        sys.exit(f"mutants: no mutant named {', '.join(sorted(unknown))} (see --list)")

    base = scratch_copy()
    try:
        selections = []
        for m in chosen:
            for _tier, sel in m.runs:
                if sel not in selections:
                    selections.append(sel)
        for sel in selections:
            ok, failed, secs = run_tests(base, sel)
            print(f"baseline {' '.join(sel)}: {'ok' if ok else 'FAILS ' + failed} ({secs:.0f} s)", flush=True)
            if not ok:
                sys.exit("mutants: a selection fails without any mutant; fix the suite first")
    finally:
        shutil.rmtree(base, ignore_errors=True)

    rows = []
    for m in chosen:
        folder = scratch_copy()
        try:
            if not apply(m, folder):
                rows.append((m, "STALE", f"text not found exactly once in {m.path}", 0.0))
                continue
            status, killer, total = "SURVIVED", "", 0.0
            for _tier, sel in m.runs:
                ok, failed, secs = run_tests(folder, sel)
                total += secs
                if not ok:
                    status, killer = "KILLED", failed
                    break
            rows.append((m, status, killer, total))
            print(f"{m.name}: {status} {killer} ({total:.0f} s)", flush=True)
        finally:
            shutil.rmtree(folder, ignore_errors=True)

    width = max(len(m.name) for m, *_ in rows)
    print(f"\n{'mutant':{width}s}  {'result':8s}  {'seconds':>7s}  killed by")
    for m, status, killer, secs in rows:
        print(f"{m.name:{width}s}  {status:8s}  {secs:7.0f}  {killer}")
    killed = sum(1 for _m, s, *_ in rows if s == "KILLED")
    print(f"\n{killed} of {len(rows)} mutants killed")
    return 0 if killed == len(rows) else 1


if __name__ == "__main__":
    sys.exit(main())
