"""One file per pass of the Firmament frame; `default_passes()` is the pipeline's order.

Each pass declares what it reads and writes (addon/engine/frame_graph.py); the order and the
resources are listed in docs/ARCHITECTURE.md.
"""
from .shadows import ShadowPass
from .gbuffer import GBufferPass
from .aux import AuxPass
from .cull import LightCullPass
from .clouds import CloudPass
from .ssr import SSRPass
from .ao import AOPass
from .deferred import DeferredPass
from .sky import SkyPass
from .sky_env import SkyEnvPass
from .probes import ProbesPass
from .reflections import ReflectionsPass
from .forward import ForwardPass
from .aerial import AerialPass
from .far_fog import FarFogPass
from .fog import FogPass
from .taa import TAAPass

__all__ = ("ShadowPass", "GBufferPass", "AuxPass", "LightCullPass", "CloudPass", "SkyEnvPass", "ProbesPass", "ReflectionsPass", "SSRPass", "AOPass", "DeferredPass", "SkyPass", "ForwardPass",
           "AerialPass", "FarFogPass", "FogPass", "TAAPass",
           "default_passes")


def default_passes():
    return [ShadowPass(), GBufferPass(), AuxPass(), LightCullPass(), CloudPass(), SkyEnvPass(), ProbesPass(), ReflectionsPass(), SSRPass(), AOPass(), DeferredPass(), SkyPass(),
            ForwardPass(), AerialPass(), FarFogPass(), FogPass(), TAAPass()]
