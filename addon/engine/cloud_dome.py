"""The talk's cloud sky dome on the GPU: "Project clouds onto sky dome: cross-fade two cloud
raymarch results over time while the other one is being updated", "sky dome is split into 64
slices, 1 slice update / frame".

`CloudDome` marches the clouds (clouds_lib.glsl, the twin of core.clouds.march_clouds in 'etm'
mode) from the camera region's origin (0, 0, camera altitude) along every texel of a dome texture
(core.cloud_dome's hemispherical octahedral map, S x S RGBA32F: rgb in-scatter, a transmittance;
cloud_dome_frag.glsl). It owns its GPU resources, created lazily: the noise 3D texture (uploaded
once), the ETMs (core.cloud_etm.build_etm on the CPU, one per lit light, the sun's and the
moon's; rebuilt and uploaded when the cloud state or the light directions change) and two dome
textures, `current` (complete, shown) and `next` (being drawn).

Two ways to draw:
  render(...)                 the whole dome at once into `next`, then it becomes `current`.
  update(..., slices=64)      one step of the amortised cycle per call (per frame): when the inputs
                              differ from `current`'s, a build of `next` for a snapshot of them
                              starts; each call draws one band of rows (`render_slices(k, n)`,
                              core.cloud_dome.row_bands); once every band is drawn, `weight`
                              (the cross-fade, display = mix(current, next, weight)) rises by
                              1 / fade_steps per call, and at 1 the textures swap roles. A build
                              only writes into the texture whose display weight is 0, so the dome
                              never shows a half-drawn state; with inputs changing every frame a
                              new state is complete and faded in every slices + fade_steps calls.
  begin / render_slices / finish are the pieces, for a pass that schedules slices itself.
Nothing is drawn when the inputs equal those of the dome shown (`draws` counts bands drawn).

A missing or bad noise texture (or an empty cloud state: zero coverage, density or thickness)
gives a clear dome: transmittance 1, in-scatter 0 (`error` says why for the noise).
"""
import hashlib
import math

import numpy as np

from . import shaders
from .resources import BLOCKS, ResourceGroup, compose, uniform_buffer
from ...core import cloud_dome, cloud_etm, cloud_noise, clouds

__all__ = ("CLOUDS", "DOME_DESC", "CLOUD_DATA_FLOATS", "MAX_LIGHTS", "MAX_MS_OCTAVES", "pack_cloud_data",
           "CloudDome")

MAX_LIGHTS = 2            # the sun and the moon
MAX_MS_OCTAVES = 4

# the clouds' shader resources: 5 samplers (the noise, two ETM textures per light)
CLOUDS = ResourceGroup(
    "clouds",
    samplers=(("FLOAT_3D", "cloud_noise"), ("FLOAT_2D", "etm_coeffs0"), ("FLOAT_2D", "etm_range0"),
              ("FLOAT_2D", "etm_coeffs1"), ("FLOAT_2D", "etm_range1")),
    uniform_bufs=(("CloudData", "cloud_data"),), typedef=BLOCKS,
    defines=(("CLOUD_NOISE_N", cloud_noise.NOISE_SIZE), ("CLOUD_EDGE", repr(float(clouds.EDGE))),
             ("CLOUD_BOTTOM_ROUND", repr(float(clouds.BOTTOM_ROUND))),
             ("CLOUD_TOP_DOME", repr(float(clouds.TOP_DOME))),
             ("CLOUD_RADIAL_FADE", repr(float(clouds.RADIAL_FADE))),
             ("CLOUD_MAX_LIGHTS", MAX_LIGHTS), ("CLOUD_MAX_MS_OCTAVES", MAX_MS_OCTAVES)))

DOME_DESC = compose("firmament_cloud_dome", None, "cloud_dome_frag.glsl", (CLOUDS,))

# std140 CloudData (engine_blocks_lib.glsl): 29 vec4
CLOUD_DATA_FLOATS = 29 * 4


def pack_cloud_data(params, light_dirs, light_colours, etms, sky_above, ground_below, origin, steps, lighting, size):
    """The CloudData block as float32 words. light_dirs / light_colours / etms: the lit lights (at
    most MAX_LIGHTS), each with its core.cloud_etm.ETM."""
    out = np.zeros((29, 4), np.float64)
    ints = np.zeros((29, 4), np.int32)
    is_int = np.zeros(29, bool)
    if len(clouds.OCTAVES) != 7:
        raise ValueError("CloudData holds 7 octaves")
    empty = params.empty
    out[0] = (params.base, params.top, params.radius, params.extinction_max)
    out[1] = (float(clouds.coverage_threshold(params.coverage)), sum(o.amplitude for o in clouds.OCTAVES),
              lighting.albedo, 1.0 if empty else 0.0)
    scale, off = clouds.octave_uniforms(params)
    out[2:9, :3] = off
    out[2:9, 3] = scale
    amps = np.zeros(8)
    amps[:7] = [o.amplitude for o in clouds.OCTAVES]
    out[9:11] = amps.reshape(2, 4)
    chans = np.zeros(8, np.int32)
    chans[:7] = [o.channel for o in clouds.OCTAVES]
    ints[11:13] = chans.reshape(2, 4)
    is_int[11:13] = True
    lobes = tuple(lighting.phase)
    if not 1 <= len(lobes) <= 2:
        raise ValueError(f"the GLSL clouds take one or two phase lobes, got {len(lobes)}")
    g1, w1 = lobes[1] if len(lobes) > 1 else (0.0, 0.0)
    out[13] = (lobes[0][0], lobes[0][1], g1, w1)
    out[14, :3] = (lighting.ms_a, lighting.ms_b, lighting.ms_c)
    out[15, :3] = sky_above
    out[16, :3] = ground_below
    out[17, :3] = origin
    n = len(etms)
    for l in range(n):
        out[18 + l, :3] = light_dirs[l]
        out[20 + l, :3] = light_colours[l]
        m = etms[l].world_to_light()
        out[22 + l], out[24 + l], out[26 + l] = m[0], m[1], m[2]
    ints[28] = (n, int(steps), min(max(int(lighting.ms_octaves), 1), MAX_MS_OCTAVES), int(size))
    is_int[28] = True
    words = out.astype(np.float32)
    words[is_int] = ints[is_int].view(np.float32)
    return words.ravel()


def _vec3(value, default=(0.0, 0.0, 0.0)):
    try:
        v = np.asarray(value, np.float64).reshape(3)
    except (TypeError, ValueError):
        return np.asarray(default, np.float64)
    return np.where(np.isfinite(v), v, 0.0)


def _validate_noise(noise):
    """The noise as float32 (N, N, N, 3) or a reason it cannot be used."""
    try:
        a = np.asarray(noise, np.float32)
    except (TypeError, ValueError) as exc:
        return None, f"the cloud noise is not an array ({exc})"
    n = cloud_noise.NOISE_SIZE
    if a.ndim != 4 or a.shape[:3] != (n, n, n) or a.shape[3] < 3:
        return None, f"the cloud noise must be {n}^3 x 3, got shape {a.shape}"
    a = a[..., :3]
    if not np.all(np.isfinite(a)) or a.min() < 0.0 or a.max() > 1.0:
        return None, "the cloud noise holds values outside [0, 1]"
    return np.ascontiguousarray(a), None


def _texture(array, fmt):
    import gpu
    a = np.ascontiguousarray(array, np.float32)
    buf = gpu.types.Buffer("FLOAT", a.size, a.ravel())
    size = (a.shape[2], a.shape[1], a.shape[0]) if a.ndim == 4 else (a.shape[1], a.shape[0])
    return gpu.types.GPUTexture(size, format=fmt, data=buf), (a, buf)


_ETM_MEMO = {}          # (params, light dir, size, samples, noise digest) -> ETM: every pipeline shares them
_ETM_MEMO_MAX = 8


def _etm(params, noise, light_dir, size, samples):
    """core.cloud_etm.build_etm, memoised across pipelines: each F12 render makes a new pipeline, and
    the numpy build (about 1.8 s per light at 128 texels on this machine) was redone for every still
    the same clouds (measured: 3.6 s of a 4.6 s demo frame)."""
    fingerprint = None if noise is None else hashlib.sha1(np.ascontiguousarray(noise).tobytes()).hexdigest()
    key = (params, np.asarray(light_dir, np.float64).tobytes(), int(size), int(samples), fingerprint)
    hit = _ETM_MEMO.get(key)
    if hit is not None:
        return hit
    etm = cloud_etm.build_etm(params, noise, light_dir, size, samples=samples)
    if len(_ETM_MEMO) >= _ETM_MEMO_MAX:
        _ETM_MEMO.pop(next(iter(_ETM_MEMO)))
    _ETM_MEMO[key] = etm
    return etm


class CloudDome:
    """The clouds' sky dome (module docstring). `noise`: a `tex[z, y, x, c]` array, or a path to a
    cloud noise EXR, or None for the shipped file. `etm_size`/`etm_samples`: the ETMs' texels and
    samples per texel ray; `steps`: march steps per texel; `lighting`: a core.clouds.CloudLighting."""

    def __init__(self, noise=None, *, etm_size=128, etm_samples=128, steps=64, lighting=None, fade_steps=16):
        self.etm_size, self.etm_samples, self.steps = int(etm_size), int(etm_samples), int(steps)
        self.lighting = lighting or clouds.CloudLighting()
        self.fade_steps = max(int(fade_steps), 0)
        self.error = None
        if noise is None or isinstance(noise, (str, bytes)) or hasattr(noise, "__fspath__"):
            try:
                noise = cloud_noise.load_cloud_noise(noise)
            except cloud_noise.CloudNoiseError as exc:
                noise, self.error = None, str(exc)
        if noise is not None:
            noise, self.error = _validate_noise(noise)
        self.noise = noise                         # None: clear dome
        self._noise_key = (hashlib.sha256(noise.tobytes()).hexdigest() if noise is not None else None)
        self._noise_tex = None
        self._keep = []                            # numpy arrays / Buffers behind the textures
        self._etm_key = None
        self.etms = []                             # the lit lights' core.cloud_etm.ETM
        self._etm_tex = None
        self._etm_keep = []
        self._dummy = None
        self._size = None
        self._tex = [None, None]
        self._fb = [None, None]
        self._cur = 0
        self.keys = [None, None]                   # the inputs each texture holds (complete)
        self.weight = 0.0                          # cross-fade weight of `next`
        self._build = None                         # (key, block, n bands, next band) being drawn
        self._fading = False
        self.draws = 0                             # bands drawn
        self.etm_builds = 0
        self.noise_uploads = 0

    # ---- inputs ---------------------------------------------------------------------------
    def _inputs(self, params, light_dirs, light_colours, sky_above, ground_below, size, camera_altitude):
        lds = np.asarray(light_dirs if light_dirs is not None else np.zeros((0, 3)), np.float64).reshape(-1, 3)
        lcs = np.asarray(light_colours if light_colours is not None else np.zeros((0, 3)), np.float64).reshape(-1, 3)
        lit_dirs, lit_cols = [], []
        for ld, lc in zip(lds, lcs):
            lc = np.where(np.isfinite(lc), np.maximum(lc, 0.0), 0.0)
            norm = float(np.linalg.norm(ld)) if np.all(np.isfinite(ld)) else 0.0
            if norm > 0.0 and np.any(lc > 0.0) and len(lit_dirs) < MAX_LIGHTS:
                lit_dirs.append(ld / norm)
                lit_cols.append(lc)
        alt = float(camera_altitude) if math.isfinite(float(camera_altitude)) else 0.0
        size = max(int(size), 1)
        sky, ground = _vec3(sky_above), _vec3(ground_below)
        clear = self.noise is None or params.empty
        key = (params, np.array(lit_dirs).tobytes(), np.array(lit_cols).tobytes(), sky.tobytes(), ground.tobytes(),
               size, alt, self.steps, self.lighting, self._noise_key, self.etm_size, self.etm_samples, clear)
        return key, dict(params=params, dirs=lit_dirs, cols=lit_cols, sky=sky, ground=ground, size=size, alt=alt,
                         clear=clear)

    # ---- GPU resources --------------------------------------------------------------------
    def _ensure_dummy(self):
        if self._dummy is None:
            t4, k4 = _texture(np.zeros((1, 1, 4)), "RGBA32F")
            t2, k2 = _texture(np.zeros((1, 1, 2)), "RG32F")
            self._dummy = (t4, t2)
            self._keep += [k4, k2]
        return self._dummy

    def _ensure_noise(self):
        if self._noise_tex is None:
            n = cloud_noise.NOISE_SIZE
            rgba = np.zeros((n, n, n, 4), np.float32)
            if self.noise is not None:
                rgba[..., :3] = self.noise
            self._noise_tex, keep = _texture(rgba, "RGBA32F")
            self._keep.append(keep)
            self.noise_uploads += 1
        return self._noise_tex

    def _ensure_etms(self, inp):
        key = (inp["params"], np.array(inp["dirs"]).tobytes(), inp["clear"], self.etm_size, self.etm_samples)
        if key == self._etm_key:
            return
        self.etms = [] if inp["clear"] else [_etm(inp["params"], self.noise, ld, self.etm_size, self.etm_samples)
                                             for ld in inp["dirs"]]
        textures, keep = [], []
        for etm in self.etms:
            tc, kc = _texture(etm.coeffs, "RGBA32F")
            tr, kr = _texture(etm.start_end, "RG32F")
            textures.append((tc, tr))
            keep += [kc, kr]
        self._etm_tex, self._etm_keep = textures, keep
        self._etm_key = key
        self.etm_builds += 1

    def _ensure_targets(self, size):
        import gpu
        if self._size != size:
            self._tex = [gpu.types.GPUTexture((size, size), format="RGBA32F") for _ in range(2)]
            self._fb = [gpu.types.GPUFrameBuffer(color_slots=(t,)) for t in self._tex]
            self._size = size
            self.keys = [None, None]
            self._build = None
            self._fading = False
            self.weight = 0.0

    def _samplers(self):
        dummy = self._ensure_dummy()
        etm = list(self._etm_tex or []) + [dummy] * MAX_LIGHTS
        return {"cloud_noise": self._ensure_noise(), "etm_coeffs0": etm[0][0], "etm_range0": etm[0][1],
                "etm_coeffs1": etm[1][0], "etm_range1": etm[1][1]}

    # ---- drawing ----------------------------------------------------------------------------
    @property
    def current(self):
        return self._tex[self._cur]

    @property
    def next(self):
        return self._tex[1 - self._cur]

    def begin(self, params, light_dirs, light_colours, sky_above=(0.0, 0.0, 0.0), ground_below=(0.0, 0.0, 0.0),
              size=64, camera_altitude=0.0, slices=64):
        """Start drawing `next` for these inputs in `slices` bands. False (nothing started) when they
        are what `current` shows, or what the build in progress (or the fade) is already for. A build
        in progress for other inputs is abandoned; a fade in progress ends (`next` is swapped in), so
        the texture drawn into is never one on show."""
        key, inp = self._inputs(params, light_dirs, light_colours, sky_above, ground_below, size, camera_altitude)
        if self._size == inp["size"]:
            if self._build is not None and self._build[0] == key:
                return False
            if self._fading and self.keys[1 - self._cur] == key:
                return False
            if self.keys[self._cur] == key and self._build is None and not self._fading:
                return False
        if self._fading:
            self._swap()
        self._ensure_targets(inp["size"])
        self._ensure_etms(inp)
        origin = (0.0, 0.0, inp["alt"])
        words = pack_cloud_data(params, inp["dirs"], inp["cols"], self.etms, inp["sky"], inp["ground"], origin,
                                self.steps, self.lighting, inp["size"])
        if inp["clear"]:
            words[7] = 1.0                         # shape.w: empty (no noise)
        self._build = [key, uniform_buffer(words), len(cloud_dome.row_bands(inp["size"], slices)), 0]
        return True

    def render_slices(self, k, n=None):
        """Draw band k (of the build's n, or of `n`) of `next`'s rows."""
        if self._build is None:
            raise RuntimeError("CloudDome.render_slices: no build in progress (call begin first)")
        n = self._build[2] if n is None else int(n)
        y0, y1 = cloud_dome.row_bands(self._size, n)[k]
        if y1 <= y0:
            return
        fb = self._fb[1 - self._cur]
        shader = shaders.load_shader(DOME_DESC)
        samplers = self._samplers()
        with fb.bind():
            fb.viewport_set(0, y0, self._size, y1 - y0)
            shaders.draw_fullscreen(shader, samplers, {}, {"cloud_data": self._build[1]})
        self.draws += 1

    def finish(self, fade=False):
        """`next` is complete: swap it in now, or (fade) start the cross-fade towards it."""
        key = self._build[0]
        self._build = None
        self.keys[1 - self._cur] = key
        if fade and self.fade_steps > 0 and self.keys[self._cur] is not None:
            self._fading = True
            self.weight = 0.0
        else:
            self._swap()

    def _swap(self):
        self._cur = 1 - self._cur
        self.weight = 0.0
        self._fading = False

    def render(self, params, light_dirs, light_colours, sky_above=(0.0, 0.0, 0.0), ground_below=(0.0, 0.0, 0.0),
               size=64, camera_altitude=0.0):
        """The whole dome at once (a final render). True if anything was drawn."""
        key, _ = self._inputs(params, light_dirs, light_colours, sky_above, ground_below, size, camera_altitude)
        if self._size == max(int(size), 1) and self.keys[self._cur] == key and self.complete:
            return False
        self._build = None
        self._fading = False
        self.begin(params, light_dirs, light_colours, sky_above, ground_below, size, camera_altitude, slices=1)
        self.render_slices(0)
        self.finish(fade=False)
        return True

    def update(self, params, light_dirs, light_colours, sky_above=(0.0, 0.0, 0.0), ground_below=(0.0, 0.0, 0.0),
               size=64, camera_altitude=0.0, slices=64):
        """One step of the amortised cycle (module docstring): a band, or a fade step, or nothing.
        The very first dome (nothing to show yet) is drawn whole. True if anything changed."""
        if self.keys[self._cur] is None or self._size != size:
            return self.render(params, light_dirs, light_colours, sky_above, ground_below, size, camera_altitude)
        if self._fading:
            self.weight = min(self.weight + 1.0 / self.fade_steps, 1.0)
            if self.weight >= 1.0:
                self._swap()
            return True
        if self._build is None:
            if not self.begin(params, light_dirs, light_colours, sky_above, ground_below, size, camera_altitude,
                              slices):
                return False
        k = self._build[3]
        self.render_slices(k)
        self._build[3] += 1
        if self._build[3] >= self._build[2]:
            self.finish(fade=True)
        return True

    @property
    def complete(self):
        """Nothing in progress: the dome shown is `current` alone."""
        return self._build is None and not self._fading

    def _read(self, index):
        s = self._size
        with self._fb[index].bind():
            buf = self._fb[index].read_color(0, 0, s, s, 4, 0, "FLOAT")
        return np.frombuffer(buf, np.float32).reshape(s, s, 4).copy()

    def read(self, which="display"):
        """The dome as numpy (S, S, 4) float32, row 0 at the bottom: 'current', 'next', or 'display'
        (mix(current, next, weight), what a sky pass shows)."""
        if self._size is None:
            raise RuntimeError("CloudDome.read: nothing drawn yet")
        if which == "current":
            return self._read(self._cur)
        if which == "next":
            return self._read(1 - self._cur)
        if which != "display":
            raise ValueError(f"which must be 'display', 'current' or 'next', got {which!r}")
        cur = self._read(self._cur)
        if self.weight <= 0.0:
            return cur
        return cur * (1.0 - self.weight) + self._read(1 - self._cur) * self.weight
