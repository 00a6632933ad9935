"""The fog's picture for `make demo` (issue 15: "a shaft-lit frame"): light shafts through a slotted
wall in a Firmament Fog Volume, in Cycles, EEVEE and the Firmament engine (the talk's
12-pixel froxels and 4-pixel ones), side by side in out/demo/fog_shafts.png.

A slotted wall between a December 09:00 sun (Kyoto, low in the south-east) and the camera, a Fog
Volume box (0.06 /m, anisotropy 0.5) in front of it, which all three renderers draw: Cycles (128
samples, single volume scattering), EEVEE (2-pixel volume tiles, 16 samples), the engine with its
froxels (16 jittered frames). Outdoors, so each renderer's sky light is the same (a closed room
needs a baked probe grid in the engine and EEVEE). The weather's own near fog is off: the box is
the only fog.

Usage: python tools/fog_picture.py [out_dir]
"""
import math
import os
import sys
import time

HERE = os.path.dirname(os.path.abspath(__file__))
sys.path.insert(0, HERE)
sys.path.insert(0, os.path.join(os.path.dirname(HERE), "tests", "gpu"))
import blender_env  # noqa: E402

SIZE = (320, 240)
DENSITY = 0.06


def _scene(bpy):
    """A slotted wall between a low winter sun and the camera, fog in front of it: the sun's shafts
    through the slots cross the view (outdoors, so every renderer's sky light is the same)."""
    import numpy as np
    import engine_scenes as es
    import gi_scenes as gs
    from bl_ext.user_default.firmament.addon import fog_volumes
    scene = blender_env.new_scene()
    es._base_render_settings(scene)
    scene.render.resolution_x, scene.render.resolution_y = SIZE
    scene.render.resolution_percentage = 100
    gs.rig(scene, hour=9.0, month=12, clouds_at_start=False)
    scene.frame_set(1)
    to_sun = np.array(scene.firmament.sun_object.matrix_world.to_3x3().col[2])
    yaw = math.atan2(to_sun[1], to_sun[0])
    along = np.array([-math.sin(yaw), math.cos(yaw), 0.0])         # the wall runs across the sun
    out = np.array([math.cos(yaw), math.sin(yaw), 0.0])            # from the wall towards the sun
    wall = gs.grey("wall", 0.4)
    # 9 m of wall 3.5 m high, five 0.35 m slots, 5 m from the origin on the sun's side
    pieces = [(-4.5, -2.6), (-2.25, -1.6), (-1.25, -0.6), (-0.25, 0.4), (0.75, 1.4), (1.75, 4.5)]
    for k, (a, b) in enumerate(pieces):
        centre = 5.0 * out + 0.5 * (a + b) * along + np.array([0.0, 0.0, 1.75])
        o = gs.slab(scene, f"wall {k}", tuple(centre), (b - a, 0.2, 3.5), wall)
        o.rotation_euler = (0.0, 0.0, yaw - math.pi / 2)
    es.add_mesh(scene, "primitive_plane_add", gs.grey("ground", 0.3), size=60.0, location=(0, 0, 0))
    eye = -3.0 * out - 5.5 * along + np.array([0.0, 0.0, 1.6])
    look = 1.5 * out + 0.5 * along + np.array([0.0, 0.0, 0.6]) - eye
    look /= np.linalg.norm(look)
    rot = __import__("mathutils").Vector(tuple(look)).to_track_quat('-Z', 'Y').to_euler()
    es.camera(scene, tuple(eye), tuple(rot), lens=24.0)
    o = scene.firmament.overrides
    o.use_vollight_fog_density, o.vollight_fog_density = True, 0.0    # the box is the only fog
    with bpy.context.temp_override(scene=scene, collection=scene.collection):
        box = fog_volumes.new_volume(bpy.context, location=tuple(1.0 * out + np.array([0.0, 0.0, 2.0])),
                                     scale=(7.0, 7.0, 2.0), density=DENSITY)
    box.rotation_euler = (0.0, 0.0, yaw)
    box.firmament_fog.fade, box.firmament_fog.anisotropy = 0.1, 0.5
    scene.frame_set(1)
    return scene


def render_fog_shafts(bpy, out_dir):
    """Render the four tiles and write fog_shafts.png into out_dir; returns its path."""
    import tempfile
    import numpy as np
    import engine_scenes as es
    scene = _scene(bpy)
    c = scene.cycles
    c.samples, c.max_bounces, c.volume_bounces, c.use_denoising = 128, 4, 0, True
    e = scene.eevee
    e.volumetric_start, e.volumetric_end = 0.1, 30.0
    e.volumetric_tile_size, e.volumetric_samples, e.use_volumetric_shadows = '2', 64, True
    e.taa_render_samples = 16
    r = scene.firmament_render
    r.samples, r.use_taa = 16, True
    tiles = []
    with tempfile.TemporaryDirectory() as tmp:
        for engine, px in (("CYCLES", None), ("BLENDER_EEVEE", None), ("FIRMAMENT", 12), ("FIRMAMENT", 4)):
            if px is not None:
                r.fog_froxel_px = px
            t0 = time.perf_counter()
            img = es.render(scene, engine, os.path.join(tmp, f"{engine}_{px}.exr"))
            print(f"fog picture: {engine}{'' if px is None else f' ({px}-pixel froxels)'} in "
                  f"{time.perf_counter() - t0:.1f} s", flush=True)
            tiles.append(es.display(img, exposure=0.0))
    path = os.path.join(out_dir, "fog_shafts.png")
    es.write_png(path, np.concatenate(tiles, 1))
    return path


def main(out_dir):
    os.makedirs(out_dir, exist_ok=True)
    blender_env.install_extension()
    import bpy
    print(f"fog picture -> {render_fog_shafts(bpy, os.path.abspath(out_dir))}")


if __name__ == "__main__":
    main(sys.argv[1] if len(sys.argv) > 1 else os.path.join(blender_env.ROOT, "out", "demo"))
