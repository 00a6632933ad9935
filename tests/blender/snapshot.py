"""Plain-data snapshots of Firmament's state, to compare before/after save, undo and bad input."""
import bpy


def rna_dump(struct, depth=0):
    """Every RNA property of a struct, recursively, as plain Python data (ID pointers by name)."""
    out = {}
    for prop in struct.bl_rna.properties:
        ident = prop.identifier
        if ident in ("rna_type",):
            continue
        value = getattr(struct, ident)
        if prop.type == 'POINTER':
            if value is None:
                out[ident] = None
            elif isinstance(value, bpy.types.ID):
                out[ident] = ("ID", value.name)
            elif depth < 4:
                out[ident] = rna_dump(value, depth + 1)
        elif prop.type == 'COLLECTION':
            out[ident] = [rna_dump(item, depth + 1) for item in value]
        elif getattr(prop, "is_array", False) or (prop.type in ('FLOAT', 'INT', 'BOOLEAN') and prop.array_length > 0):
            out[ident] = tuple(value)
        else:
            out[ident] = value
    return out


def scene_snapshot(scene=None):
    scene = scene or bpy.context.scene
    snap = {
        "objects": sorted(o.name for o in bpy.data.objects),
        "lights": sorted(l.name for l in bpy.data.lights),
        "worlds": sorted(w.name for w in bpy.data.worlds),
        "scene_world": scene.world.name if scene.world else None,
        "markers": sorted((m.name, m.frame) for m in scene.timeline_markers),
        "texts": sorted(t.name for t in bpy.data.texts),
    }
    if hasattr(scene, "firmament"):
        snap["firmament"] = rna_dump(scene.firmament)
        for role in ("sun_object", "moon_object"):
            obj = getattr(scene.firmament, role)
            if obj is not None:
                snap[role] = (tuple(round(v, 6) for v in obj.rotation_euler), round(obj.data.energy, 9),
                              tuple(round(v, 6) for v in obj.data.color))
    return snap
