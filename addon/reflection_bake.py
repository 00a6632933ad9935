"""Time-of-day reflection probes baked with Cycles: the talk's three components, packed and recombined.

At a probe position, two equirectangular Cycles renders of the scene (core.reflection_probe's
panorama convention), resampled onto a cube map (core.reflection_probe.cubemap_directions):
  - the scene as it is, with Cycles light groups splitting it in ONE render: "sky" = the world and
    the Firmament sun and moon, "local" = every other lamp and emitter (the talk's local pass:
    "turn off sun, skylight, fog, atmospheric scattering"). The same paths make both, so where no
    sky light gets in (a closed room) the sky component is exactly zero, not two noises apart;
  - sky mask: every surface a black emitter, the world white: 1 where a ray escapes.
Then S_n = (all - local) / D_bake (D = the sky colour, the constant term of the sky's SH, i.e.
its mean radiance) and core.reflection_probe.encode packs (S_n, L, M) into key + ratio + mask.
At run time `recombine` multiplies the CURRENT sky colour back in and shows the live sky where
the mask is set, so the probe follows the time of day without a re-bake.
Everything made here is removed and the scene (camera, world, lamps, resolution, engine, view
layer override) restored afterwards.
"""
import contextlib
import math
import os
import shutil
import tempfile

import bpy
import numpy as np

from ..core import exr, reflection_probe as rp, sh
from . import probe_bake
from .nodes.builder import new_material, new_world

_PREFIX = "firmament_reflection_bake"


def _read(path):
    img = exr.read_rgb(path)          # rows bottom-up
    return img[::-1].astype(float)    # row 0 at the top, as equirect_directions


def _read_layers(path):
    """{pass name: (H, W, 3)} of a multilayer EXR (one part per pass), row 0 at the top."""
    import OpenEXR
    out = {}
    with OpenEXR.File(path) as f:
        for part in f.parts:
            names = sorted(part.channels)
            for n in names:
                px = np.asarray(part.channels[n].pixels, float)
                key = n.split(".")[-2] if n.count(".") >= 2 else n
                if px.ndim == 3:
                    out[n.split(".")[-1] if "." in n else n] = px[..., :3]
                else:
                    out.setdefault(key, {})[n.split(".")[-1]] = px
    res = {}
    for k, v in out.items():
        if isinstance(v, dict) and all(c in v for c in "RGB"):
            res[k] = np.stack([v["R"], v["G"], v["B"]], -1)
        elif not isinstance(v, dict):
            res[k] = v
    return res


@contextlib.contextmanager
def _probe_camera(scene, position, width, height, samples):
    saved = {"camera": scene.camera, "engine": scene.render.engine, "rx": scene.render.resolution_x,
             "ry": scene.render.resolution_y, "pct": scene.render.resolution_percentage,
             "samples": scene.cycles.samples, "denoise": scene.cycles.use_denoising,
             "world": scene.world, "override": scene.view_layers[0].material_override,
             "media": scene.render.image_settings.media_type,
             "fmt": scene.render.image_settings.file_format, "depth": scene.render.image_settings.color_depth,
             "mode": scene.render.image_settings.color_mode, "path": scene.render.filepath,
             "view": scene.view_settings.view_transform, "look": scene.view_settings.look,
             "exposure": scene.view_settings.exposure, "film": scene.render.film_transparent,
             "lamps": [(o, o.hide_render) for o in scene.objects if o.type == 'LIGHT']}
    made = {"worlds": [], "materials": []}
    tmp = tempfile.mkdtemp(prefix="firmament-refl-")
    try:
        cam_data = made["camera_data"] = bpy.data.cameras.new(_PREFIX)
        cam_data.type = 'PANO'
        cam_data.panorama_type = 'EQUIRECTANGULAR'
        cam_data.longitude_min, cam_data.longitude_max = -math.pi, math.pi
        cam_data.latitude_min, cam_data.latitude_max = -math.pi / 2, math.pi / 2
        cam_data.clip_start = 1e-3
        cam = made["camera"] = bpy.data.objects.new(_PREFIX, cam_data)
        cam.location = tuple(float(x) for x in position)
        cam.rotation_euler = (math.pi / 2, 0.0, 0.0)       # faces +Y (north), up +Z
        scene.collection.objects.link(cam)
        scene.camera = cam
        r = scene.render
        r.engine = 'CYCLES'
        r.resolution_x, r.resolution_y, r.resolution_percentage = int(width), int(height), 100
        r.film_transparent = False
        scene.cycles.samples = int(samples)
        scene.cycles.use_denoising = False
        scene.view_settings.view_transform = 'Standard'
        scene.view_settings.look = 'None'
        scene.view_settings.exposure = 0.0

        def render(name, world=None, lamps_on=None, override=None, groups=False):
            scene.world = world if world is not None else saved["world"]
            for o, hidden in saved["lamps"]:
                o.hide_render = hidden if lamps_on is None else (hidden or not lamps_on(o))
            scene.view_layers[0].material_override = override
            r.filepath = os.path.join(tmp, name + ".exr")
            im = r.image_settings
            if groups:
                im.media_type = 'MULTI_LAYER_IMAGE'
                im.file_format = 'OPEN_EXR_MULTILAYER'
            else:
                im.media_type = 'IMAGE'
                im.file_format = 'OPEN_EXR'
                im.color_mode = 'RGB'
            im.color_depth = '32'
            if bpy.ops.render.render(write_still=True) != {'FINISHED'}:
                raise RuntimeError("Cycles render of the reflection probe failed")
            return _read_layers(r.filepath) if groups else _read(r.filepath)

        yield render, made
    finally:
        r = scene.render
        scene.camera = saved["camera"]
        r.engine, r.resolution_x, r.resolution_y = saved["engine"], saved["rx"], saved["ry"]
        r.resolution_percentage = saved["pct"]
        scene.cycles.samples, scene.cycles.use_denoising = saved["samples"], saved["denoise"]
        scene.world = saved["world"]
        scene.view_layers[0].material_override = saved["override"]
        r.image_settings.media_type = saved["media"]
        r.image_settings.file_format, r.image_settings.color_depth = saved["fmt"], saved["depth"]
        r.image_settings.color_mode, r.filepath = saved["mode"], saved["path"]
        scene.view_settings.view_transform, scene.view_settings.look = saved["view"], saved["look"]
        scene.view_settings.exposure, r.film_transparent = saved["exposure"], saved["film"]
        for o, hidden in saved["lamps"]:
            o.hide_render = hidden
        if "camera" in made:
            bpy.data.objects.remove(made["camera"])
        if "camera_data" in made:
            bpy.data.cameras.remove(made["camera_data"])
        for w in made["worlds"]:
            bpy.data.worlds.remove(w)
        for m in made["materials"]:
            bpy.data.materials.remove(m)
        shutil.rmtree(tmp, ignore_errors=True)


def _emission_world(value):
    w, nt = new_world(_PREFIX, clear=False)
    bg = nt.nodes.get("Background") or nt.nodes.new("ShaderNodeBackground")
    bg.inputs["Color"].default_value = (value, value, value, 1.0)
    bg.inputs["Strength"].default_value = 1.0
    return w


def _black_material():
    m, nt = new_material(_PREFIX)
    em = nt.nodes.new("ShaderNodeEmission")
    em.inputs["Strength"].default_value = 0.0
    out = nt.nodes.new("ShaderNodeOutputMaterial")
    nt.links.new(em.outputs[0], out.inputs["Surface"])
    return m


SKY_GROUP, LOCAL_GROUP = "firmament_sky", "firmament_local"


@contextlib.contextmanager
def _light_groups(scene):
    """Cycles light groups for one render: the world and the Firmament sun and moon in SKY_GROUP,
    every other object (lamps, emissive meshes) in LOCAL_GROUP; restored afterwards."""
    vl = scene.view_layers[0]
    made = []
    for name in (SKY_GROUP, LOCAL_GROUP):
        if name not in vl.lightgroups:
            vl.lightgroups.add(name=name)
            made.append(name)
    saved = [(o, o.lightgroup) for o in scene.objects]
    world = scene.world
    saved_world = world.lightgroup if world is not None else None
    try:
        for o in scene.objects:
            o.lightgroup = SKY_GROUP if probe_bake.is_firmament_lamp(scene, o) else LOCAL_GROUP
        if world is not None:
            world.lightgroup = SKY_GROUP
        yield
    finally:
        for o, g in saved:
            o.lightgroup = g
        if world is not None:
            world.lightgroup = saved_world
        for name in made:
            idx = vl.lightgroups.find(name)
            if idx >= 0:
                vl.active_lightgroup_index = idx
                with bpy.context.temp_override(view_layer=vl):
                    try:
                        bpy.ops.scene.view_layer_remove_lightgroup()
                    except RuntimeError:
                        pass


def sky_colour(sky_coeffs):
    """The talk's sky colour D: the constant term of the sky's radiance SH, as a radiance (its mean)."""
    return np.asarray(sky_coeffs, float)[0] * sh.SH9_C0


def bake_reflection_probe(scene, position, sky_coeffs, size=16, samples=64, panorama_height=64):
    """Bake one probe: dict with key (6, size, size, 3), ratio, mask (6, size, size), the three raw
    components resampled on the cube (sun_sky S_n, local L, all lights) and the bake's sky colour."""
    w, h = 2 * panorama_height, panorama_height
    with _probe_camera(scene, position, w, h, samples) as (render, made), _light_groups(scene):
        layers = render("all", groups=True)
        everything = layers["Combined"]
        local = layers["Combined_" + LOCAL_GROUP]
        white = _emission_world(1.0)
        made["worlds"].append(white)
        black = _black_material()
        made["materials"].append(black)
        mask = render("mask", world=white, lamps_on=lambda o: False, override=black)[..., 0]
    dirs = rp.cubemap_directions(size)
    all_c = rp.sample_equirect(everything, dirs)
    local_c = rp.sample_equirect(local, dirs)
    mask_c = np.clip(rp.sample_equirect(mask[..., None], dirs)[..., 0], 0.0, 1.0)
    d_bake = sky_colour(sky_coeffs)
    sun_sky = rp.split_bake(all_c, local_c, d_bake, mask_c)
    key, ratio, m = rp.encode(sun_sky, local_c, mask_c)
    return {"key": key, "ratio": ratio, "mask": m, "sun_sky": sun_sky, "local": local_c, "all": all_c,
            "sky_colour": d_bake, "directions": dirs}
