"""The engine's CPU plan of lights and shadows: light rows, IES rows, shadow tiles, sun cascades.

Pure numpy (the Blender side converts): the Firmament engine's cull and shadow passes upload what
this plans. `plan_scene` depends on the scene only (it is redone when the scene is re-synced),
`plan_cascades` on the camera too. Lights are duck-typed records with the fields of
addon/engine/sync.py's LightData (kind, color, position, direction, spot_cos_half, spot_smooth,
radius, soft_falloff, matrix, ies, cutoff, cast_shadows); kinds are core.lights'.

Layouts (read by shaders_glsl/lights_lib.glsl and shadows_lib.glsl):
- a light row is LIGHT_TEXELS x 4 floats: (position, kind), (colour, cull radius), (direction, cos
  half-angle), (smooth width, IES row, shadow tile, shadow bias scale), (local X, soft radius^2),
  (local Y, 0); suns first, brightest first;
- shadow tiles 0..3 are the sun's cascades (a 2 x 2 atlas), tiles 4.. the local lights' (a spot
  takes one, a point light six cube faces), within `local_shadow_tiles`, brightest first.
"""
import dataclasses

import numpy as np

from . import clusters, csm, ies as ies_mod, lights as lights_mod

__all__ = [
    "IES_THETA", "IES_PHI", "LIGHT_TEXELS", "SHADOW_TEXELS", "LIGHT_THRESHOLD", "SHADOW_NEAR", "CUBE_FACES",
    "ScenePlan", "CascadePlan", "look_at", "perspective", "light_cull_radius", "light_row", "plan_scene",
    "plan_cascades", "cluster_depth_range", "offset_projection",
]

IES_THETA = 64
IES_PHI = 32
LIGHT_TEXELS = 6
SHADOW_TEXELS = 5
LIGHT_THRESHOLD = 1e-3          # W/m^2: a local light's cull radius is where its irradiance falls below
SHADOW_NEAR = 0.05

# cube faces +X -X +Y -Y +Z -Z: (forward, up), the OpenGL cube-map convention
CUBE_FACES = (((1, 0, 0), (0, -1, 0)), ((-1, 0, 0), (0, -1, 0)), ((0, 1, 0), (0, 0, 1)),
              ((0, -1, 0), (0, 0, -1)), ((0, 0, 1), (0, -1, 0)), ((0, 0, -1), (0, -1, 0)))


@dataclasses.dataclass
class ScenePlan:
    """What depends on the scene only (rebuilt when it is re-synced)."""
    suns: list
    local_lights: list
    radii: list
    light_rows: np.ndarray
    ies_rows: np.ndarray
    sun_shadow: bool
    local_tiles: list       # [(view_proj, light)]


@dataclasses.dataclass
class CascadePlan:
    """What depends on the camera too: the shadowed sun's cascades."""
    cascades: list = dataclasses.field(default_factory=list)     # [(view_proj, rect)]
    split_far: tuple = (0.0, 0.0, 0.0, 0.0)
    cascade_texel: tuple = (0.0, 0.0, 0.0, 0.0)


def look_at(eye, forward, up):
    """A view matrix (world -> view, -Z forward) at `eye` looking along `forward`."""
    f = forward / np.linalg.norm(forward)
    u = up - f * np.dot(up, f)
    if np.linalg.norm(u) < 1e-6:
        u = np.array([1.0, 0.0, 0.0]) if abs(f[0]) < 0.9 else np.array([0.0, 1.0, 0.0])
        u = u - f * np.dot(u, f)
    u /= np.linalg.norm(u)
    r = np.cross(f, u)
    m = np.eye(4)
    m[0, :3], m[1, :3], m[2, :3] = r, u, -f
    m[:3, 3] = -m[:3, :3] @ eye
    return m


def perspective(fov, near, far):
    """An OpenGL perspective projection (clip z in [-1, 1]) of vertical field of view `fov` (rad)."""
    f = 1.0 / np.tan(fov * 0.5)
    p = np.zeros((4, 4))
    p[0, 0] = p[1, 1] = f
    p[2, 2] = (far + near) / (near - far)
    p[2, 3] = 2.0 * far * near / (near - far)
    p[3, 2] = -1.0
    return p


def light_cull_radius(light):
    if light.cutoff > 0.0:
        return light.cutoff
    return float(clusters.light_radius(float(np.max(np.abs(light.color))), LIGHT_THRESHOLD))


def light_row(light, cull_radius, ies_row=-1):
    """The LIGHT_TEXELS x 4 floats of one light (layout: shaders_glsl/lights_lib.glsl)."""
    row = np.zeros((LIGHT_TEXELS, 4), np.float32)
    row[0] = (*light.position, light.kind)
    row[1] = (*light.color, cull_radius)
    row[2] = (*light.direction, light.spot_cos_half)
    row[3] = (light.spot_smooth, ies_row, -1, 0.0)
    m = light.matrix if light.matrix is not None else np.eye(4)
    soft = light.radius ** 2 if (light.soft_falloff and light.kind in (lights_mod.POINT, lights_mod.SPOT)) else 0.0
    row[4] = (*m[:3, 0], soft)
    row[5] = (*m[:3, 1], 0.0)
    return row


def plan_scene(scene_lights, local_shadow_tiles, local_shadow_resolution):
    """Lights as texture rows (suns first, brightest first), IES tables, local shadow tiles."""
    # a negative lamp subtracts light (as in Cycles): brightness is the magnitude
    suns = sorted([l for l in scene_lights if l.kind == lights_mod.SUN], key=lambda l: -float(np.max(np.abs(l.color))))
    local = [l for l in scene_lights if l.kind != lights_mod.SUN and np.max(np.abs(l.color)) > 0.0]
    radii = [light_cull_radius(l) for l in local]
    lights = suns + local
    rows = np.zeros((max(len(lights), 1), LIGHT_TEXELS, 4), np.float32)
    profiles = []
    ies_index = {}
    for i, l in enumerate(lights):
        ies_row = -1
        if l.ies is not None:
            if id(l.ies) not in ies_index:
                ies_index[id(l.ies)] = len(profiles) * IES_PHI
                profiles.append(ies_mod.to_table(l.ies, n_theta=IES_THETA, n_phi=IES_PHI))
            ies_row = ies_index[id(l.ies)]
        cull = radii[i - len(suns)] if l.kind != lights_mod.SUN else 1e30
        rows[i] = light_row(l, cull, ies_row)
    ies_rows = np.concatenate(profiles, axis=0) if profiles else np.ones((1, IES_THETA), np.float32)

    sun_shadow = bool(suns) and suns[0].cast_shadows
    tiles = []
    order = sorted(range(len(local)), key=lambda i: -float(np.max(np.abs(local[i].color))))
    for i in order:
        l = local[i]
        if not l.cast_shadows:
            continue
        far = max(radii[i], SHADOW_NEAR * 10)
        eye = np.asarray(l.position)
        if l.kind == lights_mod.SPOT:
            if len(tiles) + 1 > local_shadow_tiles:
                continue
            half = np.arccos(np.clip(l.spot_cos_half, -1.0, 1.0))
            fov = min(2.0 * half * 1.05 + 0.02, np.radians(170.0))
            up = l.matrix[:3, 1] if l.matrix is not None else np.array([0.0, 0.0, 1.0])
            vp = perspective(fov, SHADOW_NEAR, far) @ look_at(eye, np.asarray(l.direction), up)
            rows[len(suns) + i, 3, 2] = 4 + len(tiles)
            rows[len(suns) + i, 3, 3] = 1.5 * 2.0 * np.tan(fov / 2) / local_shadow_resolution
            tiles.append((vp, l))
        else:
            if len(tiles) + 6 > local_shadow_tiles:
                continue
            rows[len(suns) + i, 3, 2] = 4 + len(tiles)
            rows[len(suns) + i, 3, 3] = 1.5 * 2.0 / local_shadow_resolution
            for fwd, up in CUBE_FACES:
                vp = perspective(np.pi / 2, SHADOW_NEAR, far) @ look_at(eye, np.array(fwd, float), np.array(up, float))
                tiles.append((vp, l))
    return ScenePlan(suns=suns, local_lights=local, radii=radii, light_rows=rows, ies_rows=ies_rows,
                     sun_shadow=sun_shadow, local_tiles=tiles)


def plan_cascades(plan, near, far, view, proj, shadow_resolution):
    """The 4 cascades of the first shadow-casting sun for this camera (core.csm); shadows reach
    200 m at most."""
    if not plan.sun_shadow:
        return CascadePlan()
    splits = csm.cascade_splits(max(near, 1e-3), min(far, 200.0), 4)
    to_sun = -np.asarray(plan.suns[0].direction)
    mats, texel_sizes = csm.cascade_matrices(view, proj, to_sun, splits, resolution=shadow_resolution)
    cascades = [(lp @ lv, ((c % 2) * 0.5, (c // 2) * 0.5, 0.5, 0.5)) for c, (lv, lp) in enumerate(mats)]
    return CascadePlan(cascades=cascades, split_far=tuple(float(x) for x in splits[1:5]),
                       cascade_texel=tuple(float(x) for x in texel_sizes))


def cluster_depth_range(near, far):
    """(near, far, offset): clusters slice view depth + offset in [near, far] logarithmically
    (an orthographic view may start at or behind the camera: it is shifted to start at 1 mm)."""
    near, far = float(near), float(far)
    offset = 0.0
    if near < 1e-3:
        offset = 1e-3 - near
    return near + offset, max(far + offset, near + offset + 1e-3), offset


def offset_projection(proj, offset):
    """The projection of a view shifted back by `offset` along -Z (cluster space -> clip)."""
    t = np.eye(4)
    t[2, 3] = offset
    return proj @ t
