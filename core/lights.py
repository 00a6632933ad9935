"""Lights in Cycles' units, in numpy: the twin of shaders_glsl/lights_lib.glsl.

Blender 5.3 Cycles (intern/cycles/scene/light.cpp, kernel/light/{point,spot,distant,area}.h):
  sun    strength S [W/m^2] = irradiance on a surface facing it
  point  power P [W] -> intensity I = P / (4 pi) W/sr; E = I cos / (d^2 + r^2) with "Soft Falloff"
         (the default: a radius-r lamp is a disk facing the point), I cos / d^2 without it or r = 0
  spot   the point's I times smoothstep((cos_axis - cos_half) / ((1 - cos_half) blend)) (hard edge
         at blend 0); the power is not concentrated into the cone
  area   one-sided Lambertian, I(theta) = (P / pi) cos(theta) about its -Z axis (here: from its centre)
A white Lambert surface then shows E / pi (core.brdf).
Local lights end at their cull radius R with Karis' window (1 - (d / R)^4)^2 (clamped), so the
clustered light lists leave no seams; R defaults to where the irradiance is below 1e-3 W/m^2.
"""
import numpy as np

POINT, SPOT, AREA, SUN = 0, 1, 2, 3
POINT_INTENSITY_PER_WATT = 1.0 / (4.0 * np.pi)
AREA_INTENSITY_PER_WATT = 1.0 / np.pi


def spot_attenuation(cos_axis, cos_half, smooth_width):
    """0 outside the cone, Cycles' smoothstep over the blend band inside the edge, 1 inside."""
    cos_axis = np.asarray(cos_axis, np.float64)
    t = cos_axis - cos_half
    if smooth_width > 0.0:
        x = np.clip(t / smooth_width, 0.0, 1.0)
        ramp = x * x * (3.0 - 2.0 * x)
    else:
        ramp = np.ones_like(t)
    return np.where(cos_axis > cos_half, ramp, 0.0)


def irradiance(kind, color, position, direction, points, spot_cos_half=-2.0, spot_smooth=0.0,
               soft_radius=0.0, ies=None, cull_radius=np.inf):
    """Irradiance at normal incidence (N, 3) and unit vectors to the light (N, 3) at `points` (N, 3).

    `color` is the intensity (W/sr, RGB) or a sun's irradiance; `direction` is where the light
    points (its local -Z); `ies` an optional callable (unit directions light -> point) -> factor.
    """
    pts = np.asarray(points, np.float64)
    color = np.asarray(color, np.float64)
    direction = np.asarray(direction, np.float64)
    if kind == SUN:
        to_light = np.broadcast_to(-direction, pts.shape)
        return np.broadcast_to(color, pts.shape).copy(), to_light
    d = pts - np.asarray(position, np.float64)
    d2 = np.maximum(np.sum(d * d, axis=-1), 1e-12)
    dirs = d / np.sqrt(d2)[..., None]
    att = 1.0 / (d2 + soft_radius ** 2)
    cos_axis = dirs @ direction
    if kind == SPOT:
        att = att * spot_attenuation(cos_axis, spot_cos_half, spot_smooth)
    elif kind == AREA:
        att = att * np.maximum(cos_axis, 0.0)
    q = np.sqrt(d2) / cull_radius
    att = att * np.clip(1.0 - q ** 4, 0.0, 1.0) ** 2
    if ies is not None:
        att = att * ies(dirs)
    return att[..., None] * color, -dirs
