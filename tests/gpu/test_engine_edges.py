"""The engine on the everyday edges of a scene (issue 13, items 2 and 3), each against Cycles or
against the engine's own plain render: instances from Geometry Nodes, mirrored (negative-scale)
objects, hair curves and point clouds, lamps with temperatures, exposures, unnormalised power,
negative and non-finite values, border and crop renders, resolution percentage and pixel aspect,
stereo multiview and panoramic cameras. Every test here failed before its fix (the values before
are in its docstring), except the resolution / pixel-aspect guards, which held already.

Floors: like tests/gpu/test_engine_oracle.py, each comparison holds about 3 dB under what it
measures on the project machine (MEASURED, llvmpipe; Cycles with a fixed seed) and its mean
within a few percent; on failure a side-by-side PNG (Cycles | Firmament | x4 diff) goes to
out/test-diffs/.
"""
import math
import os

import bpy
import numpy as np
import OpenEXR
import pytest

import engine_scenes as es
import harness

from bl_ext.user_default.firmament.addon.engine import render_engine, sync

DIFF_DIR = os.path.join(harness.ROOT, "out", "test-diffs")
MARGIN_DB = 3.0
# name: PSNR (dB) against Cycles measured on the project machine
MEASURED = {
    "mirrored": 28.3,
    "gn_instances": 34.0,
    "hair": 29.4,
    "pointcloud": 34.2,
    "negative_lamp": 44.5,
    "border": 36.5,
    "crop": 30.5,
    "percentage": 27.5,
    "pixel_aspect_x": 31.2,
    "pixel_aspect_y": 29.5,
    "stereo_left": 30.6,
    "stereo_right": 31.3,
    "EQUIRECTANGULAR": 39.7,
    "FISHEYE_EQUIDISTANT": 30.3,
    "FISHEYE_EQUISOLID": 29.6,
    "FISHEYE_LENS_POLYNOMIAL": 29.3,
    "MIRRORBALL": 35.5,
    "EQUIANGULAR_CUBEMAP_FACE": 33.4,
    "CENTRAL_CYLINDRICAL": 38.6,
}


def report(scene):
    return render_engine.last_report[scene.name]


def luminance(img):
    return img[..., :3] @ np.array([0.2126, 0.7152, 0.0722])


def check_psnr(name, ref, got, value=None):
    """PSNR of got against ref above MEASURED[name] - MARGIN_DB (a diff PNG on failure)."""
    value = es.psnr(ref, got) if value is None else value
    floor = MEASURED[name] - MARGIN_DB
    print(f"{name}: PSNR {value:.1f} dB vs Cycles (floor {floor:.1f}), mean ratio "
          f"{luminance(got).mean() / max(luminance(ref).mean(), 1e-12):.4f}")
    if value < floor:
        path = os.path.join(DIFF_DIR, f"{name}.png")
        es.comparison_png(path, [ref, got])
        pytest.fail(f"{name}: PSNR {value:.1f} dB against Cycles, floor {floor:.1f}; see {path}")
    return value


def read_rgba(path):
    """(H, W, 4) float64, top row first."""
    f = OpenEXR.File(path)
    ch = f.channels()
    rgba = np.asarray(ch["RGBA"].pixels if "RGBA" in ch else ch["RGB"].pixels, np.float64)
    if rgba.shape[-1] == 3:
        rgba = np.concatenate([rgba, np.ones(rgba.shape[:2] + (1,))], -1)
    return rgba


# --------------------------------------------------------------------------------------------
# Geometry
# --------------------------------------------------------------------------------------------

def test_mirrored_object_is_lit_like_its_unmirrored_twin(tmp_path):
    """A monkey mirrored by a negative scale beside its twin. Its triangles wind the other way on
    screen, so gl_FrontFacing called its outside the back and flipped its normals: it drew black
    (its half 18.3 dB against Cycles; the twin's half measures 29.4). The mirrored half now scores as
    the twin's does; with back-face culling on it is the same picture (its outside is its front)."""
    scene = es.mirrored_scene(harness.new_scene())
    scene.firmament_render.samples = 8
    ref = es.render(scene, "CYCLES", str(tmp_path / "cycles.exr"))
    got = es.render(scene, "FIRMAMENT", str(tmp_path / "firmament.exr"))
    w = ref.shape[1]
    left = es.psnr(ref[:, : w // 2], got[:, : w // 2])
    right = check_psnr("mirrored", ref[:, w // 2:], got[:, w // 2:])
    print(f"mirrored: twin's half {left:.1f} dB, mirrored half {right:.1f} dB")
    assert right > left - 1.5, (left, right)
    bpy.data.materials["monkey"].use_backface_culling = True
    culled = es.render(scene, "FIRMAMENT", str(tmp_path / "culled.exr"))
    assert es.psnr(got, culled) > 40.0, es.psnr(got, culled)


def test_geometry_nodes_instances_draw_their_own_geometry(tmp_path):
    """A Geometry Nodes grid of 9 cubes (Instance on Points, a Mesh Primitive Cube as instance):
    every instance reused its owner's mesh key, the owner's own (empty) mesh, so the cubes were
    invisible (18.9 dB against Cycles, no cube drawn). Now each instance draws the cube with its own
    transform, like Cycles (coverage and brightness), and carries its instance attribute."""
    scene = es._base(harness.new_scene(), 64, 48)
    es.camera(scene, (0, -6, 5), (math.radians(50), 0, 0), lens=35.0)
    es.add_mesh(scene, "primitive_plane_add", es.principled("floor"), size=10.0)
    es.light(scene, "SUN", rotation=(0.5, 0.2, 0.3), energy=2.0, angle=0.0)
    owner = es.geometry_nodes_grid(scene)
    scene.firmament_render.samples = 8
    scene.cycles.samples = 32
    ref = es.render(scene, "CYCLES", str(tmp_path / "cycles.exr"))
    got = es.render(scene, "FIRMAMENT", str(tmp_path / "firmament.exr"))
    check_psnr("gn_instances", ref, got)

    def cubes(img):                       # the reddish instanced cubes (the floor is grey)
        return (img[..., 0] > 1.4 * img[..., 1]) & (img[..., 0] > 0.02)
    cov_ref, cov_got = cubes(ref).mean(), cubes(got).mean()
    print(f"gn instances: cube coverage Cycles {cov_ref:.4f}, Firmament {cov_got:.4f}")
    assert cov_ref > 0.05 and abs(cov_got / cov_ref - 1.0) < 0.15, (cov_ref, cov_got)
    assert abs(luminance(got).mean() / luminance(ref).mean() - 1.0) < 0.05
    # the sync: nine instances of one extracted cube, each with its transform and attribute
    depsgraph = bpy.context.evaluated_depsgraph_get()
    data = sync.SceneSync().sync(depsgraph)
    inst = [i for i in data.instances if i.instancer == owner.name]
    assert len(inst) == 9 and len({i.mesh_key for i in inst}) == 1
    assert inst[0].mesh_key[0] == "DATA" and len(data.meshes[inst[0].mesh_key].positions) == 36
    for i in inst:
        local = i.matrix[:3, 3] - np.asarray(owner.location)
        assert np.allclose(i.attributes["tint"][:3], local, atol=1e-5), (i.attributes, local)


def test_hair_curves_and_point_clouds_are_drawn_like_cycles(tmp_path):
    """Hair (a Curves object) and a point cloud: to_mesh raised for both, so they were dropped
    without a word (coverage 0). Now hair is tubes along its points with its radius and the points
    are spheres, like Cycles' round curves and point spheres: coverage and mean within a few
    percent."""
    scene = es._base(harness.new_scene(), 64, 48)
    es.camera(scene, (0, -6, 1.0), (math.radians(90), 0, 0), lens=35.0)
    es.light(scene, "SUN", rotation=(0.6, 0.2, 0.4), energy=2.5, angle=0.0)
    scene.firmament_render.samples = 8
    scene.cycles.samples = 32
    mat = es.principled("strands", (0.8, 0.6, 0.2), 0.5)
    curves = bpy.data.hair_curves.new("hair")
    curves.add_curves([5] * 4)
    pos = [(x + 0.3 * math.sin(z * 2), 0.2 * z, z - 0.5) for x in (-1.5, -0.5, 0.5, 1.5) for z in (0, 0.5, 1, 1.5, 2)]
    curves.position_data.foreach_set("vector", np.asarray(pos, np.float32).ravel())
    curves.attributes.new("radius", "FLOAT", "POINT").data.foreach_set("value", np.full(20, 0.08, np.float32))
    curves.materials.append(mat)
    hair = bpy.data.objects.new("hair", curves)
    scene.collection.objects.link(hair)
    cloud = bpy.data.pointclouds.new("points")
    cloud.resize(6)
    cloud.attributes["position"].data.foreach_set(
        "vector", np.asarray([(x, 0, 0.5 + 0.3 * (i % 2)) for i, x in enumerate(np.linspace(-2, 2, 6))],
                             np.float32).ravel())
    cloud.attributes.new("radius", "FLOAT", "POINT").data.foreach_set("value", np.full(6, 0.3, np.float32))
    cloud.materials.append(mat)
    points = bpy.data.objects.new("points", cloud)
    for name, shown, hidden in (("hair", hair, points), ("pointcloud", points, hair)):
        hidden.hide_render = True
        shown.hide_render = False
        ref = es.render(scene, "CYCLES", str(tmp_path / f"{name}_cycles.exr"))
        got = es.render(scene, "FIRMAMENT", str(tmp_path / f"{name}_firmament.exr"))
        check_psnr(name, ref, got)
        cov_ref, cov_got = (luminance(ref) > 0.01).mean(), (luminance(got) > 0.01).mean()
        ratio = luminance(got).mean() / luminance(ref).mean()
        print(f"{name}: coverage Cycles {cov_ref:.4f}, Firmament {cov_got:.4f}, mean ratio {ratio:.4f}")
        assert cov_ref > 0.03 and cov_got > 0.75 * cov_ref and abs(ratio - 1.0) < 0.06, (cov_ref, cov_got, ratio)
        if name == "hair":
            scene.collection.objects.link(points)
    assert report(scene)["error"] is None


# --------------------------------------------------------------------------------------------
# Lamps
# --------------------------------------------------------------------------------------------

def _lamp_floor(width=48, height=48):
    scene = es.floor_scene(harness.new_scene(), width, height)
    scene.firmament_render.samples = 1
    scene.cycles.samples = 32
    return scene


def test_nan_and_infinite_lamps_are_reported_and_left_out(tmp_path):
    """A NaN sun, an infinitely strong spot and a lamp with a NaN colour beside a plain point
    lamp: the NaN sun filled the image with NaN (every pixel). Now each is reported by name and
    left out, and the image is the point lamp's alone (Cycles blacks out the whole image or a
    channel for such lamps)."""
    scene = _lamp_floor()
    es.light(scene, "POINT", (0.0, 0.0, 1.5), energy=50.0, shadow_soft_size=0.0)
    plain = es.render(scene, "FIRMAMENT", str(tmp_path / "plain.exr"))
    es.light(scene, "SUN", rotation=(0.3, 0, 0), energy=2.0).data.energy = float("nan")
    es.light(scene, "SPOT", (0.5, 0.0, 2.0), energy=10.0).data.energy = float("inf")
    es.light(scene, "AREA", (-0.5, 0.0, 2.0), energy=10.0).data.color = (float("nan"), 1.0, 1.0)
    got = es.render(scene, "FIRMAMENT", str(tmp_path / "bad.exr"))
    assert np.isfinite(got).all()
    assert np.abs(got - plain).max() < 1e-5 * plain.max(), np.abs(got - plain).max()
    text = "\n".join(report(scene)["warnings"])
    assert report(scene)["error"] is None
    for name in ("'sun'", "'spot'", "'area'"):
        assert f"light {name}: its strength is not finite" in text, text


def test_negative_lamp_subtracts_light_like_cycles(tmp_path):
    """A lamp of -30 W beside a 50 W one: Cycles subtracts its light (the floor goes negative
    under it: measured minimum -0.46); the engine ignored it (minimum +0.008). Now it
    subtracts as in Cycles, with a warning."""
    scene = _lamp_floor()
    es.light(scene, "POINT", (0.0, 0.0, 1.5), energy=50.0, shadow_soft_size=0.0)
    es.light(scene, "POINT", (1.5, 0.0, 1.0), energy=-30.0, shadow_soft_size=0.0)
    ref = es.render(scene, "CYCLES", str(tmp_path / "cycles.exr"))
    got = es.render(scene, "FIRMAMENT", str(tmp_path / "firmament.exr"))
    assert ref.min() < -0.3 and got.min() < 0.9 * ref.min(), (ref.min(), got.min())
    # the display clips negatives: compare the light itself, shifted into view
    check_psnr("negative_lamp", ref + 0.5, got + 0.5)
    assert any("negative strength" in w and "point.001" in w for w in report(scene)["warnings"])


def _temperature(scene):
    lamp = es.light(scene, "POINT", (0.3, 0.0, 1.5), energy=40.0, shadow_soft_size=0.0)
    lamp.data.use_temperature = True
    lamp.data.temperature = 2700.0
    return lamp


def _exposed_spot(scene):
    lamp = es.light(scene, "SPOT", (0.3, 0.0, 1.5), energy=40.0, shadow_soft_size=0.2, spot_size=2.0)
    lamp.data.exposure = -1.3
    lamp.data.normalize = False


def _unnormalised_area(scene):
    es.light(scene, "AREA", (0.3, 0.0, 2.5), energy=40.0, size=0.5, size_y=0.3, shape="RECTANGLE").data.normalize = False


def _unnormalised_sun(scene):
    es.light(scene, "SUN", rotation=(0.3, 0, 0), energy=5.0, angle=math.radians(30)).data.normalize = False


def _emission_strength(scene):
    lamp = es.light(scene, "POINT", (0.3, 0.0, 1.5), energy=20.0, shadow_soft_size=0.0)
    emission = lamp.data.node_tree.nodes["Emission"]
    emission.inputs["Strength"].default_value = 2.5
    emission.inputs["Color"].default_value = (1.0, 0.5, 0.25, 1.0)


@pytest.mark.parametrize("case, setup", [("temperature", _temperature), ("exposure_unnormalised_spot", _exposed_spot),
                                         ("unnormalised_area", _unnormalised_area),
                                         ("unnormalised_sun", _unnormalised_sun),
                                         ("emission_node", _emission_strength)])
def test_lamp_temperature_exposure_and_normalize_match_cycles(tmp_path, case, setup):
    """Blender 5.3's lamp settings Cycles applies (blender/light.cpp): colour x the temperature's
    blackbody colour, x 2^exposure, x the emitter's area without Normalize, x the Emission node's
    colour and strength. Each was ignored: ratios (R, G, B) to Cycles before were 2700 K (0.52,
    1.24, 5.21), spot 4.90, area 6.67, sun 4.75, emission node (0.40, 0.80, 1.60). Now
    within 1 % per channel; the temperature's colour is Blender's blackbody, the Blackbody node's
    value in Cycles."""
    scene = _lamp_floor()
    setup(scene)
    ref = es.render(scene, "CYCLES", str(tmp_path / "cycles.exr"))
    got = es.render(scene, "FIRMAMENT", str(tmp_path / "firmament.exr"))
    ratio = got.mean(axis=(0, 1)) / ref.mean(axis=(0, 1))
    print(f"{case}: ratio to Cycles per channel {np.round(ratio, 4)}, PSNR {es.psnr(ref, got):.1f} dB")
    assert np.all(np.abs(ratio - 1.0) < 0.01), ratio
    assert report(scene)["warnings"] == []
    if case == "temperature":            # Blender's blackbody: the lamp's colour is the Blackbody node's
        lamp = next(o for o in scene.objects if o.type == "LIGHT")
        lamp.data.use_temperature = False
        tree = lamp.data.node_tree
        body = tree.nodes.new("ShaderNodeBlackbody")
        body.inputs["Temperature"].default_value = 2700.0
        tree.links.new(body.outputs["Color"], tree.nodes["Emission"].inputs["Color"])
        node = es.render(scene, "CYCLES", str(tmp_path / "blackbody_node.exr"))
        node_ratio = node.mean(axis=(0, 1)) / ref.mean(axis=(0, 1))
        print(f"Blackbody node / use_temperature in Cycles: {np.round(node_ratio, 4)}")
        assert np.all(np.abs(node_ratio - 1.0) < 0.01), node_ratio


def test_light_settings_the_engine_cannot_draw_are_warnings(tmp_path):
    """A square spot, a specular factor, an area lamp's spread and a Blackbody node in a lamp were
    dropped without a word; now each is named in a warning (and the frame still renders)."""
    scene = _lamp_floor(32, 32)
    spot = es.light(scene, "SPOT", (0.3, 0.0, 1.5), energy=40.0, spot_size=2.0)
    spot.data.use_square = True
    spot.data.specular_factor = 0.5
    area = es.light(scene, "AREA", (0.0, 0.0, 2.0), energy=40.0)
    area.data.spread = math.radians(90)
    tree = area.data.node_tree
    body = tree.nodes.new("ShaderNodeBlackbody")
    tree.links.new(body.outputs["Color"], tree.nodes["Emission"].inputs["Color"])
    img = es.render(scene, "FIRMAMENT", str(tmp_path / "warn.exr"))
    text = "\n".join(report(scene)["warnings"])
    assert report(scene)["error"] is None and img.max() > 0.05
    assert "light 'spot'" in text and "square spot" in text and "specular factor" in text, text
    assert "light 'area'" in text and "spread" in text and "Blackbody" in text, text


# --------------------------------------------------------------------------------------------
# Render settings
# --------------------------------------------------------------------------------------------

def _objects(width=64, height=48):
    scene = es.objects_scene(harness.new_scene(), width, height)
    scene.firmament_render.samples = 8
    return scene


@pytest.mark.parametrize("crop", [False, True])
def test_border_render_matches_cycles_and_the_full_frame(tmp_path, crop):  # noqa: C901
    """Render Region (use_border), with and without Crop to Render Region: begin_result got the
    full size, filling the region's smaller result raised a TypeError outside the error handling,
    and the image came out black with no message. Now the region is drawn (the same pixels as the
    full frame's) and Blender pads or crops it as it does Cycles': the rest transparent black."""
    scene = _objects()
    scene.render.image_settings.color_mode = "RGBA"
    es.render(scene, "FIRMAMENT", str(tmp_path / "full.exr"))
    full = read_rgba(str(tmp_path / "full.exr"))
    r = scene.render
    r.use_border, r.use_crop_to_border = True, crop
    r.border_min_x, r.border_max_x, r.border_min_y, r.border_max_y = 0.3, 0.8, 0.1, 0.6
    es.render(scene, "CYCLES", str(tmp_path / "cycles.exr"))
    es.render(scene, "FIRMAMENT", str(tmp_path / "firmament.exr"))
    ref, got = read_rgba(str(tmp_path / "cycles.exr")), read_rgba(str(tmp_path / "firmament.exr"))
    assert report(scene)["error"] is None
    assert got.shape == ref.shape == ((24, 32, 4) if crop else (48, 64, 4)), (got.shape, ref.shape)
    # the region: x 19..51, y 4..28 (bottom up) of the 64 x 48 frame, as Blender computes it
    x0, y0, w, h = render_engine.render_region(r, 64, 48)
    assert (x0, y0, w, h) == (19, 4, 32, 24)
    rows = slice(48 - (y0 + h), 48 - y0)
    region = got if crop else got[rows, x0:x0 + w]
    # the full frame's pixels (the sun's cascades fit the region's smaller frustum: shadow edges move a little)
    same = es.psnr(region[..., :3], full[rows, x0:x0 + w, :3])
    print(f"border: the region against the full frame's pixels {same:.1f} dB")
    assert same > 45.0, same
    if not crop:
        outside = np.ones(got.shape[:2], bool)
        outside[rows, x0:x0 + w] = False
        assert np.all(got[outside] == 0.0) and np.all(ref[outside] == 0.0)
    check_psnr("crop" if crop else "border", ref[..., :3], got[..., :3])
    assert np.abs(got[..., 3] - ref[..., 3]).mean() < 0.01


@pytest.mark.parametrize("case", ["percentage", "pixel_aspect_x", "pixel_aspect_y"])
def test_resolution_percentage_and_pixel_aspect_match_cycles(tmp_path, case):
    """Resolution % and pixel aspect (x, and y with a vertical sensor fit): the frame's size and
    the camera's projection as Cycles draws them. (These held before the multiview and border
    changes; they are here so those changes cannot break them.)"""
    scene = _objects()
    if case == "percentage":
        scene.render.resolution_percentage = 50
    elif case == "pixel_aspect_x":
        scene.render.pixel_aspect_x = 2.0
    else:
        scene.render.pixel_aspect_y = 1.5
        scene.camera.data.sensor_fit = "VERTICAL"
    ref = es.render(scene, "CYCLES", str(tmp_path / "cycles.exr"))
    got = es.render(scene, "FIRMAMENT", str(tmp_path / "firmament.exr"))
    assert got.shape == ref.shape == ((24, 32, 3) if case == "percentage" else (48, 64, 3))
    check_psnr(case, ref, got)


def test_stereo_right_eye_is_drawn_with_the_interocular_shift(tmp_path):
    """Stereo 3D multiview: render() filled one result, so the right eye was empty (black, mean 0). Now each eye is its own view (active_view_set, the eye's
    camera_model_matrix and camera_shift_x, begin_result(view=...)), as Cycles renders them: both
    eyes match Cycles' and differ from each other by the interocular shift."""
    scene = _objects()
    scene.render.use_multiview = True
    scene.render.views_format = "STEREO_3D"
    scene.camera.data.stereo.interocular_distance = 0.3
    ref_l, ref_r = es.render_views(scene, "CYCLES", str(tmp_path / "cycles"))
    got_l, got_r = es.render_views(scene, "FIRMAMENT", str(tmp_path / "firmament"))
    assert report(scene)["error"] is None
    assert luminance(got_l).mean() > 0.1 and luminance(got_r).mean() > 0.1
    left = check_psnr("stereo_left", ref_l, got_l)
    right = check_psnr("stereo_right", ref_r, got_r)
    # the eyes differ as Cycles' do: each is far closer to its own eye than to the other
    assert es.psnr(got_l, got_r) < min(left, right) - 8.0
    assert es.psnr(ref_r, got_l) < right - 8.0 and es.psnr(ref_l, got_r) < left - 8.0


PANORAMAS = {
    "EQUIRECTANGULAR": {},
    "FISHEYE_EQUIDISTANT": {"fisheye_fov": math.radians(160)},
    "FISHEYE_EQUISOLID": {"fisheye_lens": 8.0, "fisheye_fov": math.radians(180)},
    "FISHEYE_LENS_POLYNOMIAL": {},
    "MIRRORBALL": {},
    "EQUIANGULAR_CUBEMAP_FACE": {},
    "CENTRAL_CYLINDRICAL": {},
}


@pytest.mark.parametrize("kind", sorted(PANORAMAS))
def test_panoramic_cameras_match_cycles(tmp_path, kind):
    """Panoramic cameras of every Blender 5.3 projection: drawn as a perspective camera before,
    silently (5.9 to 13.6 dB against Cycles: equirectangular 10.0, fisheye equidistant 8.5). Now the scene
    is drawn into the cube faces the panorama sees and resampled along the camera's projection
    (core/panorama.py): each within a few dB of the engine's perspective agreement."""
    scene = _objects(64, 32 if kind == "EQUIRECTANGULAR" else 48)
    es.light(scene, "POINT", (0, -3, 2), energy=100.0)
    scene.world.node_tree.nodes["Background"].inputs["Color"].default_value = (0.05, 0.08, 0.12, 1)
    cam = scene.camera
    cam.location, cam.rotation_euler = (0, -3.5, 1.2), (math.radians(80), 0, math.radians(10))
    cam.data.type = "PANO"
    cam.data.panorama_type = kind
    for k, v in PANORAMAS[kind].items():
        setattr(cam.data, k, v)
    ref = es.render(scene, "CYCLES", str(tmp_path / "cycles.exr"))
    got = es.render(scene, "FIRMAMENT", str(tmp_path / "firmament.exr"))
    assert report(scene)["error"] is None and report(scene)["warnings"] == []
    check_psnr(kind, ref, got)
    assert abs(luminance(got).mean() / luminance(ref).mean() - 1.0) < 0.09


def test_panorama_depth_is_the_distance_along_the_ray(tmp_path):
    """The Depth pass of an equirectangular render: Cycles writes the distance along each ray for
    panoramas; the faces' view depth is converted to it."""
    scene = _objects(64, 32)
    cam = scene.camera
    cam.location = (0, -3.5, 1.2)
    cam.data.type = "PANO"
    cam.data.panorama_type = "EQUIRECTANGULAR"
    scene.view_layers[0].use_pass_z = True
    depths = {}
    for engine in ("CYCLES", "FIRMAMENT"):
        scene.render.engine = engine
        scene.render.image_settings.media_type = "MULTI_LAYER_IMAGE"
        path = str(tmp_path / f"{engine}.exr")
        scene.render.filepath = path
        bpy.ops.render.render(write_still=True)
        f = OpenEXR.File(path, separate_channels=True)
        depths[engine] = next(np.asarray(ch.pixels, np.float64) for part in f.parts
                              for name, ch in part.channels.items() if name.endswith("Depth.Z"))
    ref, got = depths["CYCLES"], depths["FIRMAMENT"]
    hit = (ref < 1e5) & (got < 1e5)
    inner = hit & np.roll(hit, 1, 0) & np.roll(hit, -1, 0) & np.roll(hit, 1, 1) & np.roll(hit, -1, 1)
    rel = np.abs(got - ref)[inner] / ref[inner]
    print(f"panorama depth: median relative error {np.median(rel):.4f}")
    assert inner.mean() > 0.3 and np.median(rel) < 0.01, (inner.mean(), np.median(rel))
