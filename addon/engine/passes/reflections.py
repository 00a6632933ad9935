"""reflections: the scene's baked time-of-day reflection probes (SceneData.reflection_probes,
addon.reflection_probes.engine_probe) for the lit passes (the talk's "Specular Reflection"): their
prefiltered atlases (core.reflection_probe.engine_atlas) stacked into one texture `refl_atlas`
under a header row with their boxes, fades and capture points and the current sky colour D_r
(core.reflection_probe.engine_texture; reflection_probe_lib.glsl reads it). Uploaded only when a
bake, the probe set, a box or the sky changes, never per frame otherwise. D_r is the constant term of the sky's radiance SH taken as the
bake takes it (addon.reflection_probes.sky_coeffs_of_frame; a grey unit sky without the Firmament
sky, as the bake), so a bake relights with the hour. Writes `reflections`."""
import numpy as np

from ..frame_graph import Bindings, RenderPass
from ..gpu_scene import float_texture
from ..resources import pack_sky_data
from ....core import reflection_probe, sky_lut


def sky_colour(env):
    """D_r of the frame (3,): the sky colour the bake divided out, today's."""
    from ...reflection_probes import sky_coeffs_of_frame
    from ...reflection_bake import sky_colour as colour_of
    frame = env.sky_frame if env is not None else None
    return colour_of(sky_coeffs_of_frame(frame, env.luts if frame is not None else None))


class ReflectionsPass(RenderPass):
    name = "reflections"
    reads = ("scene", "gpu_scene")
    writes = ("reflections",)

    def __init__(self):
        self._key = None
        self._atlas = None
        self._sky = (None, None)
        self.uploads = 0             # how many times the texture was uploaded (tests)
        self.probe_count = 0

    def _sky_colour(self, env):
        frame = env.sky_frame if env is not None else None
        key = (id(env.luts), pack_sky_data(frame, sky_lut.SUN_COUNT).tobytes()) if frame is not None else None
        if self._sky[0] != key or self._sky[1] is None:
            self._sky = (key, sky_colour(env))
        return self._sky[1]

    def run(self, frame):
        scene = frame.read("scene")
        probes = list(getattr(scene, "reflection_probes", None) or [])[:reflection_probe.MAX_ENGINE_PROBES]
        if not probes:
            self._key, self._atlas, self.probe_count = None, None, 0
            frame.write("reflections", Bindings(samplers={"refl_atlas": frame.read("gpu_scene").black()}))
            return
        d_r = self._sky_colour(scene.environment)
        header = reflection_probe.pack_engine_buffer(probes, d_r)
        key = (tuple(id(p["atlas"]) for p in probes), header.tobytes())
        if key != self._key:
            self._atlas = float_texture(reflection_probe.engine_texture(probes, d_r))
            self._key = key
            self.uploads += 1
            self.probe_count = len(probes)
        frame.write("reflections", Bindings(samplers={"refl_atlas": self._atlas}))
