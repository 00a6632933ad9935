"""One way to make the node trees the add-on creates (the rig's world and box of air, the sky
group's world, the probe and reflection bakes' worlds and materials): a new datablock with its
node tree, emptied or with Blender's default nodes. Blender 5.x creates worlds and materials
with a node tree already (`use_nodes` is deprecated, to be removed in 6.0); it is only set when a
tree is missing."""
import bpy

__all__ = ("new_world", "new_material", "wired_material")


def _tree(idblock, clear):
    if idblock.node_tree is None:
        idblock.use_nodes = True
    tree = idblock.node_tree
    if clear:
        tree.nodes.clear()
    return tree


def new_world(name, clear=True):
    """(world, node tree): a new world, its tree emptied (clear) or with its default Background."""
    world = bpy.data.worlds.new(name)
    return world, _tree(world, clear)


def new_material(name, clear=True):
    """(material, node tree): a new material, its tree emptied (clear) or with its default nodes."""
    mat = bpy.data.materials.new(name)
    return mat, _tree(mat, clear)


def wired_material(name, key, version):
    """(material, node tree to build or None): the add-on's material `name` if its custom property
    `key` says it is wired at `version` (tree None: nothing to do), else a new one or the old one
    emptied to be rewired in place (an older file's)."""
    mat = bpy.data.materials.get(name)
    if mat is not None and mat.get(key) == version:
        return mat, None
    if mat is None:
        return new_material(name)
    mat.node_tree.nodes.clear()
    return mat, mat.node_tree
