"""The FIRMAMENT RenderEngine: one pipeline (addon/engine/pipeline.py) for the viewport and F12.

Final renders (`render`, with `bl_use_gpu_context`) draw `samples` jittered frames and average
them (TAA's accumulation), then write Combined and, when the view layer asks for them, Depth,
Normal and Diffuse Color: for every view of the frame (each eye of a stereo or multiview render,
through Blender's multiview API as Cycles uses it), of the render region only when Render Region
is on (Blender pads or crops it), a panoramic camera through cube faces (addon/engine/panorama.py). The viewport keeps Blender's split: `view_update` syncs the scene,
`view_draw` only draws (addon/engine/viewport.py); the pipeline, its targets and the GPU scene
live across redraws: geometry is re-extracted only for objects the depsgraph reports as changed;
while nothing moves it keeps accumulating jittered frames (up to `viewport_samples`) and then stops
redrawing. Its output goes through Blender's display transform
(`bind_display_space_shader`) like Cycles' and EEVEE's.

Errors never escape: a shader that does not compile, a bad node setup or a missing image is
reported (`self.report`, and in the Render properties panel through `last_report`), and the frame
shows what could be drawn - or, when nothing could, a magenta error frame, never a silent black one.
"""
import time
import traceback

import bpy
import numpy as np
from bpy.props import BoolProperty, EnumProperty, FloatProperty, IntProperty, PointerProperty

from . import panorama as panorama_mod
from . import pipeline as pipeline_mod
from . import shaders
from . import sync as sync_mod
from .viewport import ViewportSession

ENGINE_ID = "FIRMAMENT"
ERROR_COLOR = (1.0, 0.0, 1.0, 1.0)

# scene name -> {"warnings": [...], "error": str | None, "timings": {...}, "time": float}
last_report = {}


class FirmamentRenderSettings(bpy.types.PropertyGroup):
    samples: IntProperty(name="Render Samples", default=8, min=1, max=256,
                         description="Jittered frames averaged for a final render (temporal antialiasing)")
    viewport_samples: IntProperty(name="Viewport Samples", default=16, min=1, max=256,
                                  description="Jittered frames the viewport accumulates while nothing moves")
    shadow_resolution: IntProperty(name="Cascade Size", default=1024, min=128, max=4096,
                                   description="Resolution of each of the sun's 4 shadow cascades")
    local_shadow_resolution: IntProperty(name="Local Tile Size", default=512, min=64, max=2048,
                                         description="Resolution of a local light's shadow tile (a point light uses 6)")
    use_taa: BoolProperty(name="Temporal Antialiasing", default=True)
    use_ssr: BoolProperty(name="Screen-Space Reflections", default=True,
                          description="Reflect what is on screen in smooth surfaces (a ray march per pixel; "
                                      "off: the sky's reflection only)")
    show_timings: BoolProperty(name="Pass Timings", default=False,
                               description="Wait for the GPU after every pass and show the passes' times "
                                           "(slows rendering a little)")
    use_ssao: BoolProperty(name="Screen-Space AO", default=True,
                           description="Occlude the world's diffuse light by screen-space ambient occlusion "
                                       "(half resolution, 8 samples, within the world's AO distance)")
    use_ao_spheres: BoolProperty(name="AO Spheres", default=True,
                                 description="Occlude the world's diffuse light by the objects' AO spheres")
    fog_froxel_px: IntProperty(name="Froxel Size", default=12, min=2, max=64, subtype='PIXEL',
                               description="Pixels per froxel of the volumetric fog's view-aligned grid (the talk: "
                                           "160 x 90 at 1080p, 12 pixels); smaller is sharper light shafts, slower")
    fog_slices: IntProperty(name="Fog Slices", default=64, min=8, max=256,
                            description="Depth slices of the volumetric fog's grid")
    fog_range: FloatProperty(name="Fog Range", default=100.0, min=1.0, max=10000.0, subtype='DISTANCE', unit='LENGTH',
                             description="How far the volumetric (near) fog's grid reaches; the far fog lies beyond")
    fog_distribution: FloatProperty(name="Slice Distribution", default=1.0, min=0.0, max=1.0, subtype='FACTOR',
                                    description="0: even slices; 1: exponential (detail near the camera, Wronski's)")
    debug_view: EnumProperty(name="Debug View", default="NONE", items=(
        ("NONE", "None", "The lit image", 0),
        ("LIGHT_COUNT", "Lights per Cluster", "Heat map of the local lights listed in each pixel's cluster", 1),
        ("CASCADES", "Shadow Cascades", "The sun cascade each pixel reads", 2),
        ("SSR", "SSR Hit Mask", "Screen-space reflections: green where a reflected ray found the screen "
                                "(brightness its weight), red where a smooth surface's ray missed", 3),
        ("AO", "Ambient Occlusion", "The AO pass's visibility: SSAO times the AO spheres", 4),
        ("PROBES", "Probe Irradiance", "A white diffuse surface lit by the world alone: the probe grids "
                                       "blended over the sky, with AO", 5),
    ))


def settings_of(scene, viewport=False):
    props = getattr(scene, "firmament_render", None)
    s = pipeline_mod.Settings()
    if props is not None:
        s.samples = props.viewport_samples if viewport else props.samples
        s.shadow_resolution = props.shadow_resolution
        s.local_shadow_resolution = props.local_shadow_resolution
        s.taa = props.use_taa
        s.ssr = props.use_ssr
        s.debug_view = props.debug_view
        s.profile = props.show_timings
        s.ssao = props.use_ssao
        s.ao_spheres = props.use_ao_spheres
        s.fog_froxel_px, s.fog_slices = props.fog_froxel_px, props.fog_slices
        s.fog_range, s.fog_distribution = props.fog_range, props.fog_distribution
    world = scene.world
    s.ao_distance = float(world.light_settings.distance) if world is not None else 1.0
    s.film_transparent = bool(scene.render.film_transparent) and not viewport
    s.amortise_sky_env = viewport
    return s


def _record(scene_name, **values):
    entry = last_report.setdefault(scene_name, {"warnings": [], "error": None, "timings": {}})
    entry.update(values, time=time.time())


class FirmamentRenderEngine(bpy.types.RenderEngine):
    bl_idname = ENGINE_ID
    bl_label = "Firmament"
    bl_use_preview = False
    bl_use_gpu_context = True
    bl_use_shading_nodes_custom = False
    bl_use_eevee_viewport = False

    def __init__(self, *args, **kwargs):
        super().__init__(*args, **kwargs)
        self.pipeline = None          # the final render's
        self._frame_data = None       # the scene synced once for all the views of a final render
        self.scene_sync = sync_mod.SceneSync()
        self.viewport = ViewportSession()
        self.update_error = None      # why the last view_update failed
        self.failed = None            # the last message printed (printed once)

    # ---------------------------------------------------------------- passes
    def update_render_passes(self, scene=None, renderlayer=None):
        self.register_pass(scene, renderlayer, "Combined", 4, "RGBA", "COLOR")
        if renderlayer.use_pass_z:
            self.register_pass(scene, renderlayer, "Depth", 1, "Z", "VALUE")
        if renderlayer.use_pass_normal:
            self.register_pass(scene, renderlayer, "Normal", 3, "XYZ", "VECTOR")
        if renderlayer.use_pass_diffuse_color:
            self.register_pass(scene, renderlayer, "Diffuse Color", 3, "RGB", "COLOR")

    # ---------------------------------------------------------------- final render
    def render(self, depsgraph):
        """F12: every view of the frame (one, or each eye of a stereo / multiview render, through
        Blender's multiview API as Cycles does: active_view_set, camera_model_matrix,
        camera_shift_x, begin_result(view=...)), each the border region when the render has one."""
        scene = depsgraph.scene
        full_w, full_h = self.resolution_x, self.resolution_y
        result = self.begin_result(0, 0, full_w, full_h)
        if result is None:
            self.report({"ERROR"}, "Firmament: Blender gave no render result (an empty border?)")
            return
        views = [v.name for v in result.views] or [""]
        region = render_region(scene.render, full_w, full_h, (result.resolution_x, result.resolution_y))
        multiview = len(views) > 1
        if multiview:
            self.end_result(result, cancel=True)
        self._frame_data = None
        warnings, error, timings, t0 = [], None, {}, time.perf_counter()
        for index, view in enumerate(views):
            if multiview:
                self.active_view_set(view)
                result = self.begin_result(0, 0, full_w, full_h, view=view)
            layer = result.layers[0]
            try:
                combined, aux = self._render_view(depsgraph, region, view if multiview else None,
                                                  (index, len(views)))
            except Exception as exc:      # noqa: BLE001 - nothing may escape into Blender
                error = _describe(exc)
                self.report({"ERROR"}, f"Firmament: {error}")
                _fill(layer.passes["Combined"], np.tile(np.array(ERROR_COLOR, np.float32),
                                                        (region[3], region[2], 1)))
                self.end_result(result)
                continue
            _fill(layer.passes["Combined"], combined)
            if aux is not None:
                depth, normal, albedo = aux
                for name, values in (("Depth", depth[..., None]), ("Normal", normal), ("Diffuse Color", albedo)):
                    target = _pass(layer, name)
                    if target is not None:
                        _fill(target, values)
            self.end_result(result)
            if self.pipeline is not None:
                timings = dict(self.pipeline.timings)
            if self.test_break():
                break
        data = self._frame_data
        if data is not None:
            warnings = list(data.warnings)
            for line in warnings[:8]:
                self.report({"WARNING"}, f"Firmament: {line}")
        _record(scene.name, warnings=warnings, error=error, timings=timings,
                render_seconds=time.perf_counter() - t0)
        self._frame_data = None

    def _render_view(self, depsgraph, region, view, progress):
        """(combined, aux) of one view (None: the only one) of the frame's `region`."""
        scene = depsgraph.scene_eval
        cam_obj = scene.camera
        if cam_obj is None:
            raise RuntimeError("the scene has no active camera")
        r = scene.render
        full_w, full_h = self.resolution_x, self.resolution_y
        matrix = shift_x = None
        notes = []
        if view is not None:
            spherical = cam_obj.data.type == "PANO" and bool(self.use_spherical_stereo(cam_obj))
            matrix = self.camera_model_matrix(cam_obj, use_spherical_stereo=False)
            shift_x = self.camera_shift_x(cam_obj, use_spherical_stereo=False)
            if spherical:
                notes.append(f"camera '{cam_obj.name}': spherical stereo is drawn as one panorama per eye from "
                             "the eye's position (without Cycles' per-direction eye offset)")
        camera = sync_mod.camera_from_object(cam_obj, depsgraph, full_w, full_h, r.pixel_aspect_x, r.pixel_aspect_y,
                                             matrix=matrix, shift_x=shift_x, region=region)
        data = self._frame_data
        if data is None:
            data = self._frame_data = self.scene_sync.sync(depsgraph, camera)
            self.pipeline = pipeline_mod.Pipeline(settings_of(scene))
        data.camera = camera
        for note in notes:
            if note not in data.warnings:
                data.warnings.append(note)
        pipe = self.pipeline
        settings = pipe.settings
        samples = settings.samples if settings.taa else 1
        want_aux = any(getattr(depsgraph.view_layer_eval, attr)
                       for attr in ("use_pass_z", "use_pass_normal", "use_pass_diffuse_color"))
        index, count = progress
        if cam_obj.data.type == "PANO":
            return panorama_mod.render_panorama(pipe, data, cam_obj.data, camera, (full_w, full_h),
                                                (r.pixel_aspect_x, r.pixel_aspect_y), region, samples, want_aux,
                                                self.test_break,
                                                lambda f: self.update_progress((index + f) / count))
        return pipe.render_image(data, region[2], region[3], samples, with_aux=want_aux, test_break=self.test_break,
                                 progress=lambda k: self.update_progress((index + k / samples) / count))

    # ---------------------------------------------------------------- viewport
    def view_update(self, context, depsgraph):
        """Sync the changed scene (Blender calls this on every depsgraph change, before drawing)."""
        try:
            self.viewport.update(depsgraph)
            self.update_error = None
        except Exception as exc:  # noqa: BLE001
            self.update_error = _describe(exc)

    def view_draw(self, context, depsgraph):
        """Draw only: the camera, the pipeline's next sample or the resolved frame (addon/engine/viewport.py)."""
        import gpu
        scene = depsgraph.scene_eval
        region = context.region
        w, h = region.width, region.height
        try:
            if self.update_error is not None:
                raise RuntimeError(self.update_error)
            camera = sync_mod.camera_from_region(context.region_data, context.space_data)
            settings = settings_of(scene, viewport=True)
            tex, more = self.viewport.draw(depsgraph, camera, w, h, settings)
            data = self.viewport.scene_data
            _record(scene.name, warnings=viewport_notes(scene, context.region_data.view_perspective) + list(data.warnings),
                    error=None, timings=dict(self.viewport.pipeline.timings))
            self._draw_texture(scene, tex, w, h)
            if more:
                self.tag_redraw()
        except Exception as exc:  # noqa: BLE001
            message = _describe(exc)
            if message != self.failed:
                self.failed = message
                print(f"Firmament viewport: {message}")
            _record(scene.name, error=message)
            gpu.state.blend_set("NONE")
            fb = gpu.state.active_framebuffer_get()
            fb.clear(color=ERROR_COLOR)

    def _draw_texture(self, scene, tex, w, h):
        import gpu
        from gpu_extras.presets import draw_texture_2d
        gpu.state.blend_set("ALPHA_PREMULT")
        self.bind_display_space_shader(scene)
        draw_texture_2d(tex, (0, 0), w, h)
        self.unbind_display_space_shader()
        gpu.state.blend_set("NONE")


def viewport_notes(scene, view_perspective):
    """What the viewport says it draws differently from F12: a panoramic camera's view through the
    camera is drawn as Blender's viewport frames it (a perspective view), the panorama only in
    final renders (addon/engine/panorama.py)."""
    cam = scene.camera
    if view_perspective != "CAMERA" or cam is None or cam.type != "CAMERA" or cam.data.type != "PANO":
        return []
    kind = cam.data.panorama_type.replace("_", " ").lower()
    return [f"camera '{cam.name}': the viewport draws this {kind} camera as a perspective view; "
            "F12 renders the panorama"]


def render_region(render, width, height, result_size=None):
    """(x0, y0, w, h): the pixels of the width x height frame this render draws - the whole frame,
    or with Render Region (use_border) Blender's own region (render_init_from_main: border x size in
    single precision, truncated), which is also what its render result holds (Crop to Render Region
    only decides whether Blender saves the region alone or the frame with the rest transparent).
    `result_size` is the size of the result Blender made: it wins when the two disagree."""
    x0, y0, x1, y1 = 0, 0, width, height
    if render.use_border:
        f = np.float32
        x0, x1 = int(f(render.border_min_x) * f(width)), int(f(render.border_max_x) * f(width))
        y0, y1 = int(f(render.border_min_y) * f(height)), int(f(render.border_max_y) * f(height))
    w, h = x1 - x0, y1 - y0
    if result_size is not None and tuple(result_size) != (w, h):
        w, h = result_size
        x0, y0 = min(max(x0, 0), width - w), min(max(y0, 0), height - h)
    return (int(x0), int(y0), int(w), int(h))


def _pass(layer, name):
    for p in layer.passes:
        if p.name == name:
            return p
    return None


def _fill(render_pass, pixels):
    """Write (H, W, C>=channels) float pixels (bottom row first) into a render pass."""
    ch = render_pass.channels
    a = np.ascontiguousarray(np.asarray(pixels, np.float32)[..., :ch])
    render_pass.rect.foreach_set(a.ravel())


def _describe(exc):
    if isinstance(exc, shaders.ShaderSourceError):
        return f"shader error: {exc}"
    text = f"{type(exc).__name__}: {exc}"
    tb = traceback.extract_tb(exc.__traceback__)
    if tb:
        frame = tb[-1]
        text += f" (in {frame.name}, {frame.filename.rsplit('/', 1)[-1]}:{frame.lineno})"
    return text


# ---------------------------------------------------------------------------------------------
# Panels: Blender's own panels for the engine, and Firmament's render settings
# ---------------------------------------------------------------------------------------------

# EEVEE's own settings and what the engine does not draw (light probes, Freestyle) stay hidden; the
# view-layer pass panels stay (Z, Normal and Diffuse Color are written; other passes are not).
EXCLUDED_PANEL_PREFIXES = ("RENDER_PT_eevee", "SCENE_PT_eevee", "DATA_PT_lightprobe", "RENDER_PT_freestyle",
                           "VIEWLAYER_PT_freestyle")
_compat_added = []


def _compat_panels():
    for name in dir(bpy.types):
        cls = getattr(bpy.types, name, None)
        engines = getattr(cls, "COMPAT_ENGINES", None)
        if isinstance(engines, set) and "BLENDER_EEVEE" in engines and not name.startswith(EXCLUDED_PANEL_PREFIXES):
            yield engines


class RENDER_PT_firmament(bpy.types.Panel):
    bl_label = "Firmament"
    bl_space_type = "PROPERTIES"
    bl_region_type = "WINDOW"
    bl_context = "render"
    COMPAT_ENGINES = {ENGINE_ID}

    @classmethod
    def poll(cls, context):
        return context.engine in cls.COMPAT_ENGINES

    def draw(self, context):
        layout = self.layout
        layout.use_property_split = True
        props = context.scene.firmament_render
        col = layout.column()
        col.prop(props, "samples")
        col.prop(props, "viewport_samples")
        col.prop(props, "use_taa")
        col.prop(props, "use_ssr")
        col = layout.column(heading="Shadows")
        col.prop(props, "shadow_resolution")
        col.prop(props, "local_shadow_resolution")
        col = layout.column(heading="Ambient Occlusion")
        col.prop(props, "use_ssao")
        col.prop(props, "use_ao_spheres")
        if context.scene.world is not None:
            col.prop(context.scene.world.light_settings, "distance", text="AO Distance")
        col = layout.column(heading="Volumetric Fog")
        col.prop(props, "fog_froxel_px")
        col.prop(props, "fog_slices")
        col.prop(props, "fog_range")
        col.prop(props, "fog_distribution")
        layout.prop(props, "debug_view")
        layout.prop(props, "show_timings")
        layout.operator("firmament.bake_node_textures", icon='TEXTURE')
        report = last_report.get(context.scene.name)
        if report:
            if report.get("error"):
                box = layout.box()
                box.alert = True
                box.label(text=report["error"], icon="ERROR")
            for line in report.get("warnings", [])[:12]:
                layout.label(text=line, icon="INFO")
            timings = report.get("timings") or {}
            if timings:
                layout.label(text="  ".join(f"{k} {v * 1000:.1f} ms" for k, v in timings.items()))


CLASSES = (FirmamentRenderSettings, FirmamentRenderEngine, RENDER_PT_firmament)


def register():
    for cls in CLASSES:
        bpy.utils.register_class(cls)
    bpy.types.Scene.firmament_render = PointerProperty(type=FirmamentRenderSettings)
    for engines in _compat_panels():
        if ENGINE_ID not in engines:
            engines.add(ENGINE_ID)
            _compat_added.append(engines)


def unregister():
    for engines in _compat_added:
        engines.discard(ENGINE_ID)
    _compat_added.clear()
    del bpy.types.Scene.firmament_render
    for cls in reversed(CLASSES):
        bpy.utils.unregister_class(cls)
    shaders.clear_cache()
