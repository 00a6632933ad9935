"""The clouds in Cycles and EEVEE, once per frame: the talk's sky dome and the clouds' shadow.

For the frame's cloud state (addon.evaluation.cloud_params: the weather's CLOUD_* values, the
cloud wind's offset, the seed) Firmament marches the clouds on the GPU (addon.engine.cloud_dome,
the gpu module, which runs headless on llvmpipe; core.clouds is the numpy reference) into the dome,
resamples it into the world's equirectangular images (addon/nodes/cloud_dome_nodes.py: sky x T +
in-scatter in Cycles and EEVEE, so reflections, probe bakes and sky renders see the clouds too)
and writes the light's ETM ground transmittance onto the shadow-only plane (addon/cloud_shadow.py).

Under the weather's overcast deck the clouds fade into the CIE overcast sky (core.cloud_dome.
under_deck: opacity and light x (1 - overcast); their shadow likewise). Lit by the sun while it is
up (above -2 deg), else by the moon; the light colours are the rig's
lamps (exposed), the ambient from above the sky's mean over the upper hemisphere, from below the
sky's ground (core.sky: the user's ground albedo), so the clouds are in the sky's exposed units.

Cached per state: an animation render or a farm chunk recomputes a frame whose clouds moved and
never shows a stale dome after a scrub (the state is a pure function of the frame); an unchanged
state costs nothing. In the UI the work is deferred to a timer so scrubbing stays fluid
(`schedule`); renders and background runs update synchronously (`update`). A GPU that cannot be
used gives a clear sky and a warning in the panel, never an exception.
"""

import numpy as np

from . import cloud_shadow, evaluation
from .nodes import cloud_dome_nodes
from ..core import cloud_dome as dome_map
from ..core import cloud_etm, sh, sky

DOME_SIZE = 128               # the GPU dome (hemispherical octahedral texels)
ETM_SIZE = 64
ETM_SAMPLES = 96
STEPS = 64
SHADOW_HEIGHT_M = 500.0       # the shadow plane: above the scene, below any cloud
SHADOW_HALF_SIZE_M = 3000.0   # it shades the ground within this distance of the origin

_state = {"dome": None, "gpu": None, "key": {}, "pending": set()}


def _gpu_ready():
    """Whether the gpu module can draw here (background Blender needs gpu.init() once)."""
    if _state["gpu"] is None:
        try:
            import bpy
            import gpu
            if bpy.app.background:
                gpu.init()
            gpu.types.GPUTexture((1, 1), format="RGBA32F")
            _state["gpu"] = True
        except Exception as exc:  # noqa: BLE001 - no GPU context: the sky stays clear
            _state["gpu"] = str(exc) or type(exc).__name__
    return _state["gpu"] is True


def _dome():
    if _state["dome"] is None:
        from .engine.cloud_dome import CloudDome
        _state["dome"] = CloudDome(etm_size=ETM_SIZE, etm_samples=ETM_SAMPLES, steps=STEPS)
    return _state["dome"]


def frame_lights(ev):
    """([unit directions], [exposed irradiance RGB]) lighting the clouds: the sun while it is up,
    else the moon while it is up; none at all otherwise."""
    lighting = ev.lighting
    frame = lighting.frame
    if ev.sun_elevation > -2.0:
        return [np.asarray(frame.sun_dir, float)], [np.asarray(lighting.sun_irradiance_rgb, float) * lighting.scale]
    if ev.moon_elevation > 0.0:
        return [np.asarray(frame.moon_dir, float)], [np.asarray(lighting.moon_irradiance_rgb, float) * lighting.scale]
    return [], []


def ambient(ev, luts):
    """(sky above, ground below): exposed radiance RGB, the sky's mean over the upper hemisphere
    and its ground."""
    frame = ev.lighting.frame
    d, w = sh.sh9_sphere_quadrature(6)
    up = d[:, 2] > 0.0
    rad = sky.sky_radiance(d[up], frame, luts, camera=False)
    above = (rad * w[up, None]).sum(0) / w[up].sum()
    return above, np.asarray(frame.ground_rgb, float) * float(frame.exposure)


def update(scene, ev):
    """Bring the world's clouds and their shadow to `ev` (the frame handler's evaluation).
    Returns a warning string or None."""
    props = scene.firmament
    world = props.world
    if world is None or ev.lighting is None or not cloud_dome_nodes.wire_clouds(world):
        return None
    params = evaluation.cloud_params(scene, ev.params, evaluation.wind_offsets(scene, ev.frame))
    dirs, colours = frame_lights(ev) if params is not None else ([], [])
    luts, _ap = evaluation.sky_luts()
    above, below = ambient(ev, luts) if params is not None else (np.zeros(3), np.zeros(3))
    overcast = float(ev.params.get("OVERCAST_AMOUNT", 0.0))
    key = (params, np.round(np.array(dirs), 6).tobytes(), np.array(colours, np.float32).tobytes(),
           np.asarray(above, np.float32).tobytes(), np.asarray(below, np.float32).tobytes(), round(overcast, 6))
    if _state["key"].get(world.as_pointer()) == key:
        return None
    if params is None:
        cloud_dome_nodes.clear_dome(world)
        cloud_shadow.remove_shadow_plane()
        _state["key"][world.as_pointer()] = key
        return None
    if not _gpu_ready():
        cloud_dome_nodes.clear_dome(world)
        return f"the clouds need the GPU module, which failed here ({_state['gpu']}): the sky is drawn clear"
    dome = _dome()
    dome.render(params, dirs, colours, above, below, DOME_SIZE, 0.0)
    texels = dome.read("current")
    if dome.error:
        cloud_dome_nodes.clear_dome(world)
        return f"the clouds' noise texture could not be used ({dome.error}): the sky is drawn clear"
    w, h = cloud_dome_nodes.DOME_SIZE
    cloud_dome_nodes.set_dome(world, dome_map.under_deck(dome_map.to_equirect(texels, w, h), overcast))
    _update_shadow(scene, dome, dirs, 1.0 - min(max(overcast, 0.0), 1.0))
    _state["key"][world.as_pointer()] = key
    return None


def _update_shadow(scene, dome, dirs, weight=1.0):
    from .rig import _rig_collection
    if not dirs or not dome.etms:
        cloud_shadow.remove_shadow_plane()
        return
    light, etm = dirs[0], dome.etms[0]
    centre = cloud_shadow.plane_centre(light, SHADOW_HEIGHT_M)
    cloud_shadow.ensure_shadow_plane(scene, _rig_collection(scene), SHADOW_HALF_SIZE_M, SHADOW_HEIGHT_M, centre)
    t = cloud_shadow.shadow_texels(lambda q: cloud_etm.ground_shadow(etm, q), light, SHADOW_HALF_SIZE_M,
                                   SHADOW_HEIGHT_M, centre=centre)
    cloud_shadow.set_shadow(1.0 - (1.0 - t) * weight)      # fading under the deck, as the dome does


def schedule(scene, ev):
    """The UI's path: update after a short delay on a timer (coalescing a scrub's frames)."""
    import bpy
    name = scene.name
    if name in _state["pending"]:
        return
    _state["pending"].add(name)

    def run():
        _state["pending"].discard(name)
        sc = bpy.data.scenes.get(name)
        if sc is None or getattr(sc, "firmament", None) is None:     # gone, or the add-on was disabled
            return None
        try:
            warning = update(sc, evaluation.current(sc))
        except Exception as exc:  # noqa: BLE001 - a timer must not raise
            warning = f"Firmament could not update the clouds: {exc}"
        if warning:
            try:
                sc.firmament.state.warning = warning
            except Exception:  # noqa: BLE001
                pass
        return None
    bpy.app.timers.register(run, first_interval=0.15)


def reset():
    """Forget the GPU dome and the cached states (unregister, or a new file)."""
    _state.update(dome=None, gpu=None, key={}, pending=set())
