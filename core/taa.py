"""Temporal antialiasing: jitter, YCoCg neighbourhood clipping, history reprojection, accumulation.

"Rendering Techniques of Final Fantasy XV" (SIGGRAPH 2016) lists "Temporal Antialiasing" among the
engine's basic features. These are the numpy twins of the GLSL the viewport's TAA resolve will use,
after Karis 2014 ("High Quality Temporal Supersampling", SIGGRAPH course) and Pedersen 2016
("Temporal Reprojection Anti-Aliasing in INSIDE", GDC; Playdead's open-source TAA):

* Jitter. Frame k (k = 1, 2, ...) offsets the projection by the Halton(2, 3) point
  (halton(k, 2) - 1/2, halton(k, 3) - 1/2) pixels, in [-1/2, 1/2)^2. With clip-space translation
  T = [[1, 0, 0, tx], [0, 1, 0, ty], [0, 0, 1, 0], [0, 0, 0, 1]], tx = 2 jx / width,
  ty = 2 jy / height, the jittered projection P' = T P gives x_clip' = x_clip + tx w_clip, so
  x_ndc' = x_ndc + tx for every point: the image moves by exactly (jx, jy) pixels, to the right
  and up for positive offsets (window origin bottom-left). Row 0 of P gains tx times row 3: for a
  perspective (row 3 = (0, 0, -1, 0)) that is P[0, 2] -= tx, for an orthographic one
  (row 3 = (0, 0, 0, 1)) P[0, 3] += tx; likewise row 1 with ty.
* Colour space. The neighbourhood box is built in YCoCg (Y = R/4 + G/2 + B/4, Co = R/2 - B/2,
  Cg = -R/4 + G/2 - B/4; inverse R = Y + Co - Cg, G = Y + Cg, B = Y - Co - Cg), where it hugs the
  colours of an edge better than in RGB.
* Clipping. The history colour is clipped towards the centre of the current frame's 3x3
  neighbourhood box [lo, hi]: a colour inside is kept, one outside is moved along the line to the
  box centre onto the box surface (Playdead's clip_aabb), which keeps its hue better than a
  per-channel clamp. The resolve is lerp(clipped_history, current, alpha).
* Reprojection (camera motion): a pixel's uv and depth give its world point through the current
  inverse view-projection, whose previous-frame projection gives the previous uv. uv in [0, 1]
  with (0, 0) at the bottom-left (uv = (ndc_xy + 1) / 2), depth in NDC [-1, 1] (a depth-buffer
  value z in [0, 1] is 2 z - 1). Use matrices WITHOUT jitter on both sides (the jitter is a
  sub-pixel offset of the samples, not motion).
* Accumulation. While nothing moves the viewport accumulates an exact average of its jittered
  frames: frame n (n = 0, 1, ... already accumulated) is blended in with alpha = 1 / (n + 1), so
  after N frames the history is the mean of all N (converges to the supersampled image), and no
  clipping is applied (the history is right). When the camera (or anything) moves, the history is
  reprojected and clipped against the neighbourhood and alpha is clamped to at least alpha_min
  (0.1: roughly a 10-frame exponential history) so stale colours fade fast.

Arrays of colours are (..., 3), vectorised and float64. Pure numpy.
"""
import numpy as np

__all__ = [
    "ALPHA_MIN", "halton", "jitter_sequence", "jitter_ndc", "jittered_projection",
    "rgb_to_ycocg", "ycocg_to_rgb", "clip_to_aabb", "resolve", "reproject", "accumulation_alpha",
]

ALPHA_MIN = 0.1

_RGB_TO_YCOCG = np.array([[0.25, 0.5, 0.25],
                          [0.5, 0.0, -0.5],
                          [-0.25, 0.5, -0.25]])
_YCOCG_TO_RGB = np.array([[1.0, 1.0, -1.0],
                          [1.0, 0.0, 1.0],
                          [1.0, -1.0, -1.0]])


def halton(index, base):
    """Radical inverse of ``index`` (>= 0 integer, vectorised) in ``base`` (>= 2): the Halton
    sequence, halton(1, 2) = 1/2, halton(2, 2) = 1/4, halton(3, 2) = 3/4, halton(1, 3) = 1/3, ...
    A scalar gives a float, an array a float64 array."""
    base = int(base)
    if base < 2:
        raise ValueError(f"base must be >= 2, got {base}")
    i = np.asarray(index)
    if not np.issubdtype(i.dtype, np.integer) or np.any(i < 0):
        raise ValueError("index must be a non-negative integer")
    i = i.astype(np.int64)
    out = np.zeros(i.shape, dtype=np.float64)
    f = 1.0
    while np.any(i > 0):
        f /= base
        out += f * (i % base)
        i //= base
    return float(out) if out.ndim == 0 else out


def jitter_sequence(n, width=None, height=None, ndc=False):
    """The first n jitter offsets, frames k = 1..n: (n, 2) = (halton(k, 2), halton(k, 3)) - 1/2 in
    PIXELS, in [-1/2, 1/2). With ndc=True (width and height needed) the same offsets as NDC
    shifts (2 jx / width, 2 jy / height) (:func:`jitter_ndc`)."""
    k = np.arange(1, int(n) + 1)
    j = np.stack([halton(k, 2), halton(k, 3)], axis=-1) - 0.5
    if ndc:
        if width is None or height is None:
            raise ValueError("ndc=True needs width and height")
        return jitter_ndc(j, width, height)
    return j


def jitter_ndc(jitter_px, width, height):
    """Pixel offsets (..., 2) as NDC shifts (2 jx / width, 2 jy / height)."""
    j = np.asarray(jitter_px, dtype=np.float64)
    return j * np.array([2.0 / float(width), 2.0 / float(height)])


def jittered_projection(proj, jitter_px, width, height):
    """P' = T @ proj with T the clip-space translation by (2 jx / width, 2 jy / height) times w (module
    docstring): moves every projected point by exactly jitter_px = (jx, jy) pixels, for perspective
    (shifted or not) and orthographic projections alike. Returns a new 4x4 float64 array."""
    p = np.asarray(proj, dtype=np.float64)
    tx, ty = jitter_ndc(np.asarray(jitter_px, dtype=np.float64).reshape(2), width, height)
    t = np.eye(4)
    t[0, 3], t[1, 3] = tx, ty
    return t @ p


def _colours(a):
    a = np.asarray(a, dtype=np.float64)
    if a.shape[-1:] != (3,):
        raise ValueError(f"colours need a last axis of 3, got shape {a.shape}")
    return a


def rgb_to_ycocg(rgb):
    """(..., 3) RGB -> (..., 3) (Y, Co, Cg) (module docstring)."""
    return _colours(rgb) @ _RGB_TO_YCOCG.T


def ycocg_to_rgb(ycocg):
    """(..., 3) (Y, Co, Cg) -> (..., 3) RGB, the exact inverse of :func:`rgb_to_ycocg`."""
    return _colours(ycocg) @ _YCOCG_TO_RGB.T


def clip_to_aabb(history, lo, hi):
    """Clip ``history`` (..., 3) towards the centre of the box [lo, hi] (..., 3), broadcast: inside
    (or on) the box it is returned unchanged, outside it becomes centre + v / max_k(|v_k| / e_k)
    with v = history - centre and e = (hi - lo) / 2 the half extent: the point where the segment
    from the centre to the history leaves the box. A flat box axis (e_k = 0) with v_k != 0 gives the
    centre. Any space works; the TAA uses YCoCg."""
    h, lo, hi = _colours(history), _colours(lo), _colours(hi)
    c = 0.5 * (lo + hi)
    e = 0.5 * (hi - lo)
    v = h - c
    av = np.abs(v)
    with np.errstate(divide="ignore", invalid="ignore"):
        ratio = np.where(e > 0.0, av / e, np.where(av > 0.0, np.inf, 0.0))
    m = ratio.max(axis=-1, keepdims=True)
    with np.errstate(divide="ignore", invalid="ignore"):
        clipped = c + v / m
    return np.where(m > 1.0, clipped, h)


def resolve(current, history, neighbourhood_min, neighbourhood_max, alpha):
    """lerp(clip_to_aabb(history, min, max), current, alpha) = clipped + alpha (current - clipped).
    Colours (..., 3) in the space of the box (YCoCg); alpha a scalar or per pixel (...)."""
    cur = _colours(current)
    clipped = clip_to_aabb(history, neighbourhood_min, neighbourhood_max)
    a = np.asarray(alpha, dtype=np.float64)
    if a.ndim > 0:
        a = a[..., None]
    return clipped + a * (cur - clipped)


def reproject(uv, depth_ndc, inv_view_proj_current, view_proj_previous):
    """Previous-frame uv (..., 2) of the pixels at ``uv`` (..., 2) with NDC depth ``depth_ndc`` (...)
    in the current frame, for camera motion (static geometry): the world point
    inv_view_proj_current @ (2 uv - 1, depth, 1) (divided by w), projected by
    view_proj_previous, (ndc_xy + 1) / 2. Points behind the previous camera give meaningless uv."""
    uv = np.asarray(uv, dtype=np.float64)
    if uv.shape[-1:] != (2,):
        raise ValueError(f"uv needs a last axis of 2, got shape {uv.shape}")
    z = np.broadcast_to(np.asarray(depth_ndc, dtype=np.float64), uv.shape[:-1])
    ndc = np.concatenate([2.0 * uv - 1.0, z[..., None], np.ones(uv.shape[:-1] + (1,))], axis=-1)
    world = ndc @ np.asarray(inv_view_proj_current, dtype=np.float64).T
    world = world / world[..., 3:]
    clip = world @ np.asarray(view_proj_previous, dtype=np.float64).T
    return 0.5 * clip[..., :2] / clip[..., 3:] + 0.5


def accumulation_alpha(n_accumulated, alpha_min=ALPHA_MIN, moving=False):
    """Blend weight of the current frame: 1 / (n + 1) with n frames already accumulated (n = 0: the
    current frame replaces the history), the exact running average while nothing moves; with
    ``moving`` it never drops below alpha_min (module docstring). Vectorised over n (and moving)."""
    n = np.asarray(n_accumulated, dtype=np.float64)
    if np.any(n < 0.0):
        raise ValueError("n_accumulated must be >= 0")
    a = 1.0 / (n + 1.0)
    a = np.where(np.asarray(moving, dtype=bool), np.maximum(a, float(alpha_min)), a)
    return float(a) if a.ndim == 0 else a
