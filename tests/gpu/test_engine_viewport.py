"""The pipeline as the viewport drives it: resources kept across redraws, TAA accumulating while
nothing moves (the exact mean of the jittered frames), reprojection with neighbourhood clipping
when the camera moves, and a mesh re-extracted only when its object changed."""

import bpy
import numpy as np

import engine_scenes as es
import harness

from bl_ext.user_default.firmament.addon.engine import pipeline, sync
from bl_ext.user_default.firmament.core import taa


def _setup(width=64, height=48):
    scene = es.shadow_scene(harness.new_scene(), width, height)
    depsgraph = bpy.context.evaluated_depsgraph_get()
    cam = sync.camera_from_object(scene.camera.evaluated_get(depsgraph), depsgraph, width, height)
    scene_sync = sync.SceneSync()
    return scene, depsgraph, cam, scene_sync, scene_sync.sync(depsgraph, cam)


def test_static_view_accumulates_exact_mean_of_jittered_frames():
    # SSR off: its reflections come from the previous frame (a history of their own), so with it
    # frame k is not an independent jittered frame; what is under test is the TAA's accumulation
    scene, depsgraph, cam, _, data = _setup()
    w, h = 64, 48
    pipe = pipeline.Pipeline(pipeline.Settings(ssr=False))
    frames = []
    singles = []
    for k in range(6):
        pipe.render_frame(data, w, h)
        frames.append(pipe.read_output())
        # the same jittered frame alone (fresh pipeline, same jitter index)
        single = pipeline.Pipeline(pipeline.Settings(taa=False, ssr=False))
        jitter = (0.0, 0.0) if k == 0 else tuple(taa.jitter_sequence(64)[k % 64])
        d2 = sync.SceneData(**{**data.__dict__, "camera": sync.CameraData(
            view=cam.view, proj=taa.jittered_projection(cam.proj, jitter, w, h), near=cam.near, far=cam.far,
            ortho=cam.ortho, position=cam.position)})
        single.render_frame(d2, w, h)
        singles.append(single.read_output())
    assert pipe.samples == 6
    mean = np.mean(singles, axis=0)
    assert np.abs(frames[-1] - mean).max() < 2e-3 * mean.max()
    # converging: the last frame changes the image less than the second did
    assert np.abs(frames[5] - frames[4]).mean() < np.abs(frames[1] - frames[0]).mean()
    # the batches were built once and kept
    batches = {k: id(v[1]) for k, v in pipe.gpu_scene.batches.items()}
    pipe.render_frame(data, w, h)
    assert batches == {k: id(v[1]) for k, v in pipe.gpu_scene.batches.items()}


def test_camera_move_reprojects_and_clips_instead_of_smearing():
    scene, depsgraph, cam, _, data = _setup()
    w, h = 64, 48
    pipe = pipeline.Pipeline(pipeline.Settings())
    for _ in range(4):
        pipe.render_frame(data, w, h)
    before = pipe.read_output()
    # move the camera: the history is reprojected, not averaged in place
    scene.camera.location.x += 0.4
    bpy.context.view_layer.update()
    cam2 = sync.camera_from_object(scene.camera.evaluated_get(depsgraph), depsgraph, w, h)
    data.camera = cam2
    pipe.render_frame(data, w, h)
    assert pipe.frame.clip and 0.0 < pipe.frame.alpha < 0.5
    assert not np.allclose(pipe.frame.reproject, np.eye(4))
    got = pipe.read_output()
    fresh = pipeline.Pipeline(pipeline.Settings(taa=False))
    fresh.render_frame(data, w, h)
    ref = fresh.read_output()
    # close to a clean frame of the new view, much closer than the old view's image is
    err = np.abs(got - ref)[..., :3].mean()
    stale = np.abs(before - ref)[..., :3].mean()
    assert err < 0.05 * ref[..., :3].mean() and err < 0.5 * stale, (err, stale)


def test_unchanged_objects_keep_their_extracted_mesh():
    scene, depsgraph, cam, scene_sync, data = _setup()
    before = dict(scene_sync.meshes)
    data2 = scene_sync.sync(depsgraph, cam)
    assert all(data2.meshes[k] is v for k, v in before.items())
    assert len(data2.instances) == len(data.instances) >= 4


def test_ortho_view_with_near_plane_behind_the_eye_culls_lights_correctly():
    """A 3D View in orthographic mode clips from behind the eye (near < 0): the clusters shift
    their depth range and still miss no lamp."""
    scene = es.many_lights_scene(harness.new_scene(), 64, 48)
    depsgraph = bpy.context.evaluated_depsgraph_get()
    cam = sync.camera_from_object(scene.camera.evaluated_get(depsgraph), depsgraph, 64, 48)
    half_w, half_h, near, far = 8.0, 6.0, -40.0, 40.0
    proj = np.eye(4)
    proj[0, 0], proj[1, 1] = 1 / half_w, 1 / half_h
    proj[2, 2], proj[2, 3] = -2 / (far - near), -(far + near) / (far - near)
    assert np.allclose(pipeline.clusters.projection_depth_range(proj), (near, far))
    view_cam = sync.CameraData(view=cam.view, proj=proj, near=near, far=far, ortho=True, position=cam.position)
    data = sync.SceneSync().sync(depsgraph, view_cam)
    images = []
    for clustered in (True, False):
        pipe = pipeline.Pipeline(pipeline.Settings(taa=False, clustered=clustered))
        pipe.render_frame(data, 64, 48)
        images.append(pipe.read_output()[..., :3])
    assert images[1].max() > 0.3
    assert np.abs(images[0] - images[1]).max() < 1e-4 * images[1].max()


def test_camera_move_redoes_only_camera_work_and_matches_a_fresh_render():
    """Orbiting keeps the local lights' shadow tiles and the light / IES / world textures, redoes
    the sun's cascades and the clusters, and gives exactly what a fresh pipeline draws there."""
    scene, depsgraph, cam, _, data = _setup()
    w, h = 64, 48
    pipe = pipeline.Pipeline(pipeline.Settings(taa=False, ssr=False))
    pipe.render_frame(data, w, h)
    cull = pipe.pass_named("cull")
    shadows = pipe.pass_named("shadows")
    lights_tex, local_key, sun_key = cull.scene_buffers["lights_buf"], shadows.local_key, shadows.sun_key
    scene.camera.location.x -= 0.7
    scene.camera.rotation_euler.z += 0.15
    bpy.context.view_layer.update()
    data.camera = sync.camera_from_object(scene.camera.evaluated_get(depsgraph), depsgraph, w, h)
    pipe.render_frame(data, w, h)
    assert cull.scene_buffers["lights_buf"] is lights_tex and shadows.local_key == local_key
    assert shadows.sun_key != sun_key
    got = pipe.read_output()
    fresh = pipeline.Pipeline(pipeline.Settings(taa=False, ssr=False))
    fresh.render_frame(data, w, h)
    assert np.abs(got - fresh.read_output()).max() < 1e-5


def test_view_draw_does_no_sync_work_on_a_still_frame():
    """Blender's split: view_update syncs, view_draw only draws. A still view accumulates its
    samples, then returns the resolved frame without rendering or syncing; an edit is synced once
    by the next update and shows in the next draw."""
    from bl_ext.user_default.firmament.addon.engine import viewport
    scene, depsgraph, cam, _, _data = _setup()
    w, h = 64, 48
    session = viewport.ViewportSession()
    session.update(depsgraph)
    settings = pipeline.Settings(samples=4)
    calls = []
    real_sync = session.scene_sync.sync
    session.scene_sync.sync = lambda *a, **k: calls.append(1) or real_sync(*a, **k)
    more = True
    draws = 0
    while more:
        _tex, more = session.draw(depsgraph, cam, w, h, settings)
        draws += 1
    assert draws == 4 and session.pipeline.samples == 4
    first = session.pipeline.read_output()
    for _ in range(3):                                  # still: nothing synced, nothing rendered
        _tex, more = session.draw(depsgraph, cam, w, h, settings)
        assert not more
    assert calls == [] and session.syncs == 1 and session.pipeline.samples == 4
    assert np.array_equal(session.pipeline.read_output(), first)
    # an edit: the next update syncs (once), the next draw starts over with it
    cube = next(o for o in scene.objects if o.type == "MESH" and o.name.startswith("Cube"))
    cube.location.x += 0.5
    bpy.context.view_layer.update()
    session.update(bpy.context.evaluated_depsgraph_get())
    assert session.syncs == 2 and session.pipeline.samples == 0
    session.draw(depsgraph, cam, w, h, settings)
    assert calls == [1] and not np.array_equal(session.pipeline.read_output(), first)


def test_a_panoramic_camera_view_says_the_viewport_draws_it_in_perspective():
    """Issue 13: a panoramic camera was drawn in perspective in the viewport without a word (F12
    renders the panorama). The viewport's messages now say so, through the camera only."""
    from bl_ext.user_default.firmament.addon.engine import render_engine
    scene = harness.new_scene()
    cam = es.camera(scene, (0, 0, 1), (1.2, 0, 0))
    assert render_engine.viewport_notes(scene, "CAMERA") == []
    cam.data.type = "PANO"
    cam.data.panorama_type = "EQUIRECTANGULAR"
    notes = render_engine.viewport_notes(scene, "CAMERA")
    assert len(notes) == 1 and "equirectangular" in notes[0] and "perspective" in notes[0], notes
    assert render_engine.viewport_notes(scene, "PERSP") == []
