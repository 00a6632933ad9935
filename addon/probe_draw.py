"""Probe grids in the 3D viewport: one dot per probe, shaded with its baked SH under the current sky.

A POST_VIEW draw handler of the 3D View (added on register, removed on unregister). For each grid
object it draws the lattice as points: unbaked (or stale, or damaged) grids in flat grey, baked
ones with the irradiance each probe receives on an upward-facing surface under the scene's
current Firmament sky, times an 18 % grey albedo / pi, clamped to [0, 1] (already exposed: the
sky's SH is taken from the frame's sky constants, which carry the exposure). The sky SH is cached
per set of sky constants, the per-grid colours per (grid, bake, sky), so redraws only draw.
"""
import bpy
import gpu
import numpy as np
from gpu_extras.batch import batch_for_shader

from ..core import probe_fit, probe_grid, sh, sky
from . import probes

UNBAKED_RGBA = (0.55, 0.55, 0.55, 1.0)
POINT_SIZE = 7.0
ALBEDO = 0.18

_handle = None
_sky_memo = {}         # key of the sky constants -> radiance SH (9, 3)


def current_sky_sh(scene):
    """The probes' sky SH (9, 3) for the scene's current Firmament sky; None without the sky rig."""
    from . import evaluation
    try:
        ev = evaluation.current(scene)
        luts, _ap = evaluation.sky_luts()
    except Exception:        # no Firmament state on this scene, or broken tables: draw unlit
        return None
    if ev.lighting is None:
        return None
    return sky_sh_of_frame(ev.lighting.frame, luts)


def sky_sh_of_frame(frame, luts):
    """The sky SH (9, 3) of a core.sky.SkyFrame (memoised: the frame changes slowly)."""
    key = (tuple(np.round(frame.sun_dir, 5)), round(frame.sun_u, 6), round(frame.slice_mix, 6),
           round(frame.overcast_amount, 5), round(float(frame.exposure), 9), round(float(frame.star_scale), 12))
    hit = _sky_memo.get(key)
    if hit is None:
        if len(_sky_memo) > 32:
            _sky_memo.clear()
        hit = _sky_memo[key] = probe_fit.sky_sh(lambda d: sky.sky_radiance(d, frame, luts, camera=False), 24)
    return hit


def grid_draw_data(obj, scene, sky_coeffs):
    """(positions (P, 3) float32, colours (P, 4) float32, baked: bool) of a grid object."""
    pos = probes.probe_world_positions(obj).astype(np.float32)
    grid, _msg = probes.load_grid(obj, scene)
    if grid is None or sky_coeffs is None:
        return pos, np.tile(np.array(UNBAKED_RGBA, np.float32), (len(pos), 1)), False
    c = probe_grid.probe_sh(grid, sky_coeffs).reshape(-1, 9, 3)
    up = sh.sh9_basis(np.array([0.0, 0.0, 1.0])) * sh.sh9_cosine_lobe()
    e = np.einsum("pkc,k->pc", c, up)
    rgb = np.clip(e * (ALBEDO / np.pi), 0.0, 1.0)
    col = np.concatenate([rgb, np.ones((len(rgb), 1))], 1).astype(np.float32)
    return pos, col, True


def draw_grids(scene):
    """Draw every grid of `scene` into the bound framebuffer with the current view matrices."""
    grids = [o for o in scene.objects if o.type == 'EMPTY' and o.firmament_probe.is_grid and o.visible_get()]
    if not grids:
        return 0
    sky_coeffs = current_sky_sh(scene)
    shader = gpu.shader.from_builtin('POINT_FLAT_COLOR')
    gpu.state.point_size_set(POINT_SIZE)
    gpu.state.depth_test_set('LESS_EQUAL')
    drawn = 0
    for obj in grids:
        pos, col, _baked = grid_draw_data(obj, scene, sky_coeffs)
        batch = batch_for_shader(shader, 'POINTS', {"pos": pos, "color": col})
        batch.draw(shader)
        drawn += len(pos)
    gpu.state.depth_test_set('NONE')
    gpu.state.point_size_set(1.0)
    return drawn


def _draw_callback():
    ctx = bpy.context
    if ctx.scene is not None:
        try:
            draw_grids(ctx.scene)
        except Exception as exc:   # never break the viewport; the panel shows the grid's state
            print(f"Firmament: probe grid drawing failed: {exc}")


def register():
    global _handle
    if _handle is None and not bpy.app.background:
        _handle = bpy.types.SpaceView3D.draw_handler_add(_draw_callback, (), 'WINDOW', 'POST_VIEW')


def unregister():
    global _handle
    if _handle is not None:
        bpy.types.SpaceView3D.draw_handler_remove(_handle, 'WINDOW')
        _handle = None
    _sky_memo.clear()
