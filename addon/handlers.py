"""Persistent handlers: evaluate the scene and drive the rig on frame change, property edits and load.

`update_scene(scene)` is the one entry point (properties -> addon.evaluation -> addon.rig).
Weather keys are shown as timeline markers named "<weather> [<uid>]"; `sync_markers` moves a
key when the user has dragged its marker and re-creates markers that went missing. Blender keeps
a marker's name in 63 bytes of UTF-8, so a long weather name is shortened (on a character
boundary, with an ellipsis) until the " [<uid>]" tag that finds the marker again fits. All
handlers are tagged persistent, registered once, and removed by name on unregister so an
enable/disable/enable cycle never leaves a duplicate.
"""
import unicodedata
from contextlib import contextmanager

import bpy
from bpy.app.handlers import persistent

from . import evaluation, props as props_mod, rig
from .nodes import sky_group
from ..core.weather_params import PARAMS

_PARAMS_PROPS = tuple((spec.key, spec.prop, spec) for spec in PARAMS)
_guard = {"busy": False, "syncing": False}


@contextmanager
def edits_suspended():
    """Property edits inside this block do not re-evaluate the scene (the caller updates once after)."""
    old = _guard["syncing"]
    _guard["syncing"] = True
    try:
        yield
    finally:
        _guard["syncing"] = old


MARKER_NAME_BYTES = 63   # TimeMarker.name is char[64]: Blender cuts longer names to fit
_ELLIPSIS = "\u2026"


def _utf8_cut(text, nbytes):
    """The longest prefix of `text` within `nbytes` bytes of UTF-8: what Blender keeps of a name
    (it cuts on a character boundary)."""
    return text.encode("utf-8")[:nbytes].decode("utf-8", "ignore")


def _joins_previous(ch):
    """A character drawn as part of the one before it: combining marks, variation selectors,
    zero-width joiners, emoji skin tones and tag characters."""
    o = ord(ch)
    return (unicodedata.category(ch) in ("Mn", "Mc", "Me") or o == 0x200D or 0xFE00 <= o <= 0xFE0F
            or 0x1F3FB <= o <= 0x1F3FF or 0xE0020 <= o <= 0xE007F or 0xE0100 <= o <= 0xE01EF)


def _shorten(text, nbytes):
    """`text` if it fits in `nbytes` bytes of UTF-8, else its longest prefix that fits with an
    ellipsis, cut between characters as they are drawn (an accent stays with its letter, an emoji
    sequence stays whole or goes)."""
    if len(text.encode("utf-8")) <= nbytes:
        return text
    head = _utf8_cut(text, nbytes - len(_ELLIPSIS.encode("utf-8")))
    cut = head
    while cut and (_joins_previous(text[len(cut)]) or cut[-1] == "\u200d"):
        cut = cut[:-1]
    return (cut or head).rstrip() + _ELLIPSIS


def marker_name(key):
    """The name of a key's timeline marker: its weather, shortened to fit Blender's 63 bytes
    with the " [<uid>]" tag that finds the marker again."""
    tag = f" [{key.uid}]"
    return _shorten(key.weather, MARKER_NAME_BYTES - len(tag.encode("utf-8"))) + tag


def _key_marker(scene, key):
    """The timeline marker of a key: by its name, else any marker ending with the key's [uid]."""
    markers = scene.timeline_markers
    m = markers.get(marker_name(key))
    if m is None:
        tag = f"[{key.uid}]"
        for cand in markers:
            if cand.name.endswith(tag):
                return cand
    return m


def _adopt_cut_markers(scene, key):
    """Files saved before names were shortened hold markers whose name Blender cut (the tag lost),
    one more for every frame change: give the key one of them back and remove the others. Only
    markers named exactly as Blender cut this key's old name are touched; returns the adopted one."""
    old = f"{key.weather} [{key.uid}]"
    if len(old.encode("utf-8")) <= MARKER_NAME_BYTES:
        return None
    cut = _utf8_cut(old, MARKER_NAME_BYTES)
    markers = scene.timeline_markers
    found = [m for m in markers if m.name == cut]
    if not found:
        return None
    for extra in found[1:]:
        markers.remove(extra)
    m = found[0]
    m.name = marker_name(key)
    m.frame = key.frame
    return m


def sync_markers(scene):
    """Reconcile keys and their markers; return True if a key's frame changed.

    `key.marker_frame` remembers where the two last agreed: a marker that moved since then
    moves its key (the user dragged it), a key that changed moves its marker (edited in the
    list). Missing markers are re-created and renamed markers get their name back.
    """
    moved = False
    _guard["syncing"] = True
    try:
        markers = scene.timeline_markers
        for key in scene.firmament.weather_keys:
            m = _key_marker(scene, key)
            if m is None:
                if _adopt_cut_markers(scene, key) is None:
                    markers.new(marker_name(key), frame=key.frame)
                key.marker_frame = key.frame
                continue
            if m.frame != key.marker_frame:
                key.frame = m.frame
                moved = True
            elif m.frame != key.frame:
                m.frame = key.frame
            if key.marker_frame != key.frame:
                key.marker_frame = key.frame
            if m.name != marker_name(key):
                m.name = marker_name(key)
    finally:
        _guard["syncing"] = False
    return moved


_written = {}  # scene pointer -> {name: value} last written into scene.firmament.state


def write_state(scene, ev):
    """Copy an Evaluation into scene.firmament.state (shown in the panels), writing only what changed."""
    st = scene.firmament.state
    last = _written.setdefault(scene.as_pointer(), {})
    values = {
        "hour": ev.hour, "utc": ev.utc.strftime("%Y-%m-%d %H:%M:%S UTC"),
        "sun_azimuth": ev.sun_azimuth, "sun_elevation": ev.sun_elevation,
        "moon_azimuth": ev.moon_azimuth, "moon_elevation": ev.moon_elevation,
        "moon_fraction": ev.moon_fraction, "sun_irradiance": ev.sun_irradiance,
        "moon_irradiance": ev.moon_irradiance, "exposure_ev": ev.ev, "weather_label": ev.weather_label,
        "warning": "; ".join(ev.warnings),
    }
    for name, value in values.items():
        if last.get(name) != value:
            setattr(st, name, value)
            last[name] = value
    w = st.weather
    params = ev.params
    for key, prop, spec in _PARAMS_PROPS:
        value = params[key]
        if last.get(key) != value:
            setattr(w, prop, props_mod.param_from_core(spec, value))
            last[key] = value


def forget_written():
    """After undo, file load or re-registration the state block may differ from what we wrote."""
    _written.clear()
    sky_group.forget_written()


def update_scene(scene):
    """Evaluate `scene` and drive its rig. Never raises: problems go to the panel's warning row."""
    if _guard["busy"]:
        return None
    props = getattr(scene, "firmament", None)
    if props is None or not props.enabled:
        return None
    _guard["busy"] = True
    try:
        ev = evaluation.evaluate_scene(scene)
        rig.apply(scene, ev)
        _update_clouds(scene, ev)
        write_state(scene, ev)
        evaluation.remember(scene, ev)
        return ev
    except Exception as exc:  # keep Blender alive; show the reason in the panel
        try:
            scene.firmament.state.warning = f"Firmament could not evaluate the scene: {exc}"
        except Exception:
            pass
        import traceback
        traceback.print_exc()
        return None
    finally:
        _guard["busy"] = False


def _update_clouds(scene, ev):
    """The clouds of the frame in the world (addon/clouds.py): at once in background Blender (farm
    chunks, headless renders), deferred to a timer in the UI so scrubbing stays fluid."""
    import bpy
    from . import clouds
    if bpy.app.background:
        warning = clouds.update(scene, ev)
        if warning:
            ev.warnings = list(ev.warnings) + [warning]
    elif scene.firmament.world is not None:
        clouds.schedule(scene, ev)


@persistent
def firmament_frame_change_post(scene, depsgraph=None):
    if scene.firmament.weather_keys:
        sync_markers(scene)
    update_scene(scene)


@persistent
def firmament_depsgraph_update_post(scene, depsgraph=None):
    if _guard["busy"] or not scene.firmament.weather_keys:
        return
    if sync_markers(scene):
        update_scene(scene)


@persistent
def firmament_load_post(*_args):
    evaluation.clear_caches()
    from . import clouds
    clouds.reset()
    forget_written()
    for scene in bpy.data.scenes:
        update_scene(scene)


@persistent
def firmament_undo_redo_post(*_args):
    """Undo and redo restore scene.firmament.state: forget what write_state believes is there."""
    forget_written()
    evaluation.clear_caches()


_HANDLERS = (
    ("frame_change_post", firmament_frame_change_post),
    ("depsgraph_update_post", firmament_depsgraph_update_post),
    ("load_post", firmament_load_post),
    ("undo_post", firmament_undo_redo_post),
    ("redo_post", firmament_undo_redo_post),
)


def _marker_timer():
    """Interactive sessions: notice dragged markers without waiting for a frame change."""
    for scene in bpy.data.scenes:
        props = getattr(scene, "firmament", None)
        if props is not None and props.weather_keys and sync_markers(scene):
            update_scene(scene)
    return 0.5


def _on_edit(scene):
    if _guard["syncing"]:
        return
    if scene.firmament.weather_keys:
        sync_markers(scene)
    update_scene(scene)


def _remove_ours():
    for list_name, fn in _HANDLERS:
        handlers = getattr(bpy.app.handlers, list_name)
        for h in list(handlers):
            if getattr(h, "__name__", None) == fn.__name__:
                handlers.remove(h)


def register():
    _remove_ours()
    for list_name, fn in _HANDLERS:
        getattr(bpy.app.handlers, list_name).append(fn)
    props_mod.edit_callbacks[:] = [_on_edit]
    if not bpy.app.background and not bpy.app.timers.is_registered(_marker_timer):
        bpy.app.timers.register(_marker_timer, first_interval=1.0, persistent=True)


def unregister():
    _remove_ours()
    props_mod.edit_callbacks[:] = []
    forget_written()
    if bpy.app.timers.is_registered(_marker_timer):
        bpy.app.timers.unregister(_marker_timer)
    evaluation.clear_caches()
    from . import clouds
    clouds.reset()
