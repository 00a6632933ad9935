"""The demo scene shared by `make demo` and `make bench`: a few objects, a camera, the rig and a weather day.

Call `build(bpy)` after the extension is installed. The day: 24 hours over frames 1..241
(one hour every 10 frames) in Kyoto, with a clear dawn, clouds by noon, a storm in the
afternoon, fog in the evening and a clear night.
"""
import math
import os

DAY_TRACK = (  # (frame, preset stem, transition frames)
    (1, "clear", 0.0),
    (70, "partly_cloudy", 20.0),
    (130, "storm", 25.0),
    (175, "fog", 20.0),
    (215, "clear_night", 15.0),
)


def build(bpy, resolution=(320, 180)):
    from bl_ext.user_default.firmament.addon import presets

    bpy.ops.wm.read_homefile(use_empty=True)
    scene = bpy.context.scene
    scene.render.resolution_x, scene.render.resolution_y = resolution
    scene.render.resolution_percentage = 100
    scene.render.fps, scene.render.fps_base = 24, 1.0
    scene.frame_start, scene.frame_end = 1, 241

    bpy.ops.mesh.primitive_plane_add(size=60)
    ground = bpy.context.object
    ground.name = "Ground"
    mat = bpy.data.materials.new("Ground")
    bsdf = mat.node_tree.nodes.get("Principled BSDF")
    bsdf.inputs["Base Color"].default_value = (0.18, 0.16, 0.13, 1.0)
    bsdf.inputs["Roughness"].default_value = 0.9
    ground.data.materials.append(mat)
    for i, (prim, loc, colour) in enumerate((
            ("cube", (-2.4, 1.0, 1.0), (0.6, 0.1, 0.08)),
            ("uv_sphere", (0.0, 0.0, 1.0), (0.8, 0.8, 0.8)),
            ("monkey", (2.4, 1.2, 1.0), (0.1, 0.3, 0.6)))):
        getattr(bpy.ops.mesh, f"primitive_{prim}_add")(location=loc)
        obj = bpy.context.object
        if prim != "cube":
            bpy.ops.object.shade_smooth()
        m = bpy.data.materials.new(f"Obj{i}")
        b = m.node_tree.nodes.get("Principled BSDF")
        b.inputs["Base Color"].default_value = (*colour, 1.0)
        b.inputs["Roughness"].default_value = 0.35
        obj.data.materials.append(m)
    cam_data = bpy.data.cameras.new("Camera")
    cam_data.lens = 24
    cam = bpy.data.objects.new("Camera", cam_data)
    scene.collection.objects.link(cam)
    cam.location = (0.0, -9.0, 2.2)
    cam.rotation_euler = (math.radians(84), 0.0, 0.0)
    scene.camera = cam

    props = scene.firmament
    props.latitude, props.longitude = 35.0116, 135.7681   # Kyoto
    props.year, props.month, props.day = 2016, 9, 30      # FFXV's release date
    props.utc_offset, props.use_dst = 9.0, False
    props.time_mode = 'RATE'
    props.time_of_day = 0.0
    props.hours_per_second = 24.0 / (240 / 24.0)          # 24 h over 240 frames at 24 fps
    bpy.ops.firmament.rig_add()
    stems = {os.path.splitext(os.path.basename(p))[0]: p for _, p in presets.preset_files()}
    for frame, stem, transition in DAY_TRACK:
        bpy.ops.firmament.weather_load(filepath=stems[stem])
        name = props.weathers[props.weather_index].name
        bpy.ops.firmament.weather_key_add(weather=name, transition=transition, frame=frame)
    scene.frame_set(1)
    return scene
