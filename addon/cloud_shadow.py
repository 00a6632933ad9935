"""The clouds' shadow on the ground in Cycles and EEVEE: a shadow-only plane.

The ETM's ground transmittance (core.cloud_etm.ground_shadow) is drawn by a large horizontal
plane high above the scene that no camera, reflection or refraction ray sees and that casts a
transparent shadow of transmittance T: Cycles (transparent shadows) and EEVEE (the material's
Transparent Shadows) both darken the sun's (or the moon's) light under it. The plane's texel at p
holds the ground shadow where the light ray through p reaches the ground, q = p - l h / l_z
(l towards the light, h the plane's height), so the shadow lands where the clouds put it on the
ground plane z = 0 and moves with them (`shadow_texels`, pure numpy here; the image is written by
`set_shadow`). Under the plane the sky light is dimmed too in Cycles (its shadow rays cross the
plane; clouds do take sky light away), not in EEVEE (its world light is not shadowed by objects).
"""
import bpy
import numpy as np

SHADOW_NAME = "Firmament Cloud Shadow"
SHADOW_SIZE_PX = 256
_WIRING = "firmament_cloud_shadow_wiring"


def plane_centre(light_dir, height):
    """Where to centre the plane so that its shadow covers the ground around the origin: above
    the origin, shifted towards the light by h l_xy / l_z (the origin itself for a light at or
    below the horizon)."""
    l = np.asarray(light_dir, float)
    if l[2] <= 1e-3:
        return np.zeros(2)
    return l[:2] * (float(height) / l[2])


def shadow_texels(ground_shadow, light_dir, half_size, height, size=SHADOW_SIZE_PX, centre=None):
    """T (size, size) of the plane's texels, row 0 at y = centre_y - half_size (Blender's image
    rows), column 0 at x = centre_x - half_size (centre: plane_centre by default):
    `ground_shadow(points (N, 3))` sampled where each texel's light ray reaches z = 0. A light at
    or below the horizon casts no cloud shadow (T = 1)."""
    l = np.asarray(light_dir, float)
    if l[2] <= 1e-3:
        return np.ones((size, size))
    cx, cy = plane_centre(l, height) if centre is None else centre
    c = ((np.arange(size) + 0.5) / size * 2.0 - 1.0) * half_size
    x, y = np.meshgrid(c + cx, c + cy)
    p = np.stack([x, y, np.full_like(x, float(height))], -1).reshape(-1, 3)
    q = p - l[None, :] * (float(height) / l[2])
    q[:, 2] = 0.0
    t = np.asarray(ground_shadow(q), float).reshape(size, size)
    return np.clip(np.where(np.isfinite(t), t, 1.0), 0.0, 1.0)


def _material():
    from .nodes.builder import wired_material
    mat, nt = wired_material(SHADOW_NAME, _WIRING, 1)
    if nt is None:
        return mat
    img = _image()
    tex = nt.nodes.new("ShaderNodeTexImage")
    tex.name = "Shadow"
    tex.image = img
    tex.interpolation = 'Linear'
    tex.extension = 'EXTEND'
    transparent = nt.nodes.new("ShaderNodeBsdfTransparent")
    out = nt.nodes.new("ShaderNodeOutputMaterial")
    nt.links.new(tex.outputs["Color"], transparent.inputs["Color"])
    nt.links.new(transparent.outputs[0], out.inputs["Surface"])
    if hasattr(mat, "use_transparent_shadow"):
        mat.use_transparent_shadow = True           # EEVEE: the shadow follows the transparency
    if hasattr(mat, "surface_render_method"):
        mat.surface_render_method = 'DITHERED'
    mat[_WIRING] = 1
    return mat


def _image():
    img = bpy.data.images.get(SHADOW_NAME)
    if img is None or tuple(img.size) != (SHADOW_SIZE_PX, SHADOW_SIZE_PX):
        if img is not None:
            bpy.data.images.remove(img)
        img = bpy.data.images.new(SHADOW_NAME, SHADOW_SIZE_PX, SHADOW_SIZE_PX, alpha=False, float_buffer=True)
        img.colorspace_settings.is_data = True
        img.pixels.foreach_set(np.ones(SHADOW_SIZE_PX * SHADOW_SIZE_PX * 4, np.float32))
        img.update()
    return img


def ensure_shadow_plane(scene, collection, half_size, height, centre=(0.0, 0.0)):
    """The shadow plane (created once; resized and placed every call): size 2 half_size, at height
    above `centre` (plane_centre of the light)."""
    obj = bpy.data.objects.get(SHADOW_NAME)
    if obj is None:
        mesh = bpy.data.meshes.new(SHADOW_NAME)
        mesh.from_pydata([(-0.5, -0.5, 0.0), (0.5, -0.5, 0.0), (0.5, 0.5, 0.0), (-0.5, 0.5, 0.0)], [], [(0, 1, 2, 3)])
        uv = mesh.uv_layers.new(name="UVMap")
        for loop, co in zip(uv.data, ((0, 0), (1, 0), (1, 1), (0, 1))):
            loop.uv = co
        mesh.materials.append(_material())
        obj = bpy.data.objects.new(SHADOW_NAME, mesh)
        obj.hide_select = True
        obj.display_type = 'BOUNDS'
        for attr in ("visible_camera", "visible_diffuse", "visible_glossy", "visible_transmission",
                     "visible_volume_scatter"):
            setattr(obj, attr, False)
        obj.visible_shadow = True
    if obj.name not in collection.objects:
        collection.objects.link(obj)
    if obj.data.materials[0] is None or obj.data.materials[0].get(_WIRING) != 1:
        obj.data.materials[0] = _material()
    scale, loc = (2.0 * half_size, 2.0 * half_size, 1.0), (float(centre[0]), float(centre[1]), float(height))
    if tuple(obj.scale) != scale:
        obj.scale = scale
    if tuple(obj.location) != loc:
        obj.location = loc
    return obj


def set_shadow(texels):
    """Write T (S, S) (row 0 at y = -half_size) into the shadow image."""
    t = np.clip(np.asarray(texels, np.float32), 0.0, 1.0)
    img = _image()
    px = np.ones((t.shape[0], t.shape[1], 4), np.float32)
    px[..., :3] = t[..., None]
    img.pixels.foreach_set(px.ravel())
    img.update()


def remove_shadow_plane():
    obj = bpy.data.objects.get(SHADOW_NAME)
    if obj is not None:
        mesh = obj.data
        bpy.data.objects.remove(obj)
        if mesh is not None and mesh.users == 0:
            bpy.data.meshes.remove(mesh)
