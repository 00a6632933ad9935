"""Volumetric fog, the numpy model (issue 15, the talk's "Volumetrics (fog, light shafts)": a
view-aligned 3D grid in the manner of Wronski 2014, 160x90x64 at 1080p, about 100 m deep).

This is the reference the engine's froxel passes will be the GLSL twin of:

- `FroxelGrid`: the view-aligned grid. Slice k of S covers view depths [d_k, d_{k+1}] with
  d_k = mix(linear, exponential, distribution) of k / S between `near` and `far` for k >= 1 and
  d_0 = 0 (the first slice reaches back to the eye, so the fog starts at the camera); the
  exponential distribution (Wronski's) gives the near slices the detail and the far ones the
  depth; depth <-> slice both ways (`slice_of_depth`, `depth_of_slice`), exact inverses.
- `height_fog_extinction`: exponential height fog, sigma_t(z) = density exp(-falloff (z - base))
  above the base height and `density` below it, finite and >= 0 for any input.
- `noise_factor`: the fog's 3D noise, blown by the ground wind: the extinction times
  max(0, 1 + amount NOISE_CONTRAST (N(uvw) - 1/2)), N the Perlin fBm channel of the clouds' tileable
  noise texture (core.cloud_noise, mean 0.50, sd 0.15) at uvw = (p - W) / size, W = (east, north, 0)
  the ground wind's offset of the frame (core.wind: the integral of WIND_SPEED/DIRECTION over the
  animation's seconds), so the pattern drifts with the wind and is a pure function of the frame;
  amount 0 (the default: older files) is no noise. `fog_extinction` = height fog x noise.
- `height_fog_optical_depth`: the exact optical depth of that fog along a segment (the light's
  path from a local lamp to a froxel: the lamp's light arrives dimmed by it).
- `integrate`: the front-to-back integration along each froxel column with the energy-conserving
  step of Hillaire (2015, "Physically based and unified volumetric rendering in Frostbite"): a slice
  of constant extinction sigma_t and in-scattered radiance L_s (per unit length, sigma_s times the
  light and the phase) over a length l adds T_acc L_s (1 - exp(-sigma_t l)) / sigma_t (L_s l where
  sigma_t l -> 0) and multiplies T_acc by exp(-sigma_t l). For a homogeneous medium this is the
  closed form at every slice boundary.
- `apply`: a surface or the sky behind the fog at view depth d: colour T(d) + S(d), both linearly
  interpolated in the slice's depth between its boundaries (as a 3D texture lookup does).
- `closed_form`: homogeneous fog under a sun, the acceptance's oracle: in-scatter
  E p (sigma_s / sigma_t)(1 - exp(-sigma_t d)), transmittance exp(-sigma_t d).

`FogParams` reads the weather's VOLLIGHT_FOG_* rows. The GLSL twin is shaders_glsl/fog_lib.glsl;
the engine's passes are addon/engine/passes/fog.py; the far fog is core/far_fog.py.

Temporal (Wronski 2014): each frame jitters the froxels (`froxel_jitter`); while the camera moves
each froxel blends over its history reprojected from the previous frame (`history_alpha`); on a still
camera the TAA's running average of the jittered frames converges.

Fog volumes (the user's boxes, addon/fog_volumes.py): `FogVolume` is a box, the object's [-1, 1]^3
under its world matrix, of extinction `density` (1/m), scattering colour `colour` (the albedo per
channel, as Cycles' Principled Volume's Color with a black Absorption Color: sigma_s = colour
density, sigma_t = density) and Henyey-Greenstein `anisotropy`, its density fading linearly to 0 over
the last `fade` of the half extent on every axis (1 - max |local|) / fade. `pack_volumes` sanitises a
list into the (N, 5, 4) float32 rows the GLSL twin reads (world -> local rows, colour + density,
fade + anisotropy); a box with a zero or non-finite scale, or no density, is left out.
`volume_media` is the sum of the boxes at world points (sigma_t, sigma_s RGB and the sigma_s-weighted
anisotropy), `volume_optical_depth` the boxes' optical depth along rays (the light's way through a
box to a froxel: the exact chord, the fade by an 8-point midpoint rule along it).
"""
import dataclasses

import numpy as np

__all__ = ("FogParams", "FroxelGrid", "height_fog_extinction", "height_fog_optical_depth", "noise_factor",
           "fog_extinction", "NOISE_CHANNEL", "NOISE_CONTRAST", "phase_hg", "integrate", "apply", "closed_form",
           "FOG_ALBEDO", "froxel_jitter", "history_alpha", "HISTORY_MOVING_ALPHA", "FogVolume", "pack_volumes", "volume_media", "volume_optical_depth", "MAX_VOLUMES")

MIN_EXTINCTION = 1e-7      # below it a slice's step is its small-optical-depth limit
FOG_ALBEDO = 0.95          # scattering / extinction of the near fog (water droplets absorb little)
NOISE_CHANNEL = 2          # the clouds' noise texture's Perlin fBm channel (mean 0.498, sd 0.147)
NOISE_CONTRAST = 3.0       # amount 1: the factor spans 0 .. 2 over +-2.2 sd of the noise
MAX_VOLUMES = 64           # fog volumes the engine draws (every froxel loops over them)
MAX_VOLUME_DENSITY = 1e3   # 1/m: a box of 1 mm optical depth 1; beyond it nothing changes visibly
VOLUME_SHADOW_STEPS = 8    # midpoint-rule points of a box's faded density along a light's way through it
HISTORY_MOVING_ALPHA = 0.25      # moving camera: this frame's weight over the reprojected history


def _finite(x, default, lo, hi):
    try:
        x = float(x)
    except (TypeError, ValueError):
        return default
    return min(max(x, lo), hi) if np.isfinite(x) else default


@dataclasses.dataclass(frozen=True)
class FogParams:
    """The near fog of a frame, from the weather's VOLLIGHT_FOG_* rows (core.weather_params):
    extinction `density` (1/m) at and below `base_height`, thinning by exp(-falloff h) above it,
    Henyey-Greenstein `anisotropy`, scattering albedo FOG_ALBEDO."""
    density: float = 0.0
    falloff: float = 0.05
    base_height: float = 0.0
    anisotropy: float = 0.6
    albedo: float = FOG_ALBEDO
    noise_amount: float = 0.0     # 0 .. 1 (noise_factor)
    noise_size: float = 30.0      # metres of one tile of the noise
    wind: tuple = (0.0, 0.0)      # the ground wind's offset (east, north) metres of the frame

    @classmethod
    def from_weather(cls, params, wind_offset=None):
        """From a weather's evaluated values (missing, NaN or out-of-range values sanitised) and the
        frame's ground wind offset (east, north) in metres (core.wind; None: still air)."""
        get = (params or {}).get
        w = tuple(wind_offset) if wind_offset is not None else (0.0, 0.0)
        return cls(density=_finite(get("VOLLIGHT_FOG_DENSITY", 0.0), 0.0, 0.0, 1.0),
                   falloff=_finite(get("VOLLIGHT_FOG_HEIGHT_FALLOFF", 0.05), 0.05, 0.0, 1.0),
                   base_height=_finite(get("VOLLIGHT_FOG_BASE_HEIGHT", 0.0), 0.0, -1e4, 1e5),
                   anisotropy=_finite(get("VOLLIGHT_FOG_ANISOTROPY", 0.6), 0.6, -0.9, 0.9),
                   noise_amount=_finite(get("VOLLIGHT_FOG_NOISE", 0.0), 0.0, 0.0, 1.0),
                   noise_size=_finite(get("VOLLIGHT_FOG_NOISE_SIZE", 30.0), 30.0, 0.1, 1e5),
                   wind=(_finite(w[0], 0.0, -1e12, 1e12), _finite(w[1], 0.0, -1e12, 1e12)))

    def noise_uniform(self):
        """(amount, 1 / size, u offset, v offset): the GLSL twin's push constant; the wind's offset in
        tiles reduced mod 1 here in float64, so the shader's float32 stays small however far it blew."""
        inv = 1.0 / self.noise_size
        return (self.noise_amount, inv, (-self.wind[0] * inv) % 1.0, (-self.wind[1] * inv) % 1.0)

    @property
    def on(self):
        return self.density > 0.0


@dataclasses.dataclass(frozen=True)
class FroxelGrid:
    width: int = 160
    height: int = 90
    slices: int = 64
    near: float = 0.5          # metres: where the exponential distribution starts (slice 1's front)
    far: float = 100.0         # metres: the froxel range (the far fog takes over beyond)
    distribution: float = 1.0  # 0: linear slices, 1: exponential (Wronski 2014)

    def __post_init__(self):
        if not (self.width >= 1 and self.height >= 1 and self.slices >= 1):
            raise ValueError(f"froxel grid {self.width}x{self.height}x{self.slices}: every size must be >= 1")
        if not (np.isfinite(self.near) and np.isfinite(self.far) and 0.0 < self.near < self.far):
            raise ValueError(f"froxel grid depth range {self.near}..{self.far} m: need 0 < near < far")
        if not 0.0 <= self.distribution <= 1.0:
            raise ValueError(f"froxel slice distribution {self.distribution}: expected 0 (linear) .. 1 (exponential)")

    @classmethod
    def for_resolution(cls, width, height, slices=64, near=0.5, far=100.0, distribution=1.0, froxel_px=12):
        """The talk's 160x90 at 1920x1080 (a froxel every 12 pixels), scaled to `width` x `height`;
        froxel_px another froxel size."""
        px = max(float(froxel_px), 1.0)
        return cls(max(1, int(np.ceil(width / px))), max(1, int(np.ceil(height / px))), int(slices),
                   float(near), float(far), float(distribution))

    def _blend(self, t):
        lin = self.near + (self.far - self.near) * t
        exp = self.near * (self.far / self.near) ** t
        return (1.0 - self.distribution) * lin + self.distribution * exp

    def depth_of_slice(self, s):
        """View depth (m) at the continuous slice coordinate s in [0, slices] (s = k: boundary k;
        linear from the eye inside the first slice)."""
        s = np.clip(np.asarray(s, np.float64), 0.0, self.slices)
        first = self._blend(1.0 / self.slices)
        return np.where(s < 1.0, s * first, self._blend(np.maximum(s, 1.0) / self.slices))

    def boundaries(self):
        """(slices + 1,) the slice boundaries' view depths, 0 .. far."""
        return self.depth_of_slice(np.arange(self.slices + 1))

    def slice_of_depth(self, depth):
        """The continuous slice coordinate of view depth (clamped to [0, far]): the inverse of
        depth_of_slice (closed form for the pure distributions, Newton steps for a mix)."""
        depth = np.clip(np.asarray(depth, np.float64), 0.0, self.far)
        first = self._blend(1.0 / self.slices)
        d = np.maximum(depth, first)
        t_lin = (d - self.near) / (self.far - self.near)
        t_exp = np.log(d / self.near) / np.log(self.far / self.near)
        if self.distribution == 0.0:
            t = t_lin
        elif self.distribution == 1.0:
            t = t_exp
        else:
            t = (1.0 - self.distribution) * t_lin + self.distribution * t_exp
            span = np.log(self.far / self.near)
            for _ in range(30):           # d(t) is increasing and convex: Newton converges from any start
                f = self._blend(t) - d
                df = (1.0 - self.distribution) * (self.far - self.near) + \
                    self.distribution * self.near * span * (self.far / self.near) ** t
                t = np.clip(t - f / df, 0.0, 1.0)
        return np.where(depth < first, depth / first, t * self.slices)


def froxel_jitter(n):
    """The froxels' offset of frame n >= 0 (x, y, slice) in froxels, in [-1/2, 1/2)^3: Halton points
    in bases 3, 5, 2 (the TAA's screen jitter uses 2, 3), frame 0 none. In x, y the whole grid moves
    (the froxels are sampled there and the lookup moves with them: each frame a point-sampled grid,
    so the frames' average is the fog filtered by one froxel's tent); in the slice only the sample
    point moves (the average is the slice's mean medium: its exact integral)."""
    from .taa import halton
    n = int(n)
    if n <= 0:
        return (0.0, 0.0, 0.0)
    return (halton(n, 3) - 0.5, halton(n, 5) - 0.5, halton(n, 2) - 0.5)


def history_alpha(moving, valid=True):
    """This frame's weight over the froxels' reprojected history: HISTORY_MOVING_ALPHA while the
    camera moves over a valid history, else 1 (none: on a still camera the TAA's exact running
    average of the jittered frames converges, and a froxel history would blur the grid's point
    samples into box means; measured on the 12-pixel shafts, 25.4 dB against 26.9)."""
    return HISTORY_MOVING_ALPHA if (valid and moving) else 1.0


def height_fog_extinction(z, density, falloff, base_height=0.0):
    """sigma_t (1/m) of exponential height fog at heights z: `density` at and below `base_height`,
    density exp(-falloff (z - base)) above; bad inputs (negative, NaN) read as no fog."""
    z = np.asarray(z, np.float64)
    density = float(density) if np.isfinite(density) and density > 0.0 else 0.0
    falloff = float(falloff) if np.isfinite(falloff) and falloff > 0.0 else 0.0
    base = float(base_height) if np.isfinite(base_height) else 0.0
    above = np.maximum(np.where(np.isfinite(z), z, base) - base, 0.0)
    return density * np.exp(-falloff * above)


def height_fog_optical_depth(p0, p1, density, falloff, base_height=0.0):
    """Optical depth of `height_fog_extinction`'s fog along the segments p0 -> p1 (..., 3), exact:
    length x the mean extinction over the segment's height interval [lo, hi] (relative to the base),
        mean = density (b + e^(-f u) (v - u) g(f (v - u))) / (hi - lo),   g(x) = (1 - e^-x) / x,
    b the part of [lo, hi] below the base, [u, v] the part above; g's form keeps it exact and
    stable for level segments (hi - lo -> 0 reads the extinction at the segment's height)."""
    p0 = np.asarray(p0, np.float64)
    p1 = np.asarray(p1, np.float64)
    density = float(density) if np.isfinite(density) and density > 0.0 else 0.0
    falloff = float(falloff) if np.isfinite(falloff) and falloff > 0.0 else 0.0
    base = float(base_height) if np.isfinite(base_height) else 0.0
    length = np.linalg.norm(p1 - p0, axis=-1)
    a, b = p0[..., 2] - base, p1[..., 2] - base
    lo, hi = np.minimum(a, b), np.maximum(a, b)
    below = np.minimum(hi, 0.0) - np.minimum(lo, 0.0)
    u, v = np.maximum(lo, 0.0), np.maximum(hi, 0.0)
    x = falloff * (v - u)
    g = np.where(x < 1e-4, 1.0 - 0.5 * x, -np.expm1(-x) / np.where(x < 1e-4, 1.0, x))
    span = below + (v - u)
    level = span < 1e-6
    mean = np.where(level, np.exp(-falloff * u),
                    (below + np.exp(-falloff * u) * (v - u) * g) / np.where(level, 1.0, span))
    return density * mean * length


def noise_factor(points, params, noise):
    """The fog's noise factor at world points (..., 3) (module docstring); noise the clouds' texture
    (core.cloud_noise.load_cloud_noise), None or amount 0: 1 everywhere."""
    p = np.asarray(points, np.float64)
    if noise is None or params.noise_amount <= 0.0:
        return np.ones(p.shape[:-1])
    from .clouds import sample_noise
    amount, inv, du, dv = params.noise_uniform()
    uvw = p * inv + np.array([du, dv, 0.0])
    n = sample_noise(np.asarray(noise)[..., NOISE_CHANNEL:NOISE_CHANNEL + 1], uvw)[..., 0]
    return np.maximum(1.0 + amount * NOISE_CONTRAST * (n - 0.5), 0.0)


def fog_extinction(points, params, noise=None):
    """sigma_t (1/m) of the near fog at world points (..., 3): the height fog times the noise."""
    p = np.asarray(points, np.float64)
    return (height_fog_extinction(p[..., 2], params.density, params.falloff, params.base_height)
            * noise_factor(p, params, noise))


def phase_hg(cos_theta, g):
    """Henyey-Greenstein phase function (1/sr) for the cosine between the light's travel and the
    view's reversed direction (1: the light comes from behind the fog towards the eye)."""
    g = float(np.clip(g, -0.99, 0.99))
    c = np.asarray(cos_theta, np.float64)
    return (1.0 - g * g) / (4.0 * np.pi * (1.0 + g * g - 2.0 * g * c) ** 1.5)


def integrate(sigma_t, in_scatter, lengths):
    """Front-to-back integration along froxel columns: sigma_t (..., S) extinction per slice,
    in_scatter (..., S, 3) radiance scattered towards the eye per unit length in the slice
    (sigma_s times the light times the phase), lengths (S,) or (..., S) metres. Returns
    (scatter (..., S + 1, 3), transmittance (..., S + 1)): what lies between the eye (the near
    plane) and each slice boundary, boundary 0 first (0 and 1)."""
    st = np.maximum(np.where(np.isfinite(sigma_t), sigma_t, 0.0), 0.0).astype(np.float64)
    ls = np.where(np.isfinite(in_scatter), in_scatter, 0.0).astype(np.float64)
    ln = np.broadcast_to(np.asarray(lengths, np.float64), st.shape)
    tau = st * ln
    t_step = np.exp(-tau)
    # the slice's own in-scatter seen from its front face: L_s (1 - e^-tau) / sigma_t
    thin = st < MIN_EXTINCTION
    own = np.where(thin, ln * (1.0 - 0.5 * tau), -np.expm1(-tau) / np.where(thin, 1.0, st))
    t_acc = np.concatenate([np.ones(st.shape[:-1] + (1,)), np.cumprod(t_step, -1)], -1)
    added = t_acc[..., :-1, None] * own[..., None] * ls
    scatter = np.concatenate([np.zeros(st.shape[:-1] + (1, 3)), np.cumsum(added, -2)], -2)
    return scatter, t_acc


def apply(colour, depth, grid, scatter, transmittance):
    """colour (..., 3) seen through the fog to view depth `depth` (...,) along one froxel column's
    integration (scatter (S + 1, 3), transmittance (S + 1,)): colour T + S, T and S linear in the
    slice coordinate between boundaries; the last boundary's beyond `far`."""
    s = grid.slice_of_depth(depth)
    k = np.clip(np.floor(s).astype(int), 0, grid.slices - 1)
    f = (s - k)[..., None]
    sc = scatter[k] * (1.0 - f) + scatter[k + 1] * f
    tr = transmittance[k] * (1.0 - f[..., 0]) + transmittance[k + 1] * f[..., 0]
    return np.asarray(colour, np.float64) * tr[..., None] + sc


def closed_form(irradiance, phase, sigma_s, sigma_t, distance):
    """Homogeneous fog under a sun (no shadow), from the eye to `distance`: (in-scatter (..., 3),
    transmittance (...)): E p (sigma_s / sigma_t)(1 - exp(-sigma_t d)) and exp(-sigma_t d)."""
    d = np.asarray(distance, np.float64)
    t = np.exp(-sigma_t * d)
    e = np.asarray(irradiance, np.float64)
    return e * phase * (sigma_s / sigma_t) * (1.0 - t)[..., None], t


@dataclasses.dataclass(frozen=True)
class FogVolume:
    """A fog box (module docstring): matrix_world (4, 4) maps its [-1, 1]^3 into the world."""
    matrix_world: tuple
    density: float = 0.1
    colour: tuple = (1.0, 1.0, 1.0)
    fade: float = 0.2
    anisotropy: float = 0.0


def _is_posinf(x):
    try:
        return float(x) == np.inf
    except (TypeError, ValueError):
        return False


def pack_volumes(volumes):
    """(N, 5, 4) float32 rows of the usable `volumes` (FogVolume), at most MAX_VOLUMES, and the
    number left out for their scale (zero, non-finite: no box). Row 0..2: the world -> local matrix's
    rows; 3: colour rgb, density; 4: fade, anisotropy, 0, 0. Densities are clamped to
    [0, MAX_VOLUME_DENSITY], colours to [0, 1], fade to [0, 1], anisotropy to [-0.9, 0.9]."""
    rows, degenerate = [], 0
    for v in volumes:
        m = np.asarray(v.matrix_world, np.float64).reshape(4, 4)
        density = MAX_VOLUME_DENSITY if _is_posinf(v.density) else _finite(v.density, 0.0, 0.0, MAX_VOLUME_DENSITY)
        if density <= 0.0:
            continue
        det = np.linalg.det(m[:3, :3]) if np.all(np.isfinite(m)) else 0.0
        scale = np.abs(m[:3, :3]).max() if np.all(np.isfinite(m)) else 0.0
        if not np.isfinite(det) or abs(det) <= 1e-9 * max(scale, 1e-30) ** 3 or scale <= 1e-12:
            degenerate += 1
            continue
        inv = np.linalg.inv(m)
        colour = [_finite(c, 1.0, 0.0, 1.0) for c in tuple(v.colour)[:3]]
        rows.append(np.array([inv[0], inv[1], inv[2], colour + [density],
                              [_finite(v.fade, 0.0, 0.0, 1.0), _finite(v.anisotropy, 0.0, -0.9, 0.9), 0.0, 0.0]]))
    packed = np.array(rows[:MAX_VOLUMES], np.float32).reshape(-1, 5, 4)
    return packed, degenerate


def _local(packed, p):
    """(..., N, 3) the points p (..., 3) in every box's local frame."""
    m = np.asarray(packed, np.float64)[:, :3, :]
    return np.einsum("nij,...j->...ni", m[:, :, :3], p) + m[:, :, 3]


def volume_media(points, packed):
    """At world points (..., 3), summed over the packed boxes: (sigma_t (...), sigma_s (..., 3),
    anisotropy (...): the boxes' own, weighted by their mean sigma_s)."""
    p = np.asarray(points, np.float64)
    packed = np.asarray(packed, np.float64).reshape(-1, 5, 4)
    if not len(packed):
        return np.zeros(p.shape[:-1]), np.zeros(p.shape[:-1] + (3,)), np.zeros(p.shape[:-1])
    q = np.abs(_local(packed, p)).max(-1)                     # (..., N)
    fade = packed[:, 4, 0]
    f = np.where(q < 1.0, np.clip((1.0 - q) / np.maximum(fade, 1e-6), 0.0, 1.0), 0.0)
    sigma = f * packed[:, 3, 3]                               # (..., N)
    sigma_s = np.einsum("...n,nc->...c", sigma, packed[:, 3, :3])
    weight = sigma * packed[:, 3, :3].mean(-1)
    total = weight.sum(-1)
    g = np.where(total > 0.0, (weight * packed[:, 4, 1]).sum(-1) / np.where(total > 0.0, total, 1.0), 0.0)
    return sigma.sum(-1), sigma_s, g


def volume_optical_depth(origins, directions, lengths, packed):
    """The boxes' optical depth along rays origin + t direction, t in [0, length] (direction unit
    length in the world: t in metres; length may be inf): each box's chord found exactly (slabs in
    its frame), its faded density integrated over the chord by the midpoint rule at
    VOLUME_SHADOW_STEPS points (exact without a fade)."""
    o = np.asarray(origins, np.float64)
    d = np.asarray(directions, np.float64)
    packed = np.asarray(packed, np.float64).reshape(-1, 5, 4)
    ln = np.broadcast_to(np.asarray(lengths, np.float64), np.broadcast_shapes(o.shape[:-1], d.shape[:-1]))
    if not len(packed):
        return np.zeros(ln.shape)
    lo = _local(packed, o)                                    # (..., N, 3)
    ld = np.einsum("nij,...j->...ni", packed[:, :3, :3], d)
    with np.errstate(divide="ignore", invalid="ignore"):
        inv = 1.0 / np.where(np.abs(ld) < 1e-30, 1e-30, ld)
        t0, t1 = (-1.0 - lo) * inv, (1.0 - lo) * inv
    enter = np.maximum(np.minimum(t0, t1).max(-1), 0.0)
    leave = np.minimum(np.maximum(t0, t1).min(-1), ln[..., None])
    chord = np.maximum(leave - enter, 0.0)                    # (..., N)
    fade = np.maximum(packed[:, 4, 0], 1e-6)
    s = (np.arange(VOLUME_SHADOW_STEPS) + 0.5) / VOLUME_SHADOW_STEPS
    t = enter[..., None] + chord[..., None] * s               # (..., N, K)
    q = np.abs(lo[..., None, :] + t[..., None] * ld[..., None, :]).max(-1)
    f = np.clip((1.0 - q) / fade[:, None], 0.0, 1.0).mean(-1)
    return (chord * f * packed[:, 3, 3]).sum(-1)
