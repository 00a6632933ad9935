"""The talk's far fog (issue 15 item 2): "Use different system for distant fog", with the weather
file's VOLLIGHT_FARFOG_* rows named as the talk names them. The talk gives the names and a column of
values, not the formula; this is our reading, chosen so every row does something an artist can see,
the presets' values give sensible fogs, and the optical depth along a ray has a closed form (so the
engine draws it exactly per pixel, and Cycles and EEVEE, which integrate the same density as a volume,
agree with it).

Density (extinction per metre) at a point P seen from the camera C, t = |P - C| the distance to it:

    sigma(P) = sigma_0 H(h) R(t)
    sigma_0  = EXTINCTION / 1000                      EXTINCTION is the extinction at the layer's bottom in 1/km
    H(h)     = exp(-HEIGHT_DECAY max(h, 0) / THICKNESS),  h = P_z - z_b, z_b = BOTTOM_HEIGHT (+ C_z if
                                                      PLAYER_RELATIVE): full density below the bottom height, thinning
                                                      by e every THICKNESS / HEIGHT_DECAY metres above it
    R(t)     = (1 - exp(-DISTANCE_DECAY s)) exp(-DEPTH_DECAY s / (ZFAR - ZNEAR)),  s = t - ZNEAR, for ZNEAR <= t <= ZFAR
             = 0 nearer than ZNEAR and beyond ZFAR

so the fog starts at ZNEAR (nothing nearer: the froxel fog's range), fades in over about
1 / DISTANCE_DECAY metres, thins by e^-DEPTH_DECAY towards ZFAR (0: even) and ends there (what lies
beyond ZFAR, the sky included, is seen through the fog up to ZFAR). Light: the fog emits in proportion
to its extinction, colour TINT times the light around it (`inscatter_colour`: the world's mean
radiance over the sphere plus the sun's and the moon's irradiance over 4 pi, i.e. isotropic single
scattering of unshadowed light with albedo TINT), so along any ray

    colour behind it x T + L_c (1 - T),   T = exp(-tau),  tau = int sigma dt

exactly (an emission proportional to the extinction integrates to L_c (1 - T)). `optical_depth` is
the closed form of tau: the ray is cut at ZNEAR, ZFAR, its distance and the height where it crosses
the bottom height; on each piece the integrand is a sum of two exponentials in t, integrated in a
form that never overflows (`_exp_integral`). Bad input (NaN, negative, crossed or zero distances,
zero thickness) gives a finite, non-negative fog; no fog at all when EXTINCTION is 0.

The GLSL twin is shaders_glsl/far_fog_lib.glsl; Cycles and EEVEE take the same density from
addon/far_fog.py's volume material (Camera Data's view distance for t).
"""
import dataclasses

import numpy as np

from .fog import _finite

__all__ = ("FarFogParams", "density", "optical_depth", "apply", "inscatter_colour", "visible", "VISIBLE_TAU")

MIN_THICKNESS_M = 1e-3
EXTINCTION_PER_KM = 1e-3
VISIBLE_TAU = 0.01         # below this optical depth on a level ray (1 % of the horizon) no renderer draws it


@dataclasses.dataclass(frozen=True)
class FarFogParams:
    """The far fog of a frame (module docstring), sanitised."""
    extinction: float = 0.0        # 1/km at the layer's bottom
    thickness: float = 2000.0      # m
    height_decay: float = 0.3
    znear: float = 200.0           # m
    zfar: float = 8000.0           # m
    distance_decay: float = 0.02   # 1/m
    depth_decay: float = 0.3
    bottom_height: float = -100.0  # m
    camera_relative: bool = False
    tint: tuple = (0.5, 0.5, 0.5)

    @classmethod
    def from_weather(cls, params):
        """From a weather's evaluated values (missing, NaN or out-of-range values sanitised; an end
        distance before the start reads as the start: no fog)."""
        p = params or {}
        d = cls()
        znear = _finite(p.get("VOLLIGHT_FARFOG_ZNEAR", d.znear), d.znear, 0.0, 1e6)
        return cls(
            extinction=_finite(p.get("VOLLIGHT_FARFOG_EXTINCTION", d.extinction), 0.0, 0.0, 1e6),
            thickness=_finite(p.get("VOLLIGHT_FARFOG_THICKNESS", d.thickness), d.thickness, MIN_THICKNESS_M, 1e7),
            height_decay=_finite(p.get("VOLLIGHT_FARFOG_HEIGHT_DECAY", d.height_decay), d.height_decay, 0.0, 1e3),
            znear=znear,
            zfar=_finite(p.get("VOLLIGHT_FARFOG_ZFAR", d.zfar), d.zfar, znear, 1e6),
            distance_decay=_finite(p.get("VOLLIGHT_FARFOG_DISTANCE_DECAY", d.distance_decay), d.distance_decay, 0.0, 1e3),
            depth_decay=_finite(p.get("VOLLIGHT_FARFOG_DEPTH_DECAY", d.depth_decay), d.depth_decay, 0.0, 1e3),
            bottom_height=_finite(p.get("VOLLIGHT_FARFOG_BOTTOM_HEIGHT", d.bottom_height), d.bottom_height, -1e6, 1e6),
            camera_relative=_finite(p.get("VOLLIGHT_FARFOG_PLAYER_RELATIVE", 0.0), 0.0, 0.0, 1.0) >= 0.5,
            tint=tuple(_finite(p.get(f"VOLLIGHT_FARFOG_TINT_{c}", 0.5), 0.5, 0.0, 1.0) for c in "RGB"))

    @property
    def sigma0(self):
        return self.extinction * EXTINCTION_PER_KM

    @property
    def height_rate(self):
        """beta: H(h) = exp(-beta max(h, 0))."""
        return self.height_decay / max(self.thickness, MIN_THICKNESS_M)

    @property
    def depth_rate(self):
        """a: R's thinning exp(-a s) per metre."""
        return self.depth_decay / max(self.zfar - self.znear, 1e-6)

    @property
    def on(self):
        return self.sigma0 > 0.0 and self.zfar > self.znear and self.distance_decay > 0.0

    def bottom(self, camera_z):
        return self.bottom_height + (float(camera_z) if self.camera_relative else 0.0)


def density(points, camera, p):
    """sigma (1/m) at points (..., 3) seen from `camera` (3,) (the module docstring's formula)."""
    pts = np.asarray(points, np.float64)
    cam = np.asarray(camera, np.float64).reshape(3)
    t = np.linalg.norm(pts - cam, axis=-1)
    s = t - p.znear
    inside = (s >= 0.0) & (t <= p.zfar)
    h = np.maximum(pts[..., 2] - p.bottom(cam[2]), 0.0)
    ramp = -np.expm1(-p.distance_decay * np.maximum(s, 0.0)) * np.exp(-p.depth_rate * np.maximum(s, 0.0))
    return np.where(inside & p.on, p.sigma0 * np.exp(-p.height_rate * h) * ramp, 0.0)


def _g(x):
    """(1 - e^-x) / x for x >= 0 (1 at 0)."""
    x = np.asarray(x, np.float64)
    small = x < 1e-4
    return np.where(small, 1.0 - 0.5 * x, -np.expm1(-x) / np.where(small, 1.0, x))


def _exp_integral(e0, e1, length):
    """int over a segment of `length` of exp(E(t)), E linear from e0 to e1 (both <= 0 here): the
    larger end's value times length g(|e1 - e0|), finite for any rates."""
    return np.exp(np.maximum(e0, e1)) * length * _g(np.abs(e1 - e0))


def optical_depth(camera, dirs, distance, p):
    """tau along rays from `camera` (3,) in unit directions `dirs` (..., 3) up to `distance` (...)
    metres (np.inf: the sky, which sees the fog up to ZFAR); closed form (module docstring)."""
    cam = np.asarray(camera, np.float64).reshape(3)
    d = np.asarray(dirs, np.float64)
    L = np.asarray(distance, np.float64)
    L = np.where(np.isnan(L), 0.0, L)
    shape = np.broadcast_shapes(d.shape[:-1], L.shape)
    if not p.on:
        return np.zeros(shape)
    v = np.broadcast_to(d[..., 2], shape)
    L = np.broadcast_to(L, shape)
    h0 = cam[2] - p.bottom(cam[2])
    t0 = np.full(shape, p.znear)
    t1 = np.minimum(np.maximum(L, p.znear), p.zfar)
    # where the ray crosses the bottom height (h = h0 + v t = 0), clamped into [t0, t1]
    with np.errstate(divide="ignore", invalid="ignore"):
        tc = np.where(np.abs(v) > 1e-12, -h0 / v, np.where(h0 > 0.0, np.inf, -np.inf))
    tc = np.clip(tc, t0, t1)
    beta = p.height_rate
    tau = np.zeros(shape)
    for rho, sign in ((p.depth_rate, 1.0), (p.depth_rate + p.distance_decay, -1.0)):
        for a, b in ((t0, tc), (tc, t1)):
            length = np.maximum(b - a, 0.0)
            mid = 0.5 * (a + b)
            above = (h0 + v * mid) > 0.0
            # exponent: -rho (t - znear) - beta max(h, 0) at both ends of the piece
            ea = -rho * (a - p.znear) - np.where(above, beta * np.maximum(h0 + v * a, 0.0), 0.0)
            eb = -rho * (b - p.znear) - np.where(above, beta * np.maximum(h0 + v * b, 0.0), 0.0)
            tau = tau + sign * _exp_integral(ea, eb, length)
    return np.maximum(p.sigma0 * tau, 0.0)


def apply(colour, camera, dirs, distance, p, inscatter):
    """colour (..., 3) behind the far fog along rays to `distance`: colour T + L_c (1 - T)."""
    t = np.exp(-optical_depth(camera, dirs, distance, p))[..., None]
    return np.asarray(colour, np.float64) * t + np.asarray(inscatter, np.float64) * (1.0 - t)


def environment_distance(camera_z, dirs):
    """How far a direction of the sky environment (seen from the camera) runs through the far fog:
    the sky (inf) above the horizon, the ground plane z = 0 below it (the camera's height over
    -d_z; 0 for a camera at or under it)."""
    d = np.asarray(dirs, np.float64)
    dz = d[..., 2]
    h = max(float(camera_z), 0.0)
    return np.where(dz < 0.0, h / np.maximum(-dz, 1e-6), np.inf)


def apply_environment(radiance, camera_z, dirs, p, inscatter):
    """The sky environment's radiance (..., 3) in directions `dirs` from a camera at height
    camera_z, seen through the far fog (environment_distance): what the engine's world light and
    reflections take (Cycles' diffuse and glossy rays cross the fog's volume)."""
    return apply(radiance, (0.0, 0.0, float(camera_z)), dirs, environment_distance(camera_z, dirs), p, inscatter)


def inscatter_colour(p, mean_radiance, lights=()):
    """L_c: TINT x (the world's mean radiance over the sphere + sum of the lights' irradiance / 4 pi),
    RGB (the fog's isotropic single scattering of unshadowed light, albedo TINT)."""
    total = np.asarray(mean_radiance, np.float64).reshape(3).copy()
    for e in lights:
        total = total + np.asarray(e, np.float64).reshape(3) / (4.0 * np.pi)
    return np.asarray(p.tint, np.float64) * np.maximum(total, 0.0)


def visible(p, camera_z):
    """Whether the fog can be seen from a camera at height camera_z: a level ray to the end distance,
    or a ray 10, 30 or 90 degrees down as far as the bottom height or z = 0, whichever is higher (taken
    as the ground: the Clear preset's daytime layer, 0.5 m thick at -100 m, lies under it), sees more
    than VISIBLE_TAU of optical depth. Every renderer draws the fog only then (the
    Clear preset's faint night haze costs Cycles no volume)."""
    if not p.on:
        return False
    cam = np.array([0.0, 0.0, float(camera_z)])
    h0 = cam[2] - max(p.bottom(cam[2]), 0.0)
    down = np.radians([10.0, 30.0, 90.0])
    dirs = np.concatenate([[[1.0, 0.0, 0.0]], np.stack([np.cos(down), np.zeros(3), -np.sin(down)], -1)])
    dist = np.concatenate([[np.inf], np.maximum(h0, 0.0) / np.sin(down)])
    return bool(optical_depth(cam, dirs, dist, p).max() > VISIBLE_TAU)
