"""No banding in the engine's fog (issue 15's acceptance: "a smooth fog gradient with no empty bins in
its 8-bit histogram"). A dark ground receding into dense homogeneous fog (0.1 /m) under the afternoon
sun, seen from 1.5 m looking down: up the image the ground fades into the fog through the froxel
slices. The frame is saved as an 8-bit PNG the way a user saves one (Standard view, Blender's dither
at its default, and also without dither); every 8-bit level between the ground region's 1st and 99th
percentile must occur.

Measured: no empty level in 90..119, with and without dither. The criterion is weak against slice
banding at 64 slices: with the fog read at the nearest slice boundary instead of interpolated between
two (a hand-made step) it also found no empty level, the steps being about one 8-bit level each here."""
import bpy
import numpy as np

import engine_scenes as es
import test_engine_fog as tef


def _png(scene, path, dither):
    scene.render.dither_intensity = dither
    scene.render.image_settings.file_format = 'PNG'
    scene.render.image_settings.color_depth = '8'
    scene.render.image_settings.color_mode = 'RGB'
    scene.render.engine = 'FIRMAMENT'
    scene.render.filepath = path
    bpy.ops.render.render(write_still=True)
    img = bpy.data.images.load(path)
    px = np.array(img.pixels[:], np.float32).reshape(img.size[1], img.size[0], img.channels)
    bpy.data.images.remove(img)
    return np.round(px[..., :3] * 255.0).astype(int)


def _empty_levels(values):
    lo, hi = np.percentile(values, [1, 99]).astype(int)
    counts = np.bincount(values, minlength=256)[lo:hi + 1]
    return int((counts == 0).sum()), int(lo), int(hi)


def test_a_fog_gradient_has_every_8bit_level(tmp_path):
    scene, sun, backdrop, cam, _ = tef._scene(0.1, 0.3)
    scene.render.resolution_x, scene.render.resolution_y = 320, 180
    bpy.ops.mesh.primitive_plane_add(size=400.0, location=(0.0, 0.0, 0.0))
    ground = bpy.context.active_object
    ground.data.materials.append(es.principled("ground", base=(0.02, 0.02, 0.02), roughness=1.0, specular=0.0))
    cam.rotation_euler.x -= 0.35                       # a little down: the ground fills the lower half
    backdrop.node_tree.nodes["Emission"].inputs["Strength"].default_value = 0.0
    results = {}
    for dither in (1.0, 0.0):                          # Blender's default dither, and none
        img = _png(scene, str(tmp_path / f"fog_{dither}.png"), dither)
        region = img[4:int(0.55 * img.shape[0]), :, 1]      # the ground (pixels[]: row 0 at the bottom)
        results[dither] = _empty_levels(region.reshape(-1))
    print(f"8-bit levels empty between p1 and p99 of the fogged ground: dither 1: {results[1.0]}, dither 0: {results[0.0]}")
    empty, lo, hi = results[1.0]
    assert hi - lo >= 20                                 # a real gradient
    assert empty == 0 and results[0.0][0] == 0, results
