"""Scene sync: the evaluated depsgraph as plain data the pipeline draws (numpy arrays, floats).

Meshes come from the evaluated objects (modifiers and geometry nodes applied) and from
`depsgraph.object_instances` (collection instances, particles, geometry-node instances); each
distinct evaluated geometry is extracted once (triangulated corners, corner normals, active UVs,
triangles grouped by material slot; `mesh_key`: a Geometry Nodes instance by its own data, as
Cycles keys it) and drawn once per instance with its own matrix (a mirrored one, det < 0, with
the front-face winding reversed: gpu_scene.Winding) and its per-instance values (random id,
object colour, Geometry Nodes instance attributes: `InstanceAttributes`). Hair curves are drawn
as tubes and point clouds as spheres (core/primitives.py).

Materials are compiled from their node trees into GLSL (node_compiler.compile_material: the
node graph as code, node groups flattened; what the engine cannot draw is named in `warnings`,
never dropped silently); the mesh data a material reads (UV maps by name, colour and generic
attributes, the tangents of a normal map's UV map, generated coordinates) is extracted with the
mesh (`MeshData`) and laid into the vertex buffers per material (gpu_scene.mesh_batches). Nothing
here raises for a scene the user can build.

Lights are converted to Cycles' units (see LIGHT_UNITS below) with every setting Cycles applies
to the strength (`light_strength`: temperature, exposure, Normalize; the Emission node's values),
negative lamps subtracting as in Cycles and non-finite ones reported and left out, the settings
the engine cannot draw named in warnings, so a plain scene renders like Cycles with direct light
only, with no exposure of ours: the Firmament rig already multiplies its exposure into every
light and the sky, and Blender's view transform applies the scene's Exposure / Look to both
engines alike.
"""
import dataclasses
import itertools
import math
import os

import numpy as np

from ...core import ao as core_ao
from ...core import clusters
from ...core import fog as core_fog
from ...core import ies as ies_mod
from ...core import lights as lights_mod
from ...core import primitives
from ...core import probe_grid
from ...core import reflection_probe as core_reflection
from ...core import sh as sh_mod
from ...core import uv_atlas
from .. import fog_volumes
from .node_compiler import BAKE_UV

# Cycles' lamp conventions (Blender 5.3; intern/cycles/scene/light.cpp, kernel/light/*.h):
#  sun:   strength S [W/m^2] is the irradiance on a surface facing it (any angle).
#  point: power P [W] -> radiant intensity I = P / (4 pi) W/sr: irradiance P cos / (4 pi d^2); with
#         a radius r and "Soft Falloff" (the default) P cos / (4 pi (d^2 + r^2)).
#  spot:  the point lamp's intensity (not concentrated into the cone) times
#         smoothstep((cos - cos_half) / ((1 - cos_half) blend)).
#  area:  a one-sided Lambertian emitter of power P: intensity (P / pi) cos(theta) about its normal
#         (approximated as a point at its centre).
#  IES:   the IES node's value (candela x 4 pi / 177.83) multiplies the intensity.
# A white Lambert surface shows E / pi. The unit constants and kinds are core.lights' (one place).

KIND_POINT, KIND_SPOT, KIND_AREA, KIND_SUN = lights_mod.POINT, lights_mod.SPOT, lights_mod.AREA, lights_mod.SUN


@dataclasses.dataclass
class MeshData:
    positions: np.ndarray          # (3 T, 3) float32 corner positions, object space
    normals: np.ndarray            # (3 T, 3) float32 corner normals
    uvs: np.ndarray                # (3 T, 2) float32 the render-active UV map (zeros without one)
    ranges: dict                   # material slot index -> (first corner, corner count)
    bounds: tuple                  # (min xyz, max xyz) object space
    uv_maps: dict = dataclasses.field(default_factory=dict)     # UV map name -> (3 T, 2) float32
    attributes: dict = dataclasses.field(default_factory=dict)  # name ("" = render colour) -> (3 T, 4) float32
    tangents: dict = dataclasses.field(default_factory=dict)    # UV map name ("" = render-active) -> (3 T, 4)
    generated: np.ndarray = None   # (3 T, 3) float32 generated (texture-space) coordinates
    wanted: frozenset = frozenset()  # the (kind, name) pairs extracted beyond the UV maps
    bake_uv_name: str = ""         # the UV map node bakes lie over ("": core.uv_atlas's polygon atlas)
    polygon_count: int = 0
    bake_digest: str = None        # node_bake.mesh_digest, kept once computed

    def covers(self, wanted):
        return set(wanted) <= set(self.wanted)


@dataclasses.dataclass
class MaterialData:
    name: str
    program: object = None          # node_compiler.Program (the generated GLSL, values, images)
    blended: bool = False           # EEVEE's "Blended" render method or transmission: forward pass
    alpha_clip: bool = False        # a non-constant or < 1 opacity in the deferred pass (cut at 0.5)
    backface_culling: bool = False
    volume_only: bool = False       # a Volume shader and no Surface: no surface to draw (Cycles, EEVEE)
    emissive: bool = False          # an Emission (or Principled emission) that may shine (material_emits)

    @property
    def forward(self):
        return self.blended

    @property
    def uses_alpha(self):
        return self.program is not None and self.program.uses_alpha


@dataclasses.dataclass
class Instance:
    mesh_key: tuple
    matrix: np.ndarray             # (4, 4) float64 object to world
    materials: list                # material name per slot (None: the default material)
    cast_shadows: bool = True
    name: str = ""
    mirrored: bool = dataclasses.field(init=False, default=False)  # det(matrix) < 0 (negative scale): the triangles' winding is reversed
    # what Cycles' Object Info / Attribute (Instancer) nodes read, per instance
    random_id: int = 0             # DepsgraphObjectInstance.random_id (Object Info > Random)
    persistent_id: tuple = ()      # the instance's id path (stable across frames)
    color: tuple = (1.0, 1.0, 1.0, 1.0)   # Object.color (Object Info > Color)
    pass_index: int = 0            # Object.pass_index
    instancer: str = ""            # the instancing object's name ("" for an object of the scene)
    uv: tuple = (0.0, 0.0)         # the instancer's UV / orco at the instance (particles, faces)
    orco: tuple = (0.0, 0.0, 0.0)
    attributes: dict = dataclasses.field(default_factory=dict)  # Geometry Nodes instance attributes

    def __post_init__(self):
        self.mirrored = bool(np.linalg.det(np.asarray(self.matrix)[:3, :3]) < 0.0)

    @property
    def object_info(self):
        """(Random, Color r, g, b) of Cycles' Object Info node for this instance: the draw packs them
        into u_model's bottom row (gpu_scene.model_uniform)."""
        from ...core.shader_nodes import object_random
        rnd = object_random(self.name, self.random_id if self.instancer else None)
        return (rnd,) + tuple(float(x) for x in tuple(self.color)[:3])


@dataclasses.dataclass
class LightData:
    name: str
    kind: int
    position: np.ndarray           # world
    direction: np.ndarray          # the way the light points (its local -Z) in world space
    color: np.ndarray              # RGB: intensity [W/sr, Cycles units] or, for suns, irradiance
    spot_cos_half: float = -2.0    # cosine of half the cone angle (spots)
    spot_smooth: float = 0.0       # Cycles' spot_smooth = (1 - cos_half) * blend
    radius: float = 0.0            # Blender's shadow_soft_size / sun angle (unused by the shading)
    cast_shadows: bool = True
    ies: object = None             # core.ies.IESProfile
    matrix: np.ndarray = None      # light object matrix (orthonormalised), for IES axes
    cutoff: float = 0.0            # EEVEE custom distance if set (0: from the intensity)
    soft_falloff: bool = True      # Blender's use_soft_falloff: 1 / (d^2 + r^2)
    rig_lamp: bool = False         # the Firmament sun or moon (probe bakes leave them out of the local light)


@dataclasses.dataclass
class CameraData:
    view: np.ndarray               # world -> view (4, 4)
    proj: np.ndarray               # view -> clip (4, 4), OpenGL
    near: float
    far: float
    ortho: bool
    position: np.ndarray


@dataclasses.dataclass
class Environment:
    """The Firmament world of the frame, from the evaluation the frame handler made
    (addon.evaluation.current): None fields when the scene's world is not the rig's."""
    sky_frame: object = None       # core.sky.SkyFrame (exposure applied), or None
    luts: object = None            # core.sky_lut.SkyLuts the frame was made for
    star_image: object = None      # the star map (bpy image, core.stars.star_map x STAR_MAP_SCALE)
    params: dict = None            # weather parameters (core units) at this frame
    wind_offset: dict = None       # {"clouds": (east, north), "ground": ...} metres (core.wind)
    hour: float = 12.0
    ev: float = 0.0                # exposure value in use
    aerial: bool = False           # the rig's Aerial Perspective is on (the engine applies the talk's)
    ap_table: object = None        # core.aerial's packed table (data/sky_ap.exr)
    clouds: object = None          # core.clouds.CloudParams of the frame (None: no clouds drawn)
    cloud_lights: tuple = ((), ())  # ([unit directions], [exposed irradiance RGB]) lighting the clouds
    cloud_ambient: tuple = None    # (sky above, ground below) exposed radiance RGB (addon.clouds.ambient)
    far_fog: tuple = None          # (core.far_fog.FarFogParams, L_c RGB exposed) (addon.far_fog.state), None: off


@dataclasses.dataclass
class SceneData:
    meshes: dict
    instances: list
    materials: dict
    lights: list
    camera: CameraData = None
    sky_sh: np.ndarray = None      # (9, 3) radiance SH of a constant world (None: the Firmament sky's is sky_env's)
    environment: Environment = dataclasses.field(default_factory=Environment)
    warnings: list = dataclasses.field(default_factory=list)
    probe_grids: list = dataclasses.field(default_factory=list)   # core.probe_grid.ProbeGrid, baked and current
    reflection_probes: list = dataclasses.field(default_factory=list)   # addon.reflection_probes.engine_probe dicts
    ao_spheres: np.ndarray = None  # (N, 5) world centre, radius, strength: objects' AO spheres, sanitised (core.ao)
    fog_volumes: np.ndarray = None  # (N, 5, 4) the fog volumes' boxes (core.fog.pack_volumes), None before a sync
    version: int = 0               # a new number for every sync: the pipeline's caches key on it


def np_matrix(m):
    return np.array([list(row) for row in m], np.float64)


# --------------------------------------------------------------------------------------------
# Meshes
# --------------------------------------------------------------------------------------------

def mesh_key(obj, instance_object=None):
    """One key per distinct evaluated geometry, the way Cycles keys it (blender/object.cpp): an
    object's own geometry by its mesh when nothing modified it (objects sharing a mesh share it),
    else by the object (modifiers and geometry nodes made it); geometry an instancer made - a
    Geometry Nodes instance, whose depsgraph object is the owner with the instance's data - by
    that data (`instance_object`: the DepsgraphObjectInstance's instance_object, whose data is the
    owner's own), so every instanced geometry is drawn as itself."""
    orig = obj.original
    data = obj.data
    if instance_object is not None and data is not None and data != instance_object.data:
        return ("DATA", orig.name, int(data.session_uid))
    if obj.type == "MESH" and not len(orig.modifiers) and data is not None:
        return ("MESH", data.original.name if data.original else data.name)
    return ("OBJECT", orig.name)


def _corner_values(attr, loop_vert, corners, tri_poly):
    """A mesh attribute per kept corner, (len(corners), 4) float32 (1 in w where it has no alpha);
    tri_poly: the kept triangles' polygons (FACE domain)."""
    kind = {"FLOAT": ("value", 1), "INT": ("value", 1), "BOOLEAN": ("value", 1), "INT8": ("value", 1),
            "FLOAT_VECTOR": ("vector", 3), "FLOAT2": ("vector", 2), "INT32_2D": ("value", 2),
            "FLOAT_COLOR": ("color", 4), "BYTE_COLOR": ("color", 4)}.get(attr.data_type)
    if kind is None or attr.domain not in ("POINT", "CORNER", "FACE"):
        return None
    prop, comps = kind
    n = len(attr.data)
    raw = np.empty(n * comps, np.float64 if attr.data_type != "BOOLEAN" else np.bool_)
    try:
        attr.data.foreach_get(prop, raw)
    except (TypeError, RuntimeError, AttributeError):
        return None
    raw = raw.astype(np.float32).reshape(n, comps)
    if attr.domain == "POINT":
        per = raw[loop_vert[corners]]
    elif attr.domain == "CORNER":
        per = raw[corners]
    else:
        per = raw[np.repeat(tri_poly, 3)]
    out = np.zeros((len(corners), 4), np.float32)
    out[:, 3] = 1.0
    if comps == 1:
        out[:, :3] = per
    else:
        out[:, :comps] = per
    return out


def extract_mesh(mesh, wanted=frozenset()):
    """Triangulated corner arrays of a bpy Mesh (or None for an empty / degenerate mesh). `wanted`:
    ("attr", name) and ("tangent", uv name) pairs the materials read (name "" = the render-active
    colour attribute / UV map)."""
    mesh.calc_loop_triangles()
    n_tri = len(mesh.loop_triangles)
    if n_tri == 0:
        return None
    tri_loops = np.empty(n_tri * 3, np.int32)
    mesh.loop_triangles.foreach_get("loops", tri_loops)
    tri_mat = np.empty(n_tri, np.int32)
    mesh.loop_triangles.foreach_get("material_index", tri_mat)
    tri_poly = np.empty(n_tri, np.int32)
    mesh.loop_triangles.foreach_get("polygon_index", tri_poly)
    n_loops = len(mesh.loops)
    loop_vert = np.empty(n_loops, np.int32)
    mesh.loops.foreach_get("vertex_index", loop_vert)
    co = np.empty(len(mesh.vertices) * 3, np.float32)
    mesh.vertices.foreach_get("co", co)
    co = co.reshape(-1, 3)
    nrm = np.empty(n_loops * 3, np.float32)
    mesh.corner_normals.foreach_get("vector", nrm)
    nrm = nrm.reshape(-1, 3)
    pos = co[loop_vert[tri_loops]].reshape(n_tri, 3, 3)
    # degenerate (zero-area or non-finite) triangles are dropped
    ok = np.isfinite(pos).all(axis=(1, 2))
    area = np.linalg.norm(np.cross(pos[:, 1] - pos[:, 0], pos[:, 2] - pos[:, 0]), axis=1)
    ok &= area > 1e-20
    if not ok.any():
        return None
    order = np.argsort(tri_mat[ok], kind="stable")
    keep = np.flatnonzero(ok)[order]
    corners = tri_loops.reshape(n_tri, 3)[keep].ravel()
    mats = tri_mat[keep]
    positions = co[loop_vert[corners]]
    ranges = {}
    slots, first, counts = np.unique(mats, return_index=True, return_counts=True)
    for s_, f, c in zip(slots, first, counts):
        ranges[int(s_)] = (int(f) * 3, int(c) * 3)
    normals = nrm[corners]
    bad = ~np.isfinite(normals).all(axis=1)
    normals[bad] = (0.0, 0.0, 1.0)
    uv_maps = {}
    for layer in mesh.uv_layers:
        uv = np.empty(n_loops * 2, np.float32)
        layer.uv.foreach_get("vector", uv)
        uv_maps[layer.name] = np.ascontiguousarray(uv.reshape(-1, 2)[corners])
    # Cycles' default UV map: the render-active one (else the first)
    render_uv = next((l.name for l in mesh.uv_layers if l.active_render), next(iter(uv_maps), None))
    uvs = uv_maps[render_uv] if render_uv is not None else np.zeros((len(corners), 2), np.float32)
    # the UVs Cycles bakes unsupported nodes over (addon/node_bake.py): the render-active map, or
    # for a mesh without one a polygon atlas that the bake's temporary mesh gets too
    uv_maps[BAKE_UV] = uvs if render_uv is not None else atlas_loop_uvs(mesh)[corners]
    attributes = {}
    tangents = {}
    for kind, name in wanted:
        if kind == "attr":
            attributes[name] = _named_attribute(mesh, name, uv_maps, loop_vert, corners, keep, tri_poly)
        elif kind == "tangent":
            tangents[name] = _tangents(mesh, name or render_uv, corners)
    loc = np.asarray(mesh.texspace_location, np.float32)
    size = np.asarray(mesh.texspace_size, np.float32)
    size = np.where(np.abs(size) > 1e-12, size, 1.0)
    generated = (positions - (loc - size)) / (2.0 * size)
    return MeshData(positions=np.ascontiguousarray(positions), normals=np.ascontiguousarray(normals),
                    uvs=np.ascontiguousarray(uvs), ranges=ranges,
                    bounds=(positions.min(axis=0), positions.max(axis=0)), uv_maps=uv_maps,
                    attributes=attributes, tangents=tangents,
                    generated=np.ascontiguousarray(generated, np.float32), wanted=frozenset(wanted),
                    bake_uv_name=render_uv or "", polygon_count=len(mesh.polygons))


def atlas_loop_uvs(mesh):
    """core.uv_atlas's polygon atlas per loop of a bpy Mesh, (loops, 2) float32."""
    n_loops, n_poly = len(mesh.loops), len(mesh.polygons)
    loop_vert = np.empty(n_loops, np.int32)
    mesh.loops.foreach_get("vertex_index", loop_vert)
    co = np.empty(len(mesh.vertices) * 3, np.float32)
    mesh.vertices.foreach_get("co", co)
    start = np.empty(n_poly, np.int32)
    total = np.empty(n_poly, np.int32)
    mesh.polygons.foreach_get("loop_start", start)
    mesh.polygons.foreach_get("loop_total", total)
    loop_poly = np.zeros(n_loops, np.int64)
    loop_poly[np.repeat(start, total) + (np.arange(total.sum()) - np.repeat(np.cumsum(total) - total, total))] = \
        np.repeat(np.arange(n_poly), total)
    normals = np.empty(n_poly * 3, np.float32)
    mesh.polygon_normals.foreach_get("vector", normals)
    return uv_atlas.polygon_atlas(co.reshape(-1, 3)[loop_vert], loop_poly, normals.reshape(-1, 3))


def _named_attribute(mesh, name, uv_maps, loop_vert, corners, keep, tri_poly):
    """A colour / generic attribute (or a UV map named like one) per corner, (3 T, 4); None if the
    mesh has no such attribute (it reads as 0, as in Cycles)."""
    if not name:
        ca = mesh.color_attributes
        idx = getattr(ca, "render_color_index", -1)
        if idx is None or idx < 0 or idx >= len(ca):
            return None
        attr = ca[idx]
    else:
        attr = mesh.attributes.get(name)
        if attr is None:
            if name in uv_maps:
                uv = uv_maps[name]
                return np.concatenate([uv, np.zeros((len(uv), 1), np.float32), np.ones((len(uv), 1), np.float32)], 1)
            return None
    return _corner_values(attr, loop_vert, corners, tri_poly[keep])


def _tangents(mesh, uv_name, corners):
    """MikkTSpace tangents (xyz, bitangent sign) of a UV map per corner, or None where Blender cannot
    make them (no such map; n-gons): the shader then uses the cotangent frame."""
    if not uv_name or mesh.uv_layers.get(uv_name) is None:
        return None
    try:
        mesh.calc_tangents(uvmap=uv_name)
    except RuntimeError:
        return None
    n = len(mesh.loops)
    t = np.empty(n * 3, np.float32)
    sign = np.empty(n, np.float32)
    mesh.loops.foreach_get("tangent", t)
    mesh.loops.foreach_get("bitangent_sign", sign)
    try:
        mesh.free_tangents()
    except (RuntimeError, AttributeError):
        pass
    out = np.concatenate([t.reshape(-1, 3), sign[:, None]], 1)[corners]
    return np.ascontiguousarray(out, np.float32)


def mesh_of_object(obj, wanted=frozenset(), warnings=None):
    """MeshData of an evaluated object: meshes, curves, text... through to_mesh; hair curves
    (Curves) as tubes and point clouds as spheres (core.primitives), the shapes Cycles draws.
    `wanted`: the mesh data its materials read (extract_mesh)."""
    if obj.type == "MESH":
        return extract_mesh(obj.data, wanted)
    if obj.type == "CURVES":
        return curves_mesh(obj.data, warnings)
    if obj.type == "POINTCLOUD":
        return pointcloud_mesh(obj.data, warnings)
    try:
        mesh = obj.to_mesh()
    except RuntimeError:
        return None
    try:
        return extract_mesh(mesh, wanted) if mesh is not None else None
    finally:
        obj.to_mesh_clear()


def _attribute_array(attributes, name, domain, width, count):
    """A float attribute of `domain` as (count, width) float32, or None."""
    attr = attributes.get(name)
    if attr is None or attr.domain != domain or len(attr.data) != count:
        return None
    prop = {"FLOAT": "value", "INT": "value", "FLOAT_VECTOR": "vector", "FLOAT_COLOR": "color",
            "FLOAT2": "vector"}.get(attr.data_type)
    if prop is None:
        return None
    n = {"value": 1, "vector": 3 if attr.data_type == "FLOAT_VECTOR" else 2, "color": 4}[prop]
    out = np.empty(count * n, np.float32 if attr.data_type != "INT" else np.int32)
    attr.data.foreach_get(prop, out)
    out = out.reshape(count, n).astype(np.float32)
    return out[:, :width]


def _mesh_from_triangles(positions, normals, slots):
    """MeshData from triangle corners (3T, 3) and a material slot per triangle (T,)."""
    if len(positions) == 0:
        return None
    order = np.argsort(slots, kind="stable")
    corners = (order[:, None] * 3 + np.arange(3)).ravel()
    positions = np.ascontiguousarray(positions[corners], np.float32)
    normals = np.ascontiguousarray(normals[corners], np.float32)
    ranges = {}
    values, first, counts = np.unique(slots[order], return_index=True, return_counts=True)
    for v, f, c in zip(values, first, counts):
        ranges[int(v)] = (int(f) * 3, int(c) * 3)
    return MeshData(positions=positions, normals=normals, uvs=np.zeros((len(positions), 2), np.float32),
                    ranges=ranges, bounds=(positions.min(axis=0), positions.max(axis=0)))


def curves_mesh(curves, warnings=None):
    """Hair curves (a Curves data-block) as polyline tubes through their points with their
    `radius` attribute (Cycles' 3D curves; a missing radius is Blender's default 0.01)."""
    n_points, n_curves = len(curves.points), len(curves.curves)
    if n_points == 0 or n_curves == 0:
        return None
    pos = np.empty(n_points * 3, np.float32)
    curves.position_data.foreach_get("vector", pos)
    offsets = np.empty(n_curves + 1, np.int32)
    curves.curve_offset_data.foreach_get("value", offsets)
    radius = _attribute_array(curves.attributes, "radius", "POINT", 1, n_points)
    radius = np.full(n_points, primitives.DEFAULT_CURVE_RADIUS, np.float32) if radius is None else radius[:, 0]
    mat = _attribute_array(curves.attributes, "material_index", "CURVE", 1, n_curves)
    positions, normals, curve_of_tri = primitives.tube_mesh(pos.reshape(-1, 3), radius, offsets)
    slots = np.zeros(len(curve_of_tri), np.int32) if mat is None else mat[curve_of_tri, 0].astype(np.int32)
    return _mesh_from_triangles(positions, normals, slots)


def pointcloud_mesh(cloud, warnings=None):
    """A point cloud as spheres (Cycles draws its points as spheres of their `radius`)."""
    n = len(cloud.points)
    if n == 0:
        return None
    pos = np.empty(n * 3, np.float32)
    cloud.attributes["position"].data.foreach_get("vector", pos)
    radius = _attribute_array(cloud.attributes, "radius", "POINT", 1, n)
    radius = np.full(n, primitives.DEFAULT_POINT_RADIUS, np.float32) if radius is None else radius[:, 0]
    mat = _attribute_array(cloud.attributes, "material_index", "POINT", 1, n)
    level = 1 if n <= primitives.SPHERE_FINE_LIMIT else 0
    if level == 0 and warnings is not None:
        warnings.append(f"point cloud '{cloud.name}': {n} points drawn as icosahedra (over "
                        f"{primitives.SPHERE_FINE_LIMIT}: coarser spheres)")
    positions, normals, point_of_tri = primitives.sphere_mesh(pos.reshape(-1, 3), radius, level)
    slots = np.zeros(len(point_of_tri), np.int32) if mat is None else mat[point_of_tri, 0].astype(np.int32)
    return _mesh_from_triangles(positions, normals, slots)


GEOMETRY_TYPES = {"MESH", "CURVE", "SURFACE", "META", "FONT", "CURVES", "POINTCLOUD"}


class InstanceAttributes:
    """Per-instance values of a sync: the depsgraph instance's own (random id, persistent id, the
    instancer's UV and orco) and the object's (colour, pass index), and for a Geometry Nodes
    instance the instance-domain attributes of its owner's geometry (Store Named Attribute on
    Instance), read once per owner and matched to the instance by its index (persistent_id[1]),
    checked against the instance's transform; nested instances (an instancer inside a collection
    instance) get none."""

    SKIP = {"position", "instance_transform"}

    def __init__(self):
        self._owners = {}

    def _owner(self, owner):
        name = owner.original.name
        if name not in self._owners:
            entry = None
            try:
                import bpy
                geometry = bpy.types.GeometrySet.from_evaluated_object(owner)   # owns the point cloud
                cloud = geometry.instances_pointcloud()
            except (AttributeError, RuntimeError, TypeError):
                geometry = cloud = None
            if cloud is not None and len(cloud.points):
                n = len(cloud.points)
                xf = _attribute_matrices(cloud.attributes.get("instance_transform"), n)
                values = {}
                for attr in cloud.attributes:
                    if attr.name in self.SKIP or attr.name.startswith(".") or attr.domain != "POINT":
                        continue
                    arr = _attribute_array(cloud.attributes, attr.name, "POINT", 4, n)
                    if arr is not None:
                        values[attr.name] = arr
                if xf is not None and values:
                    entry = (np_matrix(owner.matrix_world), xf, values)
            self._owners[name] = entry
        return self._owners[name]

    def of(self, inst, key):
        obj = inst.object
        out = dict(random_id=int(inst.random_id), persistent_id=tuple(inst.persistent_id),
                   color=tuple(float(x) for x in obj.color), pass_index=int(obj.pass_index))
        if not inst.is_instance:
            return out
        out.update(instancer=inst.parent.name if inst.parent is not None else "",
                   uv=tuple(float(x) for x in inst.uv), orco=tuple(float(x) for x in inst.orco))
        owner = inst.instance_object
        if key[0] != "DATA" or inst.parent is None or owner is None or inst.parent != owner:
            return out
        entry = self._owner(owner)
        ids = out["persistent_id"]
        if entry is None or len(ids) < 2:
            return out
        world, xf, values = entry
        k = ids[1]
        if 0 <= k < len(xf) and np.allclose(world @ xf[k], np_matrix(inst.matrix_world), atol=1e-5):
            out["attributes"] = {name: tuple(float(x) for x in arr[k]) for name, arr in values.items()}
        return out


def _as_vec4(v):
    """A property value as Cycles' Attribute node reads it: (r, g, b, alpha), a number as grey."""
    if isinstance(v, (bool, int, float)):
        f = float(v)
        return (f, f, f, 1.0) if math.isfinite(f) else None
    try:
        vals = [float(x) for x in v]
    except (TypeError, ValueError):
        return None
    if not vals or len(vals) > 16 or not all(math.isfinite(x) for x in vals):
        return None
    if len(vals) == 1:
        return (vals[0], vals[0], vals[0], 1.0)
    return tuple((vals + [0.0, 0.0])[:3]) + ((vals[3],) if len(vals) >= 4 else (1.0,))


def _id_value(id_, name):
    """An ID's custom property `name`, else its RNA path `name`, as a 4-vector (None: neither)."""
    if id_ is None or not name:
        return None
    try:
        return _as_vec4(id_[name])
    except (KeyError, TypeError, AttributeError):
        pass
    try:
        return _as_vec4(id_.path_resolve(name))
    except (ValueError, TypeError, AttributeError, RuntimeError):
        return None


def instance_value(what, obj, inst, extra, depsgraph):
    """The 4-vector of a node_compiler object value for one instance: Object Info's Alpha and
    Object Index, the Attribute node's Object (the object, then its data), Instancer (a Geometry
    Nodes instance attribute, the instancer, then the object) and View Layer (the view layer, the
    scene, the world) lookups, as Blender's manual orders them; (0, 0, 0, 0) when nothing has it."""
    if what[0] == "object_alpha":
        a = float(tuple(obj.color)[3])
        return (a, a, a, 1.0)
    if what[0] == "object_index":
        f = float(obj.pass_index)
        return (f, f, f, 1.0)
    _, kind, name = what
    orig = obj.original
    if kind == "OBJECT":
        chain = [orig, getattr(orig, "data", None)]
    elif kind == "INSTANCER":
        attrs = extra.get("attributes") or {}
        if name in attrs:
            return tuple(float(x) for x in attrs[name])
        parent = inst.parent.original if inst.is_instance and inst.parent is not None else None
        chain = [parent, orig, getattr(orig, "data", None)]
    else:
        scene = depsgraph.scene
        chain = [depsgraph.view_layer, scene, scene.world]
    for id_ in chain:
        v = _id_value(id_, name)
        if v is not None:
            return v
    return (0.0, 0.0, 0.0, 0.0)


def _attribute_matrices(attr, count):
    """A FLOAT4X4 attribute as (count, 4, 4) row-major matrices, or None."""
    if attr is None or attr.data_type != "FLOAT4X4" or len(attr.data) != count:
        return None
    flat = np.empty(count * 16, np.float32)
    attr.data.foreach_get("value", flat)
    return flat.reshape(count, 4, 4).transpose(0, 2, 1).astype(np.float64)   # Blender stores columns


# --------------------------------------------------------------------------------------------
# Materials
# --------------------------------------------------------------------------------------------

def output_surface_node(tree):
    outputs = [n for n in tree.nodes if n.bl_idname == "ShaderNodeOutputMaterial"]
    if not outputs:
        return None
    active = [n for n in outputs if n.is_active_output and n.target in {"ALL", "EEVEE"}] or outputs
    sock = active[0].inputs.get("Surface")
    if sock is None or not sock.is_linked:
        return None
    link = sock.links[0]
    return link.from_node if link.is_valid else None


def output_has_volume(tree):
    outputs = [n for n in tree.nodes if n.bl_idname == "ShaderNodeOutputMaterial"]
    active = [n for n in outputs if n.is_active_output and n.target in {"ALL", "EEVEE"}] or outputs
    sock = active[0].inputs.get("Volume") if active else None
    return sock is not None and sock.is_linked


def image_problem(image):
    """Why an image cannot be sampled (None if it can)."""
    if image is None:
        return "no image"
    if image.source == "FILE" and not image.packed_file:
        path = bpy_abspath(image.filepath_raw or image.filepath)
        if not path or not os.path.exists(path):
            return f"missing file {image.filepath!r}"
    if image.size[0] == 0 or image.size[1] == 0:
        return "image has no pixels"
    return None


def bpy_abspath(path):
    import bpy
    return bpy.path.abspath(path) if path else ""


def material_emits(tree, depth=0):
    """Whether a node tree has an emission that may shine: an Emission node or a Principled BSDF's
    emission whose strength and colour are linked or not zero (in its groups too)."""
    if tree is None or depth > 8:
        return False
    for node in tree.nodes:
        if node.mute:
            continue
        if node.bl_idname in ("ShaderNodeEmission", "ShaderNodeBsdfPrincipled"):
            pre = "" if node.bl_idname == "ShaderNodeEmission" else "Emission "
            s, c = node.inputs.get(pre + "Strength"), node.inputs.get(pre + "Color")
            if s is None or c is None:
                continue
            if (s.is_linked or s.default_value != 0.0) and (c.is_linked or any(tuple(c.default_value)[:3])):
                return True
        elif node.bl_idname == "ShaderNodeGroup" and material_emits(node.node_tree, depth + 1):
            return True
    return False


def emitters_lighting_nothing(instances, meshes, materials, grids):
    """Names of the objects with an emissive material outside every probe grid with local light:
    the engine draws their emission, but their light reaches other surfaces only through such a
    grid's bake (issue 14 item 5: they are "direct-only")."""
    emissive = {name for name, m in materials.items() if m.emissive}
    if not emissive:
        return []
    lit_by = [g for g in grids if g.local is not None]
    out = []
    listed = set()
    for inst in instances:
        if inst.name in listed or emissive.isdisjoint(inst.materials):
            continue
        mesh = meshes.get(inst.mesh_key)
        if mesh is None:
            continue
        lo, hi = np.asarray(mesh.bounds[0], float), np.asarray(mesh.bounds[1], float)
        corners = np.array([[x, y, z, 1.0] for x in (lo[0], hi[0]) for y in (lo[1], hi[1]) for z in (lo[2], hi[2])])
        world = (corners @ np.asarray(inst.matrix, float).T)[:, :3]

        def overlaps(g):            # the emitter's box meets the grid's box
            q = probe_grid.grid_local(g, world)
            return bool(np.all(q.min(0) <= 1.0 + 1e-6) and np.all(q.max(0) >= -1.0 - 1e-6))
        if not any(overlaps(g) for g in lit_by):
            out.append(inst.name)
            listed.add(inst.name)
    return out


def material_data(mat, warnings):
    """MaterialData for a bpy Material: its node tree compiled (node_compiler); warnings get one
    line per thing the engine cannot draw."""
    from . import node_compiler
    out = MaterialData(name=mat.name)
    out.backface_culling = bool(getattr(mat, "use_backface_culling", False))
    tree = mat.node_tree
    if tree is not None and output_surface_node(tree) is None and output_has_volume(tree):
        out.volume_only = True              # e.g. the rig's box of air: the engine draws no surface
        return out
    try:
        prog = node_compiler.compile_material(mat)
    except Exception as exc:   # noqa: BLE001 - a tree the compiler does not understand draws grey, reported
        warnings.append(f"material '{mat.name}': its node tree could not be compiled ({exc}); drawn grey")
        prog = node_compiler.default_program()
    warnings.extend(prog.warnings)
    out.emissive = material_emits(tree)
    out.program = prog
    out.blended = getattr(mat, "surface_render_method", "DITHERED") == "BLENDED" or prog.blended
    out.alpha_clip = prog.uses_alpha and not out.blended
    return out


def _values_variant(materials, base, values):
    """The name of `base` with its per-instance value slots set to `values` (made once per distinct
    set of values: instances that agree share a shader binding)."""
    import copy
    name = f"{base.name}\x1e" + ",".join(f"{x:.9g}" for v in values for x in v)
    if name not in materials:
        prog = copy.copy(base.program)
        prog.values = np.array(base.program.values, np.float32, copy=True)
        for (slot, _), v in zip(base.program.object_values, values):
            prog.values[slot] = v
        materials[name] = dataclasses.replace(base, name=name, program=prog)
    return name


def material_wants(mat_data):
    """The (kind, name) mesh data a material's program reads beyond positions, normals, UV maps."""
    prog = mat_data.program if mat_data is not None else None
    if prog is None:
        return set()
    wanted = {("attr", n) for n in prog.attr_names}
    if prog.tangent_uv is not None:
        wanted.add(("tangent", prog.tangent_uv))
    return wanted


# --------------------------------------------------------------------------------------------
# Lights
# --------------------------------------------------------------------------------------------

def light_ies(light, warnings):
    """The IES profile of a light's IES Texture node (internal text or file), or None."""
    tree = light.node_tree
    if tree is None:
        return None
    for node in tree.nodes:
        if node.bl_idname != "ShaderNodeTexIES":
            continue
        try:
            if node.mode == "INTERNAL":
                if node.ies is None:
                    warnings.append(f"light '{light.name}': IES node has no text block; ignored")
                    return None
                return ies_mod.parse_ies(node.ies.as_string(), name=node.ies.name)
            path = bpy_abspath(node.filepath)
            return ies_mod.load_ies(path)
        except (OSError, ValueError) as exc:
            warnings.append(f"light '{light.name}': IES profile unreadable ({exc}); drawn without it")
            return None
    return None


def light_strength(light):
    """Cycles' light strength (blender/light.cpp): colour x the blackbody colour of its temperature
    (Light.use_temperature; temperature_color is Blender's own blackbody, luminance 1) x energy x
    2^exposure, and without Normalize (Light.normalize off) x the emitter's area, as Cycles scales
    an unnormalised lamp (scene/light.cpp invarea; measured in Cycles 5.3): a sphere lamp's 4 pi r^2,
    an area lamp's area, a sun's pi sin^2(angle / 2)."""
    color = np.array(light.color[:3], np.float64)
    if getattr(light, "use_temperature", False):
        color = color * np.array(light.temperature_color[:3], np.float64)
    strength = color * float(light.energy) * 2.0 ** float(getattr(light, "exposure", 0.0))
    if not getattr(light, "normalize", True):
        kind = light.type
        if kind in ("POINT", "SPOT"):
            r = float(light.shadow_soft_size)
            area = 4.0 * math.pi * r * r if r > 0.0 else 1.0
        elif kind == "AREA":
            sx = float(light.size)
            sy = float(light.size_y) if light.shape in ("RECTANGLE", "ELLIPSE") else sx
            area = sx * sy * (math.pi / 4.0 if light.shape in ("DISK", "ELLIPSE") else 1.0)
        else:
            half = 0.5 * float(light.angle)
            area = math.pi * math.sin(half) ** 2 if half > 0.0 else 1.0
        strength = strength * area
    return strength


# Blender 5.3 light settings the engine does not draw, with the value that means "as drawn"
UNDRAWN_LIGHT_SETTINGS = (
    ("diffuse_factor", 1.0, "its diffuse factor"),
    ("specular_factor", 1.0, "its specular factor"),
    ("transmission_factor", 1.0, "its transmission factor"),
    ("volume_factor", 1.0, "its volume factor"),
)


def _light_warnings(obj, light, warnings):
    """One line for each setting of the light the engine cannot represent."""
    ignored = [text for attr, drawn, text in UNDRAWN_LIGHT_SETTINGS
               if abs(float(getattr(light, attr, drawn)) - drawn) > 1e-6]
    if light.type == "SPOT" and getattr(light, "use_square", False):
        ignored.append("a square spot cone (drawn round)")
    if light.type == "AREA" and float(getattr(light, "spread", math.pi)) < math.pi - 1e-4:
        ignored.append("its spread (drawn as a full hemisphere)")
    tree = light.node_tree
    if tree is not None:
        for node in tree.nodes:
            if node.bl_idname in ("ShaderNodeOutputLight", "ShaderNodeEmission", "ShaderNodeTexIES",
                                  "NodeReroute", "NodeFrame"):
                continue
            if any(o.is_linked for o in node.outputs):
                ignored.append(f"node '{node.name}' ({node.bl_idname})")
    if ignored:
        warnings.append(f"light '{obj.name}': {', '.join(ignored)} not drawn by the engine")


def _emission_factor(light):
    """The colour x strength of the Emission node of a light's node tree, where they are values
    (Cycles multiplies them in); an IES texture into Strength replaces it (light_ies)."""
    tree = light.node_tree
    if tree is None:
        return np.ones(3)
    for node in tree.nodes:
        if node.bl_idname == "ShaderNodeEmission" and node.outputs[0].is_linked:
            col, strength = node.inputs["Color"], node.inputs["Strength"]
            f = np.ones(3) if col.is_linked else np.array(col.default_value[:3], np.float64)
            if not strength.is_linked:
                f = f * float(strength.default_value)
            return f
    return np.ones(3)


def light_data(obj, matrix, warnings):
    """LightData in Cycles' units (LIGHT_UNITS above), or None. A lamp with a non-finite value
    (NaN or infinite energy, colour, exposure, transform) is reported and left out (Cycles 5.3
    renders the whole image black for a NaN or infinite energy, the channel black for a NaN
    colour channel: measured); a negative energy or colour subtracts light, as it does in Cycles
    (measured), with a warning."""
    light = obj.data
    m = np_matrix(matrix)
    if not np.isfinite(m).all():
        warnings.append(f"light '{obj.name}': its transform is not finite; not drawn")
        return None
    axes = m[:3, :3] / np.maximum(np.linalg.norm(m[:3, :3], axis=0), 1e-12)
    ortho = np.eye(4)
    ortho[:3, :3] = axes
    ortho[:3, 3] = m[:3, 3]
    direction = -axes[:, 2]
    _light_warnings(obj, light, warnings)
    with np.errstate(all="ignore"):
        strength = light_strength(light) * _emission_factor(light)
    if not np.isfinite(strength).all():
        values = ", ".join(f"{name} {float(getattr(light, name, 0.0))!r}" for name in ("energy", "exposure"))
        warnings.append(f"light '{obj.name}': its strength is not finite ({values}, colour "
                        f"{tuple(round(float(x), 4) for x in light.color)}); left out (Cycles renders the "
                        "image, or its channel, black)")
        return None
    if (strength < 0.0).any():
        warnings.append(f"light '{obj.name}': negative strength {tuple(round(float(x), 4) for x in strength)} "
                        "subtracts light, as in Cycles")
    kind_name = light.type
    radius = float(getattr(light, "shadow_soft_size", 0.0))
    common = dict(name=obj.name, position=m[:3, 3].copy(), direction=direction, matrix=ortho,
                  cast_shadows=bool(getattr(light, "use_shadow", True)),
                  radius=radius if math.isfinite(radius) else 0.0,
                  soft_falloff=bool(getattr(light, "use_soft_falloff", True)))
    if getattr(light, "use_custom_distance", False) and math.isfinite(float(light.cutoff_distance)):
        common["cutoff"] = float(light.cutoff_distance)
    ld = _light_of_kind(light, kind_name, strength, common, warnings)
    if ld is None:
        warnings.append(f"light '{obj.name}': type {kind_name} not supported")
        return None
    shape = (ld.spot_cos_half, ld.spot_smooth, ld.radius, ld.cutoff)
    if not (np.isfinite(shape).all() and np.isfinite(ld.direction).all()):
        warnings.append(f"light '{obj.name}': a setting is not finite (cone, blend, radius, distance "
                        f"{tuple(float(x) for x in shape)}); left out")
        return None
    return ld


def _light_of_kind(light, kind_name, strength, common, warnings):
    if kind_name == "SUN":
        common["radius"] = float(light.angle)
        return LightData(kind=KIND_SUN, color=strength, **common)
    ies = light_ies(light, warnings)
    intensity = strength * lights_mod.POINT_INTENSITY_PER_WATT
    if kind_name == "POINT":
        return LightData(kind=KIND_POINT, color=intensity, ies=ies, **common)
    if kind_name == "SPOT":
        cos_half = math.cos(float(light.spot_size) * 0.5)
        return LightData(kind=KIND_SPOT, color=intensity, spot_cos_half=cos_half,
                         spot_smooth=(1.0 - cos_half) * float(light.spot_blend), ies=ies, **common)
    if kind_name == "AREA":
        return LightData(kind=KIND_AREA, color=strength * lights_mod.AREA_INTENSITY_PER_WATT, ies=ies, **common)
    return None


# --------------------------------------------------------------------------------------------
# Camera and world
# --------------------------------------------------------------------------------------------

def shift_x_ndc(cam_data, shift, width, height, aspect_x=1.0, aspect_y=1.0):
    """A horizontal camera shift (Blender's units: the fitted sensor side) in NDC x, as Blender's
    viewplane applies it (BKE_camera_params_compute_viewplane: shift x viewfac pixels, viewfac the
    fitted side: width, or height x aspect_y / aspect_x)."""
    fit = cam_data.sensor_fit
    if fit == "AUTO":
        fit = "HORIZONTAL" if aspect_x * width >= aspect_y * height else "VERTICAL"
    viewfac = width if fit == "HORIZONTAL" else (aspect_y / aspect_x) * height
    return 2.0 * shift * viewfac / width


def crop_projection(proj, region, width, height):
    """The projection of the `region` (x0, y0, w, h pixels, y up) of a width x height frame as a
    frame of its own: NDC of the region scaled to [-1, 1] (EEVEE's projection_crop_matrix)."""
    x0, y0, w, h = region
    lo = np.array([2.0 * x0 / width - 1.0, 2.0 * y0 / height - 1.0])
    hi = np.array([2.0 * (x0 + w) / width - 1.0, 2.0 * (y0 + h) / height - 1.0])
    scale = 2.0 / (hi - lo)
    crop = np.eye(4)
    crop[0, 0], crop[1, 1] = scale
    crop[0, 3], crop[1, 3] = -0.5 * (lo + hi) * scale
    return crop @ proj


def camera_from_object(cam_obj, depsgraph, width, height, scale_x=1.0, scale_y=1.0, matrix=None, shift_x=None,
                       region=None):
    """The final render's camera for a width x height frame with pixel aspect scale_x : scale_y.
    A multiview eye passes its own `matrix` (RenderEngine.camera_model_matrix) and `shift_x`
    (camera_shift_x); a border render its `region` (x0, y0, w, h) of the frame."""
    data = cam_obj.data
    proj = np_matrix(cam_obj.calc_matrix_camera(depsgraph, x=width, y=height, scale_x=scale_x, scale_y=scale_y))
    if shift_x is not None and shift_x != data.shift_x:
        d = shift_x_ndc(data, float(shift_x) - float(data.shift_x), width, height, scale_x, scale_y)
        if data.type == "ORTHO":
            proj[0, 3] -= d
        else:
            proj[0, 2] += d
    if region is not None and tuple(region) != (0, 0, width, height):
        proj = crop_projection(proj, region, width, height)
    mw = np_matrix(matrix if matrix is not None else cam_obj.matrix_world)
    axes = mw[:3, :3] / np.maximum(np.linalg.norm(mw[:3, :3], axis=0), 1e-12)
    cw = np.eye(4)
    cw[:3, :3] = axes
    cw[:3, 3] = mw[:3, 3]
    return CameraData(view=np.linalg.inv(cw), proj=proj, near=float(data.clip_start), far=float(data.clip_end),
                      ortho=data.type == "ORTHO", position=mw[:3, 3].copy())


def camera_from_region(region_data, space):
    """The 3D View's camera: its view and window matrices (a camera view's shift and zoom are in
    the window matrix), the clip range read back from the projection (an orthographic view clips
    symmetrically around the view centre, so its near plane can lie behind the eye)."""
    view = np_matrix(region_data.view_matrix)
    proj = np_matrix(region_data.window_matrix)
    near, far = clusters.projection_depth_range(proj)
    if not math.isfinite(far):
        far = float(space.clip_end)
    inv = np.linalg.inv(view)
    return CameraData(view=view, proj=proj, near=near, far=far, ortho=not region_data.is_perspective,
                      position=inv[:3, 3].copy())


def uses_rig_world(scene):
    props = getattr(scene, "firmament", None)
    rig_world = getattr(props, "world", None) if props is not None else None
    return rig_world is not None and scene.world is not None and scene.world.name == rig_world.name


def environment_of(scene, warnings):
    """The frame's Environment: the frame handler's evaluation (not a second one) when the scene's
    world is the rig's, else an empty one."""
    if not uses_rig_world(scene):
        return Environment()
    try:
        from .. import evaluation
        from ..nodes.sky_group import star_image
        ev = evaluation.current(scene)
        env = Environment(params=dict(ev.params), hour=ev.hour, ev=ev.ev,
                          wind_offset=evaluation.wind_offsets(scene, ev.frame))
        env.clouds = evaluation.cloud_params(scene, env.params, env.wind_offset)
        if ev.lighting is not None:
            env.sky_frame = ev.lighting.frame
            env.luts, env.ap_table = evaluation.sky_luts()
            if env.clouds is not None:
                from .. import clouds as world_clouds
                env.cloud_lights = world_clouds.frame_lights(ev)
                env.cloud_ambient = world_clouds.ambient(ev, env.luts)
            env.aerial = bool(getattr(scene.firmament, "use_aerial_perspective", False))
            from .. import far_fog
            ff = far_fog.state(ev, env.luts, env.cloud_ambient)        # the clouds' ambient when computed
            env.far_fog = ff if ff[0].on and getattr(scene.firmament, "use_far_fog", True) else None
            try:
                env.star_image = star_image()
            except Exception as exc:  # noqa: BLE001 - e.g. no user cache folder: the sky without stars
                warnings.append(f"the star map could not be loaded ({exc}); the sky is drawn without stars")
        return env
    except Exception as exc:   # noqa: BLE001 - broken tables are reported, the frame still draws
        warnings.append(f"world '{scene.world.name}': the Firmament sky could not be evaluated ({exc}); "
                        "drawn as the world colour")
        return Environment()


def world_sh(scene, env, warnings):
    """(9, 3) radiance SH of a constant world colour, or None for the Firmament sky of the frame
    (`env`), whose SH the engine projects from its sky environment on the GPU (passes/sky_env)."""
    if env.sky_frame is not None:
        return None
    return sh_mod.sh9_from_constant(np.asarray(world_color(scene.world, warnings), np.float64))


def world_color(world, warnings):
    """The world's background radiance when it is a constant (Background node or world colour)."""
    if world is None:
        return (0.0, 0.0, 0.0)
    tree = world.node_tree
    if tree is None:
        return tuple(world.color[:3])
    outs = [n for n in tree.nodes if n.bl_idname == "ShaderNodeOutputWorld"]
    active = [n for n in outs if n.is_active_output] or outs
    if not active or not active[0].inputs["Surface"].is_linked:
        return (0.0, 0.0, 0.0)
    node = active[0].inputs["Surface"].links[0].from_node
    if node.bl_idname == "ShaderNodeBackground":
        col, strength = node.inputs["Color"], node.inputs["Strength"]
        if col.is_linked or strength.is_linked:
            warnings.append(f"world '{world.name}': a textured background is drawn as the world colour")
            return tuple(world.color[:3])
        return tuple(float(x) * float(strength.default_value) for x in col.default_value[:3])
    warnings.append(f"world '{world.name}': node '{node.name}' is drawn as the world colour")
    return tuple(world.color[:3])


def is_rig_lamp(scene, obj):
    """The object is the rig's sun or moon lamp."""
    props = getattr(scene, "firmament", None)
    if props is None:
        return False
    name = getattr(obj, "original", obj).name
    return any(lamp is not None and lamp.name == name for lamp in (props.sun_object, props.moon_object))


def probe_grids_of(scene, warnings):
    """The scene's baked probe grids (core.probe_grid.ProbeGrid, placed where their objects are now:
    a moving grid carries its bake), for the lit passes. A grid that is not baked, stale, partial or
    damaged is left out with a warning: the sky lights its box, as its panel says."""
    from .. import probes
    out = []
    for obj in scene.objects:
        if obj.type != 'EMPTY' or not obj.firmament_probe.is_grid or obj.hide_render:
            continue
        try:
            grid, msg = probes.load_grid(obj, scene)
        except Exception as exc:  # noqa: BLE001 - a grid never stops a frame
            grid, msg = None, f"{obj.name}: {exc}"
        if grid is None:
            warnings.append(f"probe grid {msg}; its box is lit by the sky")
            continue
        out.append(grid)
    if len(out) > probe_grid.MAX_ENGINE_GRIDS:
        warnings.append(f"{len(out)} probe grids: the engine blends the {probe_grid.MAX_ENGINE_GRIDS} of "
                        "highest priority")
    return out


def fog_volumes_of(volumes, warnings):
    """The fog volumes (core.fog.FogVolume) packed for the froxel pass (core.fog.pack_volumes); a box
    of zero scale is left out, and more than core.fog.MAX_VOLUMES, with a warning."""
    packed, degenerate = core_fog.pack_volumes(volumes)
    if degenerate:
        warnings.append(f"{degenerate} fog volume(s) of zero scale hold no fog (left out)")
    if len(volumes) - degenerate > core_fog.MAX_VOLUMES:
        warnings.append(f"{len(volumes) - degenerate} fog volumes: the engine draws the first {core_fog.MAX_VOLUMES}")
    return packed


def reflection_probes_of(scene, warnings):
    """The scene's baked reflection probes (addon.reflection_probes.engine_probe dicts), the most
    local first (smallest box: the priority of the blend). One not baked or damaged is left out
    with a warning (the sky, occluded by the grids, reflects there); one moved since its bake is
    kept with a warning."""
    from .. import reflection_probes
    out = []
    for obj in scene.objects:
        obj = obj.original if obj.original is not None else obj    # an edit from Python (the bake's
        if obj.type != 'EMPTY' or not obj.firmament_reflection.is_probe or obj.hide_render:  # uid) may
            continue                                                 # not reach the evaluated copy
        try:
            probe, msg = reflection_probes.engine_probe(obj)
        except Exception as exc:  # noqa: BLE001 - a probe never stops a frame
            probe, msg = None, f"{obj.name}: {exc}"
        if probe is None:
            warnings.append(f"reflection probe {msg}; the sky reflects in its box")
            continue
        if msg:
            warnings.append(f"reflection probe {msg}")
        out.append(probe)
    out.sort(key=lambda p: (float(np.prod(np.asarray(p["box_max"]) - np.asarray(p["box_min"]))), p["name"]))
    if len(out) > core_reflection.MAX_ENGINE_PROBES:
        warnings.append(f"{len(out)} reflection probes: the engine blends the {core_reflection.MAX_ENGINE_PROBES} "
                        "smallest")
        del out[core_reflection.MAX_ENGINE_PROBES:]
    return out


# --------------------------------------------------------------------------------------------
# The whole scene
# --------------------------------------------------------------------------------------------

def ao_sphere_of(obj, matrix_world):
    """(centre xyz, radius, strength) of an object's AO sphere (`object.firmament_ao`, addon/props.py)
    in world space, or None: the centre is the object-space offset through the instance's matrix,
    the radius scaled by the matrix's largest axis. The original object's settings are read (an
    edit from Python does not always reach the evaluated copy). Bad values are
    core.ao.sanitize_spheres' to report."""
    props = getattr(obj.original if obj.original is not None else obj, "firmament_ao", None)
    if props is None or not props.enabled:
        return None
    m = np_matrix(matrix_world)
    centre = m[:3, :3] @ np.asarray(props.offset, np.float64) + m[:3, 3]
    scale = float(np.max(np.linalg.norm(m[:3, :3], axis=0)))
    return (*centre, float(props.radius) * scale, float(props.strength))


class SceneSync:
    """Keeps extracted meshes across viewport updates; `sync(depsgraph)` returns a SceneData."""

    _versions = itertools.count(1)

    def __init__(self):
        self.meshes = {}

    def tag_updates(self, depsgraph):
        """Forget the meshes of objects whose geometry changed (viewport view_update), with the
        geometry their instancers (Geometry Nodes) made."""
        for update in depsgraph.updates:
            id_ = update.id
            if update.is_updated_geometry and hasattr(id_, "type"):
                name = id_.original.name
                self.meshes.pop(mesh_key(id_), None)
                self.meshes.pop(("OBJECT", name), None)
                for key in [k for k in self.meshes if k[0] == "DATA" and k[1] == name]:
                    del self.meshes[key]

    def _extract(self, key, obj, warnings, wanted=frozenset()):
        mesh = self.meshes[key] = mesh_of_object(obj, wanted, warnings)
        if mesh is None:
            if obj.type == "MESH" and len(obj.data.polygons):
                warnings.append(f"object '{obj.name}': its mesh has only degenerate faces; skipped")
            elif obj.type == "CURVES" and len(obj.data.curves):
                warnings.append(f"object '{obj.name}': its hair curves have no radius (attribute 'radius'); "
                                "not drawn")
        return mesh

    def sync(self, depsgraph, camera=None):
        warnings = []
        scene = depsgraph.scene_eval
        materials = {}
        instances = []
        lights = []
        used = set()
        ao_rows = []
        fog_rows = []
        instance_attrs = InstanceAttributes()
        for inst in depsgraph.object_instances:
            obj = inst.object
            if obj.type == "LIGHT":
                ld = light_data(obj, inst.matrix_world, warnings)
                if ld is not None:
                    ld.rig_lamp = is_rig_lamp(depsgraph.scene, obj)
                    lights.append(ld)
                continue
            sphere = ao_sphere_of(obj, inst.matrix_world)
            if sphere is not None:
                ao_rows.append(sphere)
            volume = fog_volumes.engine_volume(obj, inst.matrix_world)
            if volume is not None:              # the froxels draw it; its cube is no surface
                fog_rows.append(volume)
                continue
            if obj.type not in GEOMETRY_TYPES:
                continue
            if not getattr(obj, "visible_camera", True):
                continue
            key = mesh_key(obj, inst.instance_object if inst.is_instance else None)
            used.add(key)
            slots = []
            wanted = set()
            for slot in obj.material_slots:
                mat = slot.material
                if mat is None:
                    slots.append(None)
                    continue
                if mat.name not in materials:
                    materials[mat.name] = material_data(mat, warnings)
                wanted |= material_wants(materials[mat.name])
                slots.append(mat.name)
            have = self.meshes.get(key, False)
            if have is False or (have is not None and not have.covers(wanted)):
                wanted |= set(have.wanted) if have else set()
                mesh = self._extract(key, obj, warnings, frozenset(wanted))
                for kind, name in sorted(wanted):
                    if mesh is not None and kind == "attr" and mesh.attributes.get(name) is None:
                        what = f"attribute '{name}'" if name else "a colour attribute"
                        warnings.append(f"object '{obj.name}': {what} is read by its material but the mesh "
                                        "has none; reads as 0")
            if self.meshes[key] is None:
                continue
            for i, slot in enumerate(obj.material_slots):
                base = materials.get(slots[i]) if slots[i] else None
                if base is not None and base.program is not None and base.program.bakes:
                    # the Cycles bakes of this material's unsupported nodes for this mesh
                    from .. import node_bake
                    slots[i] = node_bake.material_variant(materials, base, slot.material.original,
                                                          self.meshes[key], obj.name, warnings)
            extra = instance_attrs.of(inst, key)
            for i, name in enumerate(slots):
                base = materials.get(name) if name else None
                if base is not None and base.program is not None and base.program.object_values:
                    slots[i] = _values_variant(materials, base, [
                        instance_value(what, obj, inst, extra, depsgraph) for _, what in base.program.object_values])
            instances.append(Instance(mesh_key=key, matrix=np_matrix(inst.matrix_world), materials=slots,
                                      cast_shadows=bool(getattr(obj, "visible_shadow", True)),
                                      name=obj.name, **extra))
        for key in list(self.meshes):
            if key not in used:
                del self.meshes[key]
        data = SceneData(meshes=self.meshes, instances=instances, materials=materials, lights=lights,
                         camera=camera, warnings=warnings)
        data.ao_spheres, ao_warnings = core_ao.sanitize_spheres(ao_rows)
        warnings.extend(ao_warnings)
        data.fog_volumes = fog_volumes_of(fog_rows, warnings)
        data.version = next(self._versions)
        data.environment = environment_of(depsgraph.scene, warnings)
        data.sky_sh = world_sh(depsgraph.scene, data.environment, warnings)
        data.probe_grids = probe_grids_of(depsgraph.scene, warnings)
        for name in emitters_lighting_nothing(instances, self.meshes, materials, data.probe_grids):
            warnings.append(f"object '{name}': its emission is drawn but lights nothing (the engine has no area "
                            "lights): its light reaches other surfaces inside a baked probe grid with local light "
                            "(mode Local or Both) around it")
        data.reflection_probes = reflection_probes_of(depsgraph.scene, warnings)
        return data
