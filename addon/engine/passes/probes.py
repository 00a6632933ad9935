"""probes: the baked probe grids of the scene (SceneData.probe_grids) lit by the current sky, for
the lit passes (the talk's "Indirect Diffuse: Local probe"): each grid's PRT transfer applied to
the sky's radiance SH, plus its local-light SH, turned into the world frame for a grid that moved
(core.probe_grid.probe_sh), packed into one storage buffer `probe_buf`
(core.probe_grid.pack_probe_buffer; probe_lib.glsl reads it). Redone only when a bake, a grid's
placement, the sky or a sun changes, not every frame. Directional lamps (the rig's sun and moon)
add their bounced light through each grid's sun transfer (sun_coeffs). The sky the transfers take is the one they were
baked for (core.probe_fit.sky_sh with the mirrored horizon, addon.probe_draw.sky_sh_of_frame),
or a constant world's SH. Writes `probes`."""
import hashlib

import numpy as np

from ..frame_graph import Bindings, RenderPass
from ..resources import storage_buffer
from ....core import lights, probe_grid


def grids_key(grids):
    """A digest of what the probe buffer depends on in the grids (their bakes and placements)."""
    h = hashlib.sha1()
    for g in grids:
        for a in (g.matrix_world, g.transfer, g.local, g.column_heights, g.sun_transfer):
            h.update(b"-" if a is None else np.ascontiguousarray(a, np.float64).tobytes())
        h.update(repr((g.resolution, g.priority, tuple(g.fade))).encode())
    return h.hexdigest()


def sun_coeffs(scene, grid):
    """(9, 3) the directional lamps whose bounce comes through `grid`'s sun transfer
    (core.probe_grid.sun_sh): the rig's sun and moon always (a bake leaves them out of the local
    light), other sun lamps only for a grid without baked local light (theirs is in it)."""
    suns = [l for l in scene.lights if l.kind == lights.SUN and (l.rig_lamp or grid.local is None)]
    return probe_grid.sun_sh([-np.asarray(l.direction, float) for l in suns], [l.color for l in suns])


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
        suns = [sun_coeffs(scene, g) for g in grids]
        key = (grids_key(grids), np.asarray(sky, np.float64).tobytes(), np.asarray(suns, np.float64).tobytes())
        if key != self._key:
            data = probe_grid.pack_probe_buffer(grids, [probe_grid.probe_sh(g, sky, s) for g, s in zip(grids, suns)])
            self._buffer = storage_buffer(data)
            self._key = key
            self.uploads += 1
            self.grid_count = min(len(grids), probe_grid.MAX_ENGINE_GRIDS)
        frame.write("probes", Bindings(buffers={"probe_buf": self._buffer}))
