"""core.probe_cache under kill -9: a process rewriting a grid in a loop is killed at random moments
(KILLS times); after every kill the cache reads as one complete bake (the last one whose manifest
landed, never "corrupt", its arrays and its ``done`` from the same write), and the next write (the
next bake) leaves no orphan: only the manifest and the one EXR it names are in the folder."""
import json
import os
import random
import signal
import subprocess
import sys
import time

import numpy as np

from core import probe_cache

ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
KILLS = 40
N = 16

# the writer: bake k writes transfer = local = k everywhere, done = N for even k, N - 1 for odd k
WRITER = r"""
import sys
sys.path.insert(0, sys.argv[1])
import numpy as np
from core import probe_cache
folder, k, n = sys.argv[2], int(sys.argv[3]), int(sys.argv[4])
print("ready", flush=True)
while True:
    k += 1
    probe_cache.write_grid(folder, "g", np.full((n, 9, 9), float(k)), np.full((n, 9, 3), float(k)), n,
                           n if k % 2 == 0 else n - 1, "S", "G")
"""


def write(folder, k):
    probe_cache.write_grid(folder, "g", np.full((N, 9, 9), float(k)), np.full((N, 9, 3), float(k)), N,
                           N if k % 2 == 0 else N - 1, "S", "G")


def check_complete(folder, k_min):
    """The bake that reads back: complete and self-consistent; returns its k."""
    e = probe_cache.read_grid(folder, "g", N, "S", "G")
    assert e.status in ("ok", "partial"), (e.status, e.message)
    k = float(e.transfer[0, 0, 0])
    assert k == int(k) and k >= k_min
    k = int(k)
    assert np.all(e.transfer == k) and np.all(e.local == k)             # one write's image, whole
    assert e.done == (N if k % 2 == 0 else N - 1)                       # and that write's manifest
    assert e.status == ("ok" if k % 2 == 0 else "partial")
    return k


def files(folder):
    return sorted(os.listdir(folder))


def test_kill_9_between_the_cache_writes_leaves_a_complete_grid_and_no_orphans(tmp_path):
    folder = str(tmp_path)
    rng = random.Random(1234)
    k = 0
    write(folder, k)
    corrupt, orphans_after_next, in_window = 0, 0, 0
    t_end = time.monotonic() + 50.0
    kills = 0
    while kills < KILLS and time.monotonic() < t_end:
        proc = subprocess.Popen([sys.executable, "-c", WRITER, ROOT, folder, str(k), str(N)],
                                stdout=subprocess.PIPE, stderr=subprocess.PIPE)
        assert proc.stdout.readline().strip() == b"ready", proc.stderr.read().decode()
        time.sleep(rng.uniform(0.0, 0.06))
        os.kill(proc.pid, signal.SIGKILL)
        proc.wait()
        proc.stdout.close()
        proc.stderr.close()
        kills += 1
        before = files(folder)
        e = probe_cache.read_grid(folder, "g", N, "S", "G")
        corrupt += e.status == "corrupt"
        k = check_complete(folder, k)
        # the kill fell between the EXR and the manifest writes: an EXR the manifest does not name
        in_window += any(n.endswith(".exr") and n not in _named(folder) for n in before)
        # the next bake: nothing but the manifest and its EXR remain
        k += 1
        write(folder, k)
        assert check_complete(folder, k) == k
        left = files(folder)
        orphans_after_next += len(left) != 2
        assert left == sorted([probe_cache.MANIFEST, _named(folder)[0]]), left
    assert kills >= 30, f"only {kills} kills in the time allowed"
    assert corrupt == 0 and orphans_after_next == 0
    assert in_window >= 1, "no kill fell between the two writes: the test did not exercise the window"
    print(f"{kills} kills, {in_window} between the EXR and the manifest writes")


def _named(folder):
    with open(os.path.join(folder, probe_cache.MANIFEST), encoding="utf-8") as f:
        return [json.load(f)["grids"]["g"]["file"]]
