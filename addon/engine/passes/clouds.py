"""clouds: the talk's cloud sky dome for the engine (addon/engine/cloud_dome.py, the GPU march of
core.clouds' density through ETMs) from the frame's cloud state (`SceneData.environment.clouds`, its
lights and ambient). A final render draws the whole dome when the state changed; the viewport
(Settings.amortise_sky_env) updates it as the talk amortises it: one of 64 row bands per frame into
the hidden dome, then a cross-fade. Writes `clouds`: the two domes and the fade (the sky and
sky_env passes composite sky x T + in-scatter, cloud_dome_lib.glsl); a clear 1 x 1 dome without
clouds. `complete` is False while an amortised update is in progress."""
import dataclasses

import numpy as np

from ..frame_graph import Bindings, RenderPass
from ..resources import ResourceGroup

DOME_SIZE = 192          # engine dome texels (hemispherical octahedral)

# what the sky passes bind to read the dome (cloud_dome_lib.glsl)
CLOUD_DOME = ResourceGroup("cloud_dome", samplers=(("FLOAT_2D", "cloud_dome_a"), ("FLOAT_2D", "cloud_dome_b")),
                           push_constants=(("FLOAT", "u_cloud_fade"),))


@dataclasses.dataclass
class Clouds:
    bindings: Bindings
    key: tuple          # what the domes hold (the sky environment redraws when it changes)
    complete: bool = True


class CloudPass(RenderPass):
    name = "clouds"
    reads = ("scene", "settings")
    writes = ("clouds",)

    def __init__(self):
        self.dome = None
        self._clear = None

    def sync_target(self, frame):
        return None

    def _clear_texture(self):
        if self._clear is None:
            import gpu
            px = np.array([0.0, 0.0, 0.0, 1.0], np.float32)
            self._clear_buf = gpu.types.Buffer("FLOAT", 4, px)
            self._clear = gpu.types.GPUTexture((1, 1), format="RGBA32F", data=self._clear_buf)
        return self._clear

    def run(self, frame):
        env = frame.read("scene").environment
        settings = frame.read("settings")
        if env is None or env.sky_frame is None or env.clouds is None:
            clear = self._clear_texture()
            frame.write("clouds", Clouds(Bindings(samplers={"cloud_dome_a": clear, "cloud_dome_b": clear},
                                                  uniforms={"u_cloud_fade": 0.0}), ("clear",)))
            return
        if self.dome is None:
            from ..cloud_dome import CloudDome
            self.dome = CloudDome()
        dirs, colours = env.cloud_lights
        above, below = env.cloud_ambient
        args = (env.clouds, list(dirs), list(colours), above, below, DOME_SIZE, 0.0)
        if settings.amortise_sky_env:
            self.dome.update(*args)
        else:
            self.dome.render(*args)
        d = self.dome
        key = (tuple(map(repr, d.keys)), round(float(d.weight), 6), d._cur)
        frame.write("clouds", Clouds(Bindings(samplers={"cloud_dome_a": d.current, "cloud_dome_b": d.next},
                                              uniforms={"u_cloud_fade": float(d.weight)}), key, d.complete))
