"""clouds: the talk's cloud sky dome for the engine (addon/engine/cloud_dome.py, the GPU march of
core.clouds' density through ETMs) from the frame's cloud state (`SceneData.environment.clouds`, its
lights and ambient). A final render draws the whole dome when the state changed; the viewport
(Settings.amortise_sky_env) updates it as the talk amortises it: one of 64 row bands per frame into
the hidden dome, then a cross-fade; under the weather's overcast deck the clouds fade into the CIE
overcast sky by (1 - overcast) (u_cloud_weight, core.cloud_dome.under_deck). Writes `clouds`: the two domes and the fade (the sky and
sky_env passes composite sky x T + in-scatter, cloud_dome_lib.glsl); a clear 1 x 1 dome without
clouds. `complete` is False while an amortised update is in progress. Writes `cloud_shadow` too:
the talk's "shadow map for ground" (core.cloud_etm.ground_shadow_map of the lighting light's ETM,
whenever the ETM is rebuilt) and its placement, which the lit passes apply to every sun
(shading_lib.glsl cloud_ground_shadow)."""
import dataclasses

import numpy as np

from ..frame_graph import Bindings, RenderPass
from ..resources import ResourceGroup, storage_buffer
from ....core import cloud_etm

DOME_SIZE = 192          # engine dome texels (hemispherical octahedral)
SHADOW_SIZE = 128        # the ground shadow map's texels (the talk: 512^2)
SHADOW_HALF_SIZE_M = 4000.0   # it covers the ground within this distance of the world origin

# what the sky passes bind to read the dome (cloud_dome_lib.glsl)
CLOUD_DOME = ResourceGroup("cloud_dome", samplers=(("FLOAT_2D", "cloud_dome_a"), ("FLOAT_2D", "cloud_dome_b")),
                           push_constants=(("FLOAT", "u_cloud_fade"), ("FLOAT", "u_cloud_weight")),
                           defines=(("CLOUD_DOME_SKY", 1),))


@dataclasses.dataclass
class Clouds:
    bindings: Bindings
    key: tuple          # what the domes hold (the sky environment redraws when it changes)
    complete: bool = True


class CloudPass(RenderPass):
    name = "clouds"
    reads = ("scene", "settings")
    writes = ("clouds", "cloud_shadow")

    def __init__(self):
        self.dome = None
        self._clear = None
        self._shadow = None          # (ETM object, texture, buffer, map)
        self._no_shadow = None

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
                                                  uniforms={"u_cloud_fade": 0.0, "u_cloud_weight": 1.0}), ("clear",)))
            frame.write("cloud_shadow", self._no_cloud_shadow())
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
        weight = 1.0 - min(max(float(env.sky_frame.overcast_amount), 0.0), 1.0)     # under the deck
        key = (tuple(map(repr, d.keys)), round(float(d.weight), 6), d._cur, round(weight, 6))
        frame.write("clouds", Clouds(Bindings(samplers={"cloud_dome_a": d.current, "cloud_dome_b": d.next},
                                              uniforms={"u_cloud_fade": float(d.weight), "u_cloud_weight": weight}),
                                     key, d.complete))
        frame.write("cloud_shadow", self._cloud_shadow(d.etms[0] if d.etms else None, weight))

    def _no_cloud_shadow(self):
        if self._no_shadow is None:
            self._no_shadow = Bindings(samplers={"cloud_shadow_tx": self._clear_texture()},
                                       buffers={"cloud_shadow_buf": storage_buffer(np.zeros(4))})
        return self._no_shadow

    def _cloud_shadow(self, etm, weight=1.0):
        """The ground shadow map of the lighting light's ETM (rebuilt with it), faded under the
        overcast deck like the dome (1 - (1 - T) weight)."""
        if etm is None:
            return self._no_cloud_shadow()
        if self._shadow is None or self._shadow[0] is not etm or self._shadow[5] != weight:
            import gpu
            m = 1.0 - (1.0 - cloud_etm.ground_shadow_map(etm, (0.0, 0.0), SHADOW_HALF_SIZE_M, SHADOW_SIZE)) * weight
            px = np.zeros((SHADOW_SIZE, SHADOW_SIZE, 4), np.float32)
            px[..., 0] = m
            buf = gpu.types.Buffer("FLOAT", px.size, px.ravel())
            tex = gpu.types.GPUTexture((SHADOW_SIZE, SHADOW_SIZE), format="RGBA32F", data=buf)
            block = storage_buffer(np.array([0.0, 0.0, 1.0 / (2.0 * SHADOW_HALF_SIZE_M), 1.0]))
            self._shadow = (etm, Bindings(samplers={"cloud_shadow_tx": tex}, buffers={"cloud_shadow_buf": block}),
                            m, px, buf, weight)
        return self._shadow[1]
