"""The talk's clouds: density function, lighting and the numpy reference ray marcher.

"Clouds: Modeling" of "Rendering Techniques of Final Fantasy XV" (SIGGRAPH 2016): a layer between
user altitudes (min/max, above sea level) within a horizontal radius of the camera region, whose
density is a sum of 7 octaves of one small tileable 3D noise texture (core.cloud_noise), each with
its own amplitude, frequency and drift speed: the lowest octave is the rough shape, the two lowest
animate it, the others are detail. "Clouds: Lighting": a single-scattering ray march lit by the sun
and the moon through an extinction transmittance map (core.cloud_etm, Gautron et al. 2011) instead
of a second march, the Mie phase factored out of the march, ambient from the sky above and the
ground below computed analytically for a constant density, and the opacity (1 - transmittance)
computed alongside for blending with the sky dome.

Coordinates: metres, x east, y north, z up above sea level, the camera region's centre at x = y = 0.
The clouds sit at a fixed altitude and drift horizontally, so far clouds move slower on screen by
perspective alone (the talk's "far clouds travel at a slower pace"): nothing here scales the wind
with distance.

Density (`cloud_density`, extinction per metre):
    n(p)  = sum_i a_i N_{c_i}((p - f_i W) / s_i + o_i) / sum_i a_i        (OCTAVES: a, s, f, channel c)
    t     = (z - base) / (top - base)
    P(t)  = smoothstep(0, 0.15, t) * (1 - smoothstep(0.55, 1, t))        height profile
    thr   = lerp(1 + EDGE, theta(coverage), P(t))
    sigma = sigma_max * clamp((n - thr) / EDGE, 0, 1) * (1 - smoothstep(0.85 R, R, r))
with N_c channel c of `sample_noise`, W the wind offset (east, north, 0) in metres (core.wind's
WindIntegral), f_i the octave's speed factor, o_i the seed's offset, r = hypot(x, y). The profile
raises the threshold towards the base (the lowest 15 % of the layer: rounded bases) and over the
upper 45 % (domed, cumulus tops, narrower as they rise); at t = 0 and 1 the threshold exceeds any
noise value, so the density is exactly 0 on the layer's faces. theta(coverage) is the piecewise
linear table COVERAGE_THRESHOLDS, calibrated so that coverage reads as the meteorologists' cloud
fraction: the fraction of vertical columns through the layer (default 1.5-4 km, density 0.5)
whose transmittance is below 1/2 (what a satellite sees; seen from the ground the sky looks more
covered towards the horizon, where rays cross more of the layer). A first table matched the
fraction of SPACE at mid-layer instead, and "partly cloudy" (0.58) came out as a deck with
holes: 85 % of the columns covered. theta(0) = 1 (no cloud at all) and everything is continuous
in coverage (a weather transition never pops). sigma_max =
CLOUD_DENSITY x EXTINCTION_SCALE_PER_M (0.1 /m: the default density 0.5 gives 0.05 /m, realistic
cumulus is ~0.02-0.1 /m). Crossed altitudes are swapped; zero thickness, zero coverage or zero
density give no cloud.

Lighting (`march_clouds`): per view ray, N midpoint steps over the ray's span in the field's box;
each step's segment is treated as homogeneous (energy-conserving: its in-scatter weight is
albedo x T_view x (1 - exp(-sigma ds))). Direct light, per light l and octave i of the multiple-
scattering approximation of Wrenninge et al. 2013 ("Oz: the Great and Volumetric"; scattering
a^i, light extinction b^i, phase eccentricity c^i):
    L_direct = sum_l E_l sum_i p(cos theta_l; c^i g) J_{l,i},   J_{l,i} = sum_steps w a^i exp(-b^i tau_l)
The phase is constant along a ray for a distant light, so it is factored out of the march (the
talk's "phase function is factored out") and applied per octave at the end. tau_l is the optical
depth towards the light: from the ETM (shadow='etm') or a second march (shadow='exact').
Ambient: the sky (radiance `sky_above`, uniform over the upper hemisphere) and the ground
(`ground_below`, the lower) seen through a slab of the sample's own, constant extinction sigma up
to the layer top (distance h_top) and down to its base (h_bottom), isotropic phase:
    L_amb = sky_above E2(sigma h_top) / 2 + ground_below E2(sigma h_bottom) / 2
since (1 / 4 pi) int_hemisphere exp(-sigma h / mu) d omega = E2(sigma h) / 2 (E2 the exponential
integral; `expint_e2`). The phase: a dual-lobe Henyey-Greenstein (g 0.8 forward, -0.5 back, the
silver lining near the sun) or one lobe (the Cycles oracle's Principled Volume).
"""
import math
from dataclasses import dataclass

import numpy as np

__all__ = ("Octave", "OCTAVES", "EXTINCTION_SCALE_PER_M", "EDGE", "COVERAGE_THRESHOLDS", "DEFAULT_RADIUS_M",
           "CloudParams", "CloudLighting", "DensityField", "sample_noise", "coverage_threshold",
           "height_profile", "octave_uniforms", "cloud_density", "layer_field", "grid_field",
           "phase_hg", "phase_lobes", "expint_e2", "march_clouds", "march_terms", "combine_terms", "ray_box")


@dataclass(frozen=True)
class Octave:
    channel: int          # the noise texture's channel (0 R Perlin-Worley, 1 G Worley, 2 B Perlin)
    tile_m: float         # the texture's tile size in metres at this octave (frequency = 1 / tile)
    amplitude: float
    wind_factor: float    # drift speed relative to the wind


# Tile sizes are not integer ratios of each other, so the octaves do not repeat together. Octave 0 is
# the rough shape, 0 and 1 carry the visible drift, 2..6 are detail drifting a little faster (they
# "boil" against the shapes as the talk's seven speeds do). The dominant speed is the wind's own.
OCTAVES = (
    Octave(0, 9000.0, 1.0, 1.0),
    Octave(0, 4100.0, 0.5, 1.15),
    Octave(1, 1900.0, 0.25, 1.3),
    Octave(1, 870.0, 0.125, 1.5),
    Octave(2, 410.0, 0.0625, 1.7),
    Octave(1, 190.0, 0.03125, 2.0),
    Octave(2, 90.0, 0.015625, 2.3),
)
EXTINCTION_SCALE_PER_M = 0.1   # CLOUD_DENSITY 1 -> 0.1 /m (cumulus: ~0.02-0.1 /m)
EDGE = 0.05                    # noise units over which a cloud's edge ramps from 0 to full density
DEFAULT_RADIUS_M = 20000.0
BOTTOM_ROUND = 0.15            # the profile rises over the lowest 15 % of the layer
TOP_DOME = 0.55                # and falls from 55 % to the top
RADIAL_FADE = 0.85             # the density fades out between 0.85 R and R
# theta(coverage) at coverage 0, 0.1, ..., 1: the column cloud fraction (module docstring), found by
# bisection over 1500 random columns of the shipped noise; tests/core/test_clouds.py re-measures it.
COVERAGE_THRESHOLDS = (1.0, 0.7054, 0.6779, 0.6573, 0.6398, 0.6193, 0.6031, 0.5842, 0.5588, 0.5246, 0.0)
_SEED_STEP = np.array([0.8191725133961645, 0.6710436067037893, 0.5497004779019703])   # R3 sequence


def _smoothstep(e0, e1, x):
    t = np.clip((x - e0) / (e1 - e0), 0.0, 1.0)
    return t * t * (3.0 - 2.0 * t)


def _finite(x, default):
    try:
        x = float(x)
    except (TypeError, ValueError):
        return float(default)
    return x if math.isfinite(x) else float(default)


def _weather_default(key):
    from .weather_params import PARAM_BY_KEY
    return PARAM_BY_KEY[key].default


@dataclass(frozen=True)
class CloudParams:
    """One frame's clouds. Altitudes in metres above sea level (any order), radius in metres around
    the camera region, wind_offset (east, north) metres the air moved (core.wind.WindIntegral)."""
    coverage: float = 0.3
    density: float = 0.5
    altitude_min: float = 1500.0
    altitude_max: float = 4000.0
    radius: float = DEFAULT_RADIUS_M
    seed: int = 0
    wind_offset: tuple = (0.0, 0.0)

    @classmethod
    def from_weather(cls, params, wind_offset=(0.0, 0.0), seed=0, radius=DEFAULT_RADIUS_M):
        """From a weather evaluation's {KEY: value} (CLOUD_COVERAGE, CLOUD_DENSITY, CLOUD_ALTITUDE_MIN,
        CLOUD_ALTITUDE_MAX); missing or non-finite values take the weather defaults, coverage is
        clipped to [0, 1], density to >= 0, altitudes to >= 0. Never raises for bad values."""
        def get(key):
            return _finite(params.get(key, _weather_default(key)) if params is not None else None,
                           _weather_default(key))
        wind = np.asarray(wind_offset if wind_offset is not None else (0.0, 0.0), float).reshape(-1)
        wind = tuple(_finite(w, 0.0) for w in (list(wind) + [0.0, 0.0])[:2])
        return cls(coverage=min(max(get('CLOUD_COVERAGE'), 0.0), 1.0),
                   density=max(get('CLOUD_DENSITY'), 0.0),
                   altitude_min=max(get('CLOUD_ALTITUDE_MIN'), 0.0),
                   altitude_max=max(get('CLOUD_ALTITUDE_MAX'), 0.0),
                   radius=max(_finite(radius, DEFAULT_RADIUS_M), 0.0),
                   seed=int(_finite(seed, 0.0)), wind_offset=wind)

    @property
    def base(self):
        return min(self.altitude_min, self.altitude_max)

    @property
    def top(self):
        return max(self.altitude_min, self.altitude_max)

    @property
    def extinction_max(self):
        """sigma_max, per metre."""
        return max(self.density, 0.0) * EXTINCTION_SCALE_PER_M

    @property
    def empty(self):
        return not (self.top > self.base and self.coverage > 0.0 and self.extinction_max > 0.0 and self.radius > 0.0)


# The multiple-scattering octaves, tuned against Cycles (64 volume bounces, albedo 1, HG g = 0.5) on
# tests/blender/test_clouds_oracle.py's cloud by a grid search over a (0.3-1), b (0.15-0.65),
# c (0-1): 3 octaves at (0.8, 0.25, 0.5) measure 20.4 dB, mean x1.026 (6 octaves: no better, 20.3 dB;
# Hillaire's 0.5, 0.5, 0.5: 12.8 dB, mean x0.50). See docs/clouds.md.
MS_A, MS_B, MS_C = 0.8, 0.25, 0.5


@dataclass(frozen=True)
class CloudLighting:
    """How the clouds are lit. phase: ((g, weight), ...) Henyey-Greenstein lobes (weights sum to 1);
    ms_octaves 1 is single scattering; albedo = scattering / extinction."""
    phase: tuple = ((0.8, 0.7), (-0.5, 0.3))
    ms_octaves: int = 3
    ms_a: float = MS_A
    ms_b: float = MS_B
    ms_c: float = MS_C
    albedo: float = 1.0

    @classmethod
    def single(cls, g=0.0, albedo=1.0):
        """One HG lobe, single scattering: what Cycles' Principled Volume with volume_bounces = 0 does."""
        return cls(phase=((float(g), 1.0),), ms_octaves=1, albedo=albedo)


@dataclass(frozen=True)
class DensityField:
    """What the marchers march: extinction(points (..., 3)) per metre, zero outside [box_min, box_max];
    ambient_top / ambient_bottom the heights the analytic ambient's slab ends at."""
    extinction: object
    box_min: np.ndarray
    box_max: np.ndarray
    ambient_top: float
    ambient_bottom: float


# ---------------------------------------------------------------------------------------------
# noise sampling: the GLSL sampler3D (LINEAR, REPEAT) convention
# ---------------------------------------------------------------------------------------------

def _trilinear(tex, uvw, channel=None):
    n = tex.shape[0]
    uvw = np.asarray(uvw, np.float64)
    s = (uvw - np.floor(uvw)) * n - 0.5          # texel centres at (i + 0.5) / n
    i0 = np.floor(s)
    f = s - i0
    i0 = i0.astype(np.int64) % n
    i1 = (i0 + 1) % n
    data = tex if channel is None else tex[..., channel]
    x0, y0, z0 = i0[..., 0], i0[..., 1], i0[..., 2]
    x1, y1, z1 = i1[..., 0], i1[..., 1], i1[..., 2]
    fx, fy, fz = f[..., 0], f[..., 1], f[..., 2]
    if channel is None:
        fx, fy, fz = fx[..., None], fy[..., None], fz[..., None]
    c00 = data[z0, y0, x0] * (1.0 - fx) + data[z0, y0, x1] * fx
    c10 = data[z0, y1, x0] * (1.0 - fx) + data[z0, y1, x1] * fx
    c01 = data[z1, y0, x0] * (1.0 - fx) + data[z1, y0, x1] * fx
    c11 = data[z1, y1, x0] * (1.0 - fx) + data[z1, y1, x1] * fx
    c0 = c00 * (1.0 - fy) + c10 * fy
    c1 = c01 * (1.0 - fy) + c11 * fy
    return c0 * (1.0 - fz) + c1 * fz


def sample_noise(tex, uvw):
    """Trilinear REPEAT sample of `tex[z, y, x, c]` (N, N, N, C) at unit-tile coordinates `uvw`
    (..., 3) = (u -> x, v -> y, w -> z): exactly GLSL's texture(sampler3D, uvw) with LINEAR filtering
    and REPEAT wrapping (texel i's centre at (i + 0.5) / N; uvw wrapped by fract first), in float64.
    Returns (..., C)."""
    return _trilinear(np.asarray(tex), uvw)


# ---------------------------------------------------------------------------------------------
# density
# ---------------------------------------------------------------------------------------------

def coverage_threshold(coverage):
    """theta(coverage): the noise level above which there is cloud at mid-layer (piecewise linear)."""
    c = np.clip(np.asarray(coverage, np.float64), 0.0, 1.0)
    return np.interp(c, np.linspace(0.0, 1.0, len(COVERAGE_THRESHOLDS)), COVERAGE_THRESHOLDS)


def height_profile(t):
    """P(t) over the layer's height fraction t (0 base, 1 top): rounded bases, domed tops."""
    t = np.asarray(t, np.float64)
    return _smoothstep(0.0, BOTTOM_ROUND, t) * (1.0 - _smoothstep(TOP_DOME, 1.0, t))


def octave_uniforms(params):
    """(scale (7,), offset (7, 3)): octave i samples the texture at uvw = p * scale[i] + offset[i].
    The offsets (seed + wind) are reduced mod 1 in float64 here, so a shader's float32 uvw stays
    small however far the wind has blown: the GLSL twin takes these as uniforms."""
    wind = np.zeros(3)
    wind[:2] = np.asarray(params.wind_offset, np.float64).reshape(2)
    scale = np.array([1.0 / o.tile_m for o in OCTAVES])
    off = np.empty((len(OCTAVES), 3))
    for i, o in enumerate(OCTAVES):
        seed_off = (int(params.seed) * _SEED_STEP + (i + 1) * _SEED_STEP[::-1]) % 1.0
        off[i] = (seed_off - wind * o.wind_factor / o.tile_m) % 1.0
    return scale, off


def noise_sum(points, params, noise):
    """n(p): the 7 octaves' weighted mean, in [0, 1]."""
    p = np.asarray(points, np.float64)
    scale, off = octave_uniforms(params)
    total = np.zeros(p.shape[:-1])
    for i, o in enumerate(OCTAVES):
        total = total + o.amplitude * _trilinear(noise, p * scale[i] + off[i], o.channel)
    return total / sum(o.amplitude for o in OCTAVES)


def cloud_density(points_xyz_m, params, noise):
    """Extinction per metre at points (..., 3) (module docstring). Zero outside the layer and radius."""
    p = np.asarray(points_xyz_m, np.float64)
    out = np.zeros(p.shape[:-1])
    if params.empty:
        return out
    base, top = params.base, params.top
    t = (p[..., 2] - base) / (top - base)
    r = np.hypot(p[..., 0], p[..., 1])
    inside = (t > 0.0) & (t < 1.0) & (r < params.radius)
    if not inside.any():
        return out
    q = p[inside]
    n = noise_sum(q, params, noise)
    theta = float(coverage_threshold(params.coverage))
    prof = height_profile(t[inside])
    thr = (1.0 + EDGE) + (theta - (1.0 + EDGE)) * prof
    ramp = np.clip((n - thr) / EDGE, 0.0, 1.0)
    radial = 1.0 - _smoothstep(RADIAL_FADE * params.radius, params.radius, r[inside])
    out[inside] = params.extinction_max * ramp * radial
    return out


def layer_field(params, noise):
    """The cloud layer as a DensityField (box: the radius' square between base and top)."""
    R = params.radius
    return DensityField(lambda pts: cloud_density(pts, params, noise),
                        np.array([-R, -R, params.base]), np.array([R, R, params.top]),
                        params.top, params.base)


def grid_field(values, origin, voxel_m):
    """A voxel grid as a DensityField: `values[i, j, k]` (extinction per metre) at the voxel centre
    origin + (i, j, k) * voxel_m (Blender/OpenVDB's convention: centres at integer index
    coordinates), trilinear in between, zero (the grid's background) beyond: the support reaches
    one voxel past the outer centres, as in Cycles."""
    v = np.pad(np.asarray(values, np.float64), 1)
    origin = np.asarray(origin, np.float64)
    h = float(voxel_m)
    shape = np.array(v.shape)

    def extinction(points):
        g = (np.asarray(points, np.float64) - origin) / h + 1.0     # +1: the zero border
        i0 = np.floor(g)
        f = g - i0
        i0 = i0.astype(np.int64)
        ok = np.all((i0 >= 0) & (i0 < shape - 1), axis=-1)
        i0 = np.where(ok[..., None], i0, 0)
        out = np.zeros(g.shape[:-1])
        for dx in (0, 1):
            wx = f[..., 0] if dx else 1.0 - f[..., 0]
            for dy in (0, 1):
                wy = f[..., 1] if dy else 1.0 - f[..., 1]
                for dz in (0, 1):
                    wz = f[..., 2] if dz else 1.0 - f[..., 2]
                    out = out + wx * wy * wz * v[i0[..., 0] + dx, i0[..., 1] + dy, i0[..., 2] + dz]
        return np.where(ok, out, 0.0)

    lo = origin - h
    hi = origin + (np.array(values.shape) * h)
    return DensityField(extinction, lo, hi, float(hi[2]), float(lo[2]))


# ---------------------------------------------------------------------------------------------
# lighting
# ---------------------------------------------------------------------------------------------

def phase_hg(cos_theta, g):
    """Henyey-Greenstein, normalised over the sphere (1/sr). cos_theta is the cosine of the
    scattering angle: dot(view_dir, light_dir) for a view ray looking along view_dir and light_dir
    pointing towards the light, so forward scattering (g > 0) peaks looking at the light."""
    g = float(g)
    d = 1.0 + g * g - 2.0 * g * np.asarray(cos_theta, np.float64)
    return (1.0 - g * g) / (4.0 * np.pi * d * np.sqrt(d))


def phase_lobes(cos_theta, lobes, g_scale=1.0):
    """sum_k w_k HG(cos_theta, g_k * g_scale)."""
    return sum(w * phase_hg(cos_theta, g * g_scale) for g, w in lobes)


def expint_e2(x):
    """E2(x) = exp(-x) - x E1(x) for x >= 0 (E2(0) = 1), with E1 from Abramowitz & Stegun 5.1.53
    (x <= 1, |err| < 2e-7) and 5.1.56 (x > 1, |err| < 5e-5 relative in x e^x E1)."""
    x = np.maximum(np.asarray(x, np.float64), 0.0)
    small = x <= 1.0
    xs = np.where(small, x, 1.0)
    xs_safe = np.maximum(xs, 1e-300)
    e1_small = (-np.log(xs_safe) - 0.57721566 + xs * (0.99999193 + xs * (-0.24991055 + xs * (
        0.05519968 + xs * (-0.00976004 + xs * 0.00107857)))))
    xl = np.where(small, 1.0, x)
    num = xl * (xl * (xl * (xl + 8.5733287401) + 18.0590169730) + 8.6347608925) + 0.2677737343
    den = xl * (xl * (xl * (xl + 9.5733223454) + 25.6329561486) + 21.0996530827) + 3.9584969228
    # E2 = exp(-x) (1 - x e^x E1) for large x avoids the cancellation of exp(-x) - x E1
    e2_large = np.exp(-xl) * (1.0 - num / den)
    e2_small = np.exp(-xs) - xs * e1_small
    return np.where(x == 0.0, 1.0, np.where(small, e2_small, e2_large))


def ray_box(origins, dirs, box_min, box_max):
    """(t_near, t_far) of rays against an axis-aligned box (t_near > t_far: a miss)."""
    o = np.asarray(origins, np.float64)
    d = np.asarray(dirs, np.float64)
    with np.errstate(divide="ignore", invalid="ignore"):
        inv = 1.0 / np.where(d == 0.0, 1e-300, d)
        t0 = (box_min - o) * inv
        t1 = (box_max - o) * inv
    return np.minimum(t0, t1).max(-1), np.maximum(t0, t1).min(-1)


def _exact_optical_depth(field, points, light_dir, steps):
    """tau towards the light by a second march (midpoint rule) to the field's box."""
    ld = np.broadcast_to(light_dir, points.shape)
    _, t1 = ray_box(points, ld, field.box_min, field.box_max)
    t1 = np.maximum(t1, 0.0)
    dt = t1 / steps
    tau = np.zeros(points.shape[:-1])
    for k in range(steps):
        tau = tau + field.extinction(points + ld * ((k + 0.5) * dt)[..., None]) * dt
    return tau


def march_clouds(origins, dirs, params, noise, light_dirs, light_colours, sky_above=(0.0, 0.0, 0.0),
                 ground_below=(0.0, 0.0, 0.0), *, lighting=None, shadow="etm", etms=None, field=None,
                 steps=128, shadow_steps=64, max_distance=np.inf, etm_size=256):
    """The numpy reference ray marcher (module docstring).

    origins, dirs (R, 3) rays (dirs unit); params CloudParams and noise the texture, or `field` a
    DensityField that replaces them (a voxel grid for the Cycles oracle); light_dirs (L, 3) unit
    vectors towards the sun and moon, light_colours (L, 3) their irradiance (Cycles sun strength);
    sky_above, ground_below RGB radiances for the ambient; lighting a CloudLighting (default: dual
    lobe, 3 multiple-scattering octaves); shadow 'etm' (the ETMs in `etms`, one per light, built
    with `etm_size` texels if not given) or 'exact' (a second march of `shadow_steps`); `steps`
    midpoint steps per view ray over its span in the field's box (up to max_distance).

    Returns (inscatter (R, 3) radiance, transmittance (R,)); opacity = 1 - transmittance."""
    lighting = lighting or CloudLighting()
    d = np.asarray(dirs, np.float64).reshape(-1, 3)
    J, amb, trans = march_terms(origins, dirs, params, noise, light_dirs, sky_above, ground_below,
                                lighting=lighting, shadow=shadow, etms=etms, field=field, steps=steps,
                                shadow_steps=shadow_steps, max_distance=max_distance, etm_size=etm_size)
    return combine_terms(J, amb, d, light_dirs, light_colours, lighting), trans


def combine_terms(J, amb, dirs, light_dirs, light_colours, lighting):
    """The in-scatter from march_terms' integrals: the factored-out phase applied per light and octave."""
    d = np.asarray(dirs, np.float64).reshape(-1, 3)
    lds = np.asarray(light_dirs, np.float64).reshape(-1, 3)
    lcs = np.asarray(light_colours, np.float64).reshape(-1, 3)
    out = np.array(amb, np.float64)
    for l in range(len(lds)):
        # the light travels along -light_dir and scatters towards the eye (-d): cos = dot(d, light_dir)
        cos_t = d @ lds[l]
        for i in range(J.shape[1]):
            out = out + (lcs[l][None, :] * (phase_lobes(cos_t, lighting.phase, lighting.ms_c ** i)
                                            * J[l, i])[:, None])
    return out


def march_terms(origins, dirs, params, noise, light_dirs, sky_above=(0.0, 0.0, 0.0), ground_below=(0.0, 0.0, 0.0),
                *, lighting=None, shadow="etm", etms=None, field=None, steps=128, shadow_steps=64,
                max_distance=np.inf, etm_size=256):
    """march_clouds before the phase: (J (L, octaves, R) with J[l, i] = sum_steps w a^i exp(-b^i tau_l),
    ambient (R, 3), transmittance (R,)). The phase and the lights' colours apply afterwards
    (combine_terms), which is also how the multiple-scattering octaves' a and c are tuned without
    re-marching."""
    from . import cloud_etm
    lighting = lighting or CloudLighting()
    if field is None:
        field = layer_field(params, noise)
    o = np.asarray(origins, np.float64).reshape(-1, 3)
    d = np.asarray(dirs, np.float64).reshape(-1, 3)
    lds = np.asarray(light_dirs, np.float64).reshape(-1, 3)
    nl, octs = len(lds), max(int(lighting.ms_octaves), 1)
    if shadow == "etm" and etms is None:
        etms = [cloud_etm.build_etm(params, noise, ld, etm_size, field=field) for ld in lds]
    elif shadow not in ("etm", "exact"):
        raise ValueError(f"shadow must be 'etm' or 'exact', got {shadow!r}")
    sky = np.asarray(sky_above, np.float64).reshape(3)
    ground = np.asarray(ground_below, np.float64).reshape(3)
    t0, t1 = ray_box(o, d, field.box_min, field.box_max)
    t0 = np.maximum(t0, 0.0)
    t1 = np.minimum(t1, max_distance)
    hit = t1 > t0
    dt = np.where(hit, t1 - t0, 0.0) / steps
    trans = np.ones(len(o))
    J = np.zeros((nl, octs, len(o)))
    amb = np.zeros((len(o), 3))
    a_pow = lighting.ms_a ** np.arange(octs)
    b_pow = lighting.ms_b ** np.arange(octs)
    for k in range(steps):
        live = np.flatnonzero(hit & (trans > 1e-5))
        if live.size == 0:
            break
        x = o[live] + d[live] * (t0[live] + (k + 0.5) * dt[live])[:, None]
        sigma = field.extinction(x)
        has = sigma > 0.0
        if not has.any():
            continue
        idx, x, sigma = live[has], x[has], sigma[has]
        seg = np.exp(-sigma * dt[idx])
        w = trans[idx] * (1.0 - seg) * lighting.albedo
        for l in range(nl):
            if shadow == "exact":
                tau = _exact_optical_depth(field, x, lds[l], shadow_steps)
            else:
                tau = cloud_etm.etm_optical_depth(etms[l], x)
            for i in range(octs):
                J[l, i, idx] += w * a_pow[i] * np.exp(-b_pow[i] * tau)
        h_top = np.maximum(field.ambient_top - x[:, 2], 0.0)
        h_bottom = np.maximum(x[:, 2] - field.ambient_bottom, 0.0)
        amb[idx] += w[:, None] * 0.5 * (expint_e2(sigma * h_top)[:, None] * sky
                                        + expint_e2(sigma * h_bottom)[:, None] * ground)
        trans[idx] *= seg
    return J, amb, trans
