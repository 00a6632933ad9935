"""probes: the baked probe grids of the scene (SceneData.probe_grids) lit by the current sky, for
the lit passes (the talk's "Indirect Diffuse: Local probe"): each grid's PRT transfer applied to
the sky's radiance SH, plus its local-light SH, turned into the world frame for a grid that moved
(core.probe_grid.probe_sh), packed into one storage buffer `probe_buf`
(core.probe_grid.pack_probe_buffer; probe_lib.glsl reads it). Redone only when a bake, a grid's
placement or the sky changes, not every frame. The sky the transfers take is the one they were
baked for (core.probe_fit.sky_sh with the mirrored horizon, addon.probe_draw.sky_sh_of_frame),
or a constant world's SH. Writes `probes`."""
import hashlib

import numpy as np

from ..frame_graph import Bindings, RenderPass
from ..resources import storage_buffer
from ....core import probe_grid


def grids_key(grids):
    """A digest of what the probe buffer depends on in the grids (their bakes and placements)."""
    h = hashlib.sha1()
    for g in grids:
        for a in (g.matrix_world, g.transfer, g.local, g.column_heights):
            h.update(b"-" if a is None else np.ascontiguousarray(a, np.float64).tobytes())
        h.update(repr((g.resolution, g.priority, tuple(g.fade))).encode())
    return h.hexdigest()


def transfer_sky(scene):
    """(9, 3) the radiance SH the probes' transfers take this frame."""
    env = scene.environment
    if env is not None and env.sky_frame is not None:
        from ...probe_draw import sky_sh_of_frame
        return sky_sh_of_frame(env.sky_frame, env.luts)
    if scene.sky_sh is not None:
        return np.asarray(scene.sky_sh, np.float64)
    return np.zeros((9, 3))


class ProbesPass(RenderPass):
    name = "probes"
    reads = ("scene",)
    writes = ("probes",)

    def __init__(self):
        self._key = None
        self._buffer = None
        self.uploads = 0             # how many times the buffer was rebuilt (tests)
        self.grid_count = 0

    def run(self, frame):
        scene = frame.read("scene")
        grids = list(getattr(scene, "probe_grids", None) or [])
        sky = transfer_sky(scene) if grids else np.zeros((9, 3))
        key = (grids_key(grids), np.asarray(sky, np.float64).tobytes())
        if key != self._key:
            data = probe_grid.pack_probe_buffer(grids, [probe_grid.probe_sh(g, sky) for g in grids])
            self._buffer = storage_buffer(data)
            self._key = key
            self.uploads += 1
            self.grid_count = min(len(grids), probe_grid.MAX_ENGINE_GRIDS)
        frame.write("probes", Bindings(buffers={"probe_buf": self._buffer}))
