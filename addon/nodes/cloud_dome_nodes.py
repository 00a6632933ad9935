"""The clouds in the Firmament world (Cycles and EEVEE): the talk's sky dome as an image.

The clouds are marched by Firmament (the GPU through the gpu module; core.clouds is the numpy
reference) into a dome image: RGB the clouds' in-scatter (exposed, like the sky), alpha the
transmittance along the view. The rig's world composites it over everything the Firmament Sky
group draws (sky, overcast, disks, stars: the clouds hide the sun and the stars behind them):

    world colour = sky x T + in-scatter

through two Environment Texture nodes (equirectangular, the view direction, Linear: one image of
the in-scatter, one of T; Blender 5.3's Environment Texture has no alpha output), so Cycles and
EEVEE sample the same images with their own, identical lookup, and their
reflections, the probe bakes and the sky renders see the clouds. The image layout is
core.cloud_dome's equirectangular one (`equirect_directions`), Blender's own convention for
Environment Textures. A world without clouds shows an image of T = 1, in-scatter 0.
"""
import bpy
import numpy as np

from . import sky_group

DOME_IMAGE = "Firmament Cloud Dome"                  # RGB: in-scatter
TRANSMITTANCE_IMAGE = "Firmament Cloud Transmittance"  # RGB: T
TEXTURE_NODE = "Firmament Cloud Dome"
T_TEXTURE_NODE = "Firmament Cloud Transmittance"
MULTIPLY_NODE = "Firmament Cloud Shade"
ADD_NODE = "Firmament Cloud In-scatter"
DOME_SIZE = (512, 256)            # width, height of the full-sphere equirectangular images


def _image(name, size, fill):
    img = bpy.data.images.get(name)
    if img is not None and tuple(img.size) == tuple(size):
        return img
    if img is not None:
        bpy.data.images.remove(img)
    img = bpy.data.images.new(name, size[0], size[1], alpha=False, float_buffer=True)
    img.colorspace_settings.is_data = True           # radiance and a transmittance: no colour transform
    px = np.empty((size[1], size[0], 4), np.float32)
    px[..., :3] = fill
    px[..., 3] = 1.0
    img.pixels.foreach_set(px.ravel())
    img.update()
    return img


def dome_images(size=DOME_SIZE):
    """(in-scatter image, transmittance image), created clear (no in-scatter, T = 1)."""
    return _image(DOME_IMAGE, size, 0.0), _image(TRANSMITTANCE_IMAGE, size, 1.0)


def _env_node(nt, name, image, location):
    tex = nt.nodes.new("ShaderNodeTexEnvironment")
    tex.name = tex.label = name
    tex.image = image
    tex.interpolation = 'Linear'
    tex.projection = 'EQUIRECTANGULAR'
    tex.location = location
    return tex


def wire_clouds(world):
    """Insert the dome between the world's Firmament Sky group and its Background (idempotent).
    Returns False when the world has no Firmament Sky node feeding anything."""
    nt = world.node_tree
    node = nt.nodes.get(sky_group.GROUP_NAME) if nt is not None else None
    if node is None:
        return False
    if all(nt.nodes.get(n) is not None for n in (TEXTURE_NODE, T_TEXTURE_NODE, MULTIPLY_NODE, ADD_NODE)):
        return True
    targets = [link.to_socket for link in node.outputs["Color"].links]
    if not targets:
        return False
    inscatter, transmittance = dome_images()
    x, y = node.location
    tex = _env_node(nt, TEXTURE_NODE, inscatter, (x, y - 420))
    ttex = _env_node(nt, T_TEXTURE_NODE, transmittance, (x, y - 700))
    mul = nt.nodes.new("ShaderNodeVectorMath")
    mul.name = mul.label = MULTIPLY_NODE
    mul.operation = 'MULTIPLY'
    add = nt.nodes.new("ShaderNodeVectorMath")
    add.name = add.label = ADD_NODE
    add.operation = 'ADD'
    mul.location, add.location = (x + 220, y), (x + 400, y)
    nt.links.new(node.outputs["Color"], mul.inputs[0])
    nt.links.new(ttex.outputs["Color"], mul.inputs[1])
    nt.links.new(mul.outputs[0], add.inputs[0])
    nt.links.new(tex.outputs["Color"], add.inputs[1])
    for sock in targets:
        nt.links.new(add.outputs[0], sock)
    return True


def set_dome(world, rgba):
    """Write a dome (H, W, 4) float (row 0 at the top, core.cloud_dome's equirectangular layout (to_equirect):
    RGB in-scatter, A transmittance) into the world's dome image. Non-finite values are written
    as clear sky (T = 1, no in-scatter), never NaN into a render."""
    if not wire_clouds(world):
        return False
    rgba = np.asarray(rgba, np.float32)
    h, w = rgba.shape[:2]
    bad = ~np.all(np.isfinite(rgba), axis=-1)
    if bad.any():
        rgba = rgba.copy()
        rgba[bad] = (0.0, 0.0, 0.0, 1.0)
    inscatter, transmittance = dome_images((w, h))
    nodes = world.node_tree.nodes
    for name, img, values in ((TEXTURE_NODE, inscatter, rgba[..., :3]), (T_TEXTURE_NODE, transmittance, rgba[..., 3:4])):
        if nodes[name].image != img:
            nodes[name].image = img
        px = np.empty((h, w, 4), np.float32)
        px[..., :3] = values
        px[..., 3] = 1.0
        img.pixels.foreach_set(np.ascontiguousarray(px[::-1]).ravel())     # Blender's row 0 is the bottom
        img.update()
    world.update_tag()
    return True


def clear_dome(world):
    """No clouds: T = 1 everywhere."""
    w, h = DOME_SIZE
    clear = np.zeros((h, w, 4), np.float32)
    clear[..., 3] = 1.0
    return set_dome(world, clear)
