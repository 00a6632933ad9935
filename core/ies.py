"""IES LM-63 photometric profiles, read, expanded, interpolated and sampled exactly as Blender
Cycles' IES Texture node does, plus a small 2-D table for a real-time GLSL twin.

Model
-----
An IES LM-63 file (1986 / 1991 / 1995 / 2002) tabulates the luminous intensity I(V, H) in candela
of a luminaire on a grid of vertical angles V (0 = straight down, "nadir", for photometric type C)
and horizontal angles H, often for one quadrant or half only (the rest follows by symmetry).
Firmament lights must match Cycles within a few percent, so every step below reproduces Cycles
rather than an idealised reading of LM-63 (sources: blender/blender, read for this module):

Parsing (``intern/cycles/util/ies.cpp``, ``IESFile::parse``). Commas count as blanks, the numbers
start on the line after the first ``"\\nTILT="``; the tilt block of ``TILT=INCLUDE`` is skipped and
any other TILT value is ignored (Cycles never applies tilt factors). Then, in order: lamps, lumens
per lamp, candela multiplier, #V, #H, photometric type, units, width, length, height, ballast
factor, ballast-lamp photometric factor (the "future use" / "file generation type" field of
2002 / 2019 files: Cycles multiplies by it all the same), input watts, the V angles, the H angles and
#H rows of #V candela values. The intensities stored are::

    double factor = parser.get_double();  /* Candela multiplier */
    factor *= parser.get_double(); /* Ballast factor */
    factor *= parser.get_double(); /* Ballast-Lamp Photometric factor */
    factor *= 0.0706650768394;     /* "uses 4*pi/177.83 as a Candela to Watt factor" */
    intensity[i].push_back((float)(factor * parser.get_double()));

i.e. Cycles does NOT normalise by the peak candela: the node outputs candela x multiplier x
ballast factors x 4 pi / 177.83 (177.83 lm/W the luminous efficacy of D65, the 4 pi turning
W/sr into the Watts of a lamp's Power). :attr:`IESProfile.candela` holds candela x multiplier x
ballast factors, :attr:`IESProfile.normalisation` the constant ``CYCLES_CANDELA_TO_WATT`` =
0.0706650768394, and :func:`evaluate` returns their product interpolated. (If a light's radiant
intensity per unit emission Strength is P / (4 pi) W/sr, a Power P = 1 W light with Strength = Fac
emits candela / 177.83 W/sr, i.e. the file's candela at 177.83 lm/W; that light-side factor is not
checked here.) A file Cycles cannot read gives the node a constant 100 (``if (ofs == -1) return
100.0f;``); :func:`parse_ies` raises :class:`IESError` instead.

Symmetry expansion (``IESFile::process_type_c``, type C = 1, the common case; ``angle_close`` is
``fabsf(a - b) < 1e-4f``): H starting at 90 is shifted by -90 (90-270 files); a single H angle
becomes {0, 360} (rotationally symmetric); an H range ending at 90 is mirrored to 180
(``h_angles.push_back(180.0f - h_angles[i])``) and one ending at 180 to 360
(``360.0f - h_angles[i]``); a 0-based range that stops one step short of 360 gets a 360 column
copied from 0. Anything else is kept as it is and is zero outside its H range. The V angles are kept
as they are (0-90, 0-180 and 90-180 files alike) and the kernel is zero outside them. Types B (2)
and A (3) are converted to the type C layout as ``process_type_b`` / ``process_type_a`` do (B is
transposed; "Users can just rotate the light to get the 'proper' orientation").

Lookup (``intern/cycles/kernel/svm/ies.h``, ``svm_node_ies``)::

    vector = normalize(vector);
    float v_angle = safe_acosf(-vector.z);
    float h_angle = atan2f(vector.x, vector.y) + M_PI_F;

The Vector input defaults to Geometry:Incoming through a world -> object NORMAL Vector Transform
(``IESLightNode``: ``SOCKET_IN_POINT(vector, ..., SocketType::LINK_TEXTURE_INCOMING)`` in
``intern/cycles/scene/shader_nodes.cpp``, resolved in ``ShaderGraph::default_inputs``,
``intern/cycles/scene/shader_graph.cpp``): the direction from the light towards the shading point
in the light's local frame. So V = 0 is the light's -Z (down, the way Blender lights point) and
V = 180 deg is +Z; H = 0 is local -Y, H = 90 deg is -X, H = 180 deg is +Y, H = 270 deg is +X
(H = atan2(x, y) + pi, not atan2(y, x)).

Interpolation (``intern/cycles/kernel/util/ies.h``, ``kernel_ies_interp``): zero unless
``v_low <= v < v_high`` and ``h_low <= h < h_high``; the cell by linear search, fractions by
``inverse_lerp``; a Catmull-Rom cubic (``cubic_interp`` of ``intern/cycles/util/math_base.h``,
0.5 (((d + 3 (b - c) - a) x + (2a - 5b + 4c - d)) x + (c - a)) x + b) along V in each of four
H columns, then along H, clamped at 0 (``max(cubic_interp(...), 0.0f)``). The outer points: along
V, a = I[v-1], else I[1] if ``wrap_vlow`` (``v_low < 1e-7f``, mirroring across the nadir), else b;
d = I[v+2], else I[v_num-2] if ``wrap_vhigh`` (``v_high > M_PI_F - 1e-7f``), else c. Along H,
a = column h-1, else column h_num-2 if ``wrap_h`` (``h_low < 1e-7f && h_high > M_2PI_F - 1e-7f``),
else b; d = column h+2, else column 1 if ``wrap_h``, else b (sic: b, not c, in Cycles). The flags
are float32 comparisons, and in float32 360 * (M_PI_F / 180) == M_2PI_F == M_2PI_F - 1e-7f and
180 * (M_PI_F / 180) == M_PI_F == M_PI_F - 1e-7f, so ``wrap_h`` and ``wrap_vhigh`` are FALSE for
ordinary 0-360 / 0-180 tables: Cycles does not wrap the cubic across the H seam or the zenith.
:func:`evaluate` reproduces that (float32 angle tables and flags, see :func:`cycles_wrap_flags`).

Real-time table
---------------
:func:`to_table` resamples the profile (Fac, i.e. already normalised) on a regular grid,
``table[i, j]`` at H = phi_i = 2 pi i / n_phi (rows, i < n_phi) and V = theta_j = pi j / (n_theta - 1)
(columns, both poles included), for a ``n_theta`` x ``n_phi`` single-channel float texture
(upload row-major: row 0 = texture t near 0). A shader (and :func:`sample_table`, its numpy twin)
looks it up with hardware bilinear filtering::

    theta = acos(clamp(-d.z, -1.0, 1.0));          // d: light-local, light -> shading point
    phi   = atan(d.x, d.y) + PI;                   // GLSL atan(y, x) == atan2; [0, 2 pi]
    u = (theta / PI * float(n_theta - 1) + 0.5) / float(n_theta);
    v = phi / (2.0 * PI) + 0.5 / float(n_phi);
    fac = texture(ies_table, vec2(u, v)).r;        // LINEAR filter, REPEAT along v

u always lies between the first and last texel centres, so the u wrap mode never matters; v needs
REPEAT (the interval between the last row and row 0 wraps). Bilinear filtering blurs the hard
cut-off of a 0-90 (or 90-180) file over one texel column (pi / (n_theta - 1), 2.9 deg at 64), and
GPUs filter with ~8-bit sub-texel weights. Cycles is zero exactly at the last V angle (``v >=
v_high``); the table stores the limit from below there, so the zenith texel of a 0-180 file is
not a spurious 0.

Writing: :func:`write_ies` emits a plain LM-63-2002 file (TILT=NONE, absolute photometry by
default) for synthetic test profiles. Pure numpy, vectorised; no Blender imports.
"""

import math
import os
from dataclasses import dataclass, field

import numpy as np

__all__ = [
    "CYCLES_CANDELA_TO_WATT", "PHOTOMETRIC_TYPE_C", "PHOTOMETRIC_TYPE_B", "PHOTOMETRIC_TYPE_A",
    "IESError", "IESProfile", "parse_ies", "load_ies", "write_ies",
    "cycles_angles", "cycles_wrap_flags", "evaluate", "to_table", "table_uv", "sample_table",
]

CYCLES_CANDELA_TO_WATT = 0.0706650768394   # 4 pi / 177.83 (util/ies.cpp, IESFile::parse)
PHOTOMETRIC_TYPE_C = 1
PHOTOMETRIC_TYPE_B = 2
PHOTOMETRIC_TYPE_A = 3
_TYPE_NAMES = {1: "C", 2: "B", 3: "A"}

_F32 = np.float32
_PI_F = _F32(3.1415926535897932)            # M_PI_F
_2PI_F = _F32(6.2831853071795864)           # M_2PI_F
_DEG2RAD_F = _PI_F / _F32(180.0)            # M_PI_F / 180.f, folded in float
_EPS_F = _F32(1e-7)
_ANGLE_CLOSE = 1e-4                         # util/ies.cpp angle_close


class IESError(ValueError):
    """A malformed or unsupported IES file; the message names the line and field."""


@dataclass(frozen=True, eq=False)
class IESProfile:
    """A profile in Cycles' expanded layout.

    ``vertical_deg`` (n_v,) and ``horizontal_deg`` (n_h,) ascending, after Cycles' symmetry
    expansion (type C: usually 0..360 horizontally); ``candela`` (n_h, n_v), row h = one
    horizontal angle, in candela x multiplier x ballast factor x ballast-lamp factor;
    ``normalisation`` the factor Cycles multiplies by (4 pi / 177.83). The node's Fac is
    interpolated ``candela * normalisation``.
    """
    vertical_deg: np.ndarray
    horizontal_deg: np.ndarray
    candela: np.ndarray
    normalisation: float = CYCLES_CANDELA_TO_WATT
    name: str = ""
    photometric_type: int = PHOTOMETRIC_TYPE_C
    keywords: tuple = field(default=())        # ((KEY, value), ...) from the header, in order

    def __post_init__(self):
        v = np.array(self.vertical_deg, dtype=np.float64).reshape(-1)
        h = np.array(self.horizontal_deg, dtype=np.float64).reshape(-1)
        c = np.array(self.candela, dtype=np.float64)
        if c.shape != (h.size, v.size):
            raise IESError(f"candela has shape {c.shape}, expected (n_horizontal, n_vertical) "
                           f"= ({h.size}, {v.size})")
        for arr in (v, h, c):
            arr.setflags(write=False)
        object.__setattr__(self, "vertical_deg", v)
        object.__setattr__(self, "horizontal_deg", h)
        object.__setattr__(self, "candela", c)
        object.__setattr__(self, "normalisation", float(self.normalisation))
        object.__setattr__(self, "keywords", tuple(self.keywords))

    @property
    def values(self):
        """``candela * normalisation``: the table Cycles interpolates (n_h, n_v)."""
        return self.candela * self.normalisation

    def keyword(self, key, default=None):
        """The first header keyword ``[KEY]`` (without brackets, case-insensitive)."""
        key = key.strip("[]").upper()
        for k, val in self.keywords:
            if k == key:
                return val
        return default


# --------------------------------------------------------------------------- parsing

class _Numbers:
    """The numbers after the TILT line, each with its line number, read field by field."""

    def __init__(self, tokens, label, last_line):
        self.tokens, self.pos, self.label, self.last_line = tokens, 0, label, last_line
        self.expected = None

    def _fail(self, msg):
        raise IESError(f"{self.label}: {msg}")

    def number(self, what):
        if self.pos >= len(self.tokens):
            exp = f"; expected {self.expected} numbers after the TILT line, found {len(self.tokens)}" \
                if self.expected else ""
            self._fail(f"the data ends (line {self.last_line}) before {what}: too few numbers{exp}")
        tok, line = self.tokens[self.pos]
        self.pos += 1
        try:
            val = float(tok)
        except ValueError:
            self._fail(f"line {line}, {what}: {tok!r} is not a number")
        if not math.isfinite(val):
            self._fail(f"line {line}, {what}: {tok!r} is not a finite number")
        return val, line

    def integer(self, what, minimum=None):
        val, line = self.number(what)
        if val != int(val):
            self._fail(f"line {line}, {what}: {val!r} is not an integer")
        val = int(val)
        if minimum is not None and val < minimum:
            self._fail(f"line {line}, {what}: {val} is less than {minimum}")
        return val, line

    def array(self, n, what):
        out = np.empty(n)
        lines = np.empty(n, dtype=int)
        for i in range(n):
            out[i], lines[i] = self.number(what(i))
        return out, lines


def _header(lines):
    """(version, keywords, index of the TILT line)."""
    version, keywords, tilt = "LM-63-1986", [], None
    for i, raw in enumerate(lines):
        line = raw.strip()
        if line.upper().startswith("TILT="):
            tilt = i
            break
        if i == 0 and line.upper().startswith("IESNA"):
            version = line
        elif line.startswith("[") and "]" in line:
            key, _, val = line[1:].partition("]")
            key, val = key.strip().upper(), val.strip()
            if key == "MORE" and keywords:
                k0, v0 = keywords[-1]
                keywords[-1] = (k0, (v0 + " " + val).strip())
            else:
                keywords.append((key, val))
    return version, keywords, tilt


def _check_ascending(angles, lines, what, label):
    bad = np.nonzero(np.diff(angles) <= 0.0)[0]
    if bad.size:
        k = int(bad[0]) + 1
        raise IESError(f"{label}: line {lines[k]}, {what} angle {k + 1} ({angles[k]:g}) is not "
                       f"greater than {what} angle {k} ({angles[k - 1]:g}): the {what} angles "
                       f"must be strictly ascending")


def parse_ies(text, name="", *, ignore_tilt=False):
    """Parse LM-63 text into an :class:`IESProfile` (Cycles' expansion and factors applied).

    Only ``TILT=NONE`` is accepted unless ``ignore_tilt`` is true, which skips a ``TILT=INCLUDE``
    block and ignores a ``TILT=<file>`` reference as Cycles does (Cycles never applies tilt).
    Photometric types 1 (C), 2 (B) and 3 (A) are read, as in Cycles. Raises :class:`IESError`
    naming the line and field for anything malformed.
    """
    label = f"IES file {name!r}" if name else "IES file"
    if not isinstance(text, str):
        raise IESError(f"{label}: expected text, got {type(text).__name__}")
    lines = text.lstrip("\ufeff").replace("\r\n", "\n").replace("\r", "\n").split("\n")
    version, keywords, tilt = _header(lines)
    if tilt is None:
        raise IESError(f"{label}: no 'TILT=' line: not an IES LM-63 file (the header must end "
                       f"with TILT=NONE)")
    tilt_value = lines[tilt].strip()[5:].strip()
    if tilt_value.upper() != "NONE" and not ignore_tilt:
        raise IESError(f"{label}: line {tilt + 1}: TILT={tilt_value} is not supported, only "
                       f"TILT=NONE (Cycles ignores tilt data; pass ignore_tilt=True to do the same)")

    tokens = [(tok, ln) for ln, raw in enumerate(lines[tilt + 1:], start=tilt + 2)
              for tok in raw.replace(",", " ").split()]
    nums = _Numbers(tokens, label, len(lines))
    if tilt_value.upper() == "INCLUDE":
        nums.number("TILT lamp-to-luminaire geometry")
        n_tilt, _ = nums.integer("TILT number of angle / factor pairs", minimum=0)
        for i in range(2 * n_tilt):
            nums.number(f"TILT {'angle' if i < n_tilt else 'factor'} {i % n_tilt + 1}")

    nums.integer("number of lamps")
    nums.number("lumens per lamp")
    multiplier, _ = nums.number("candela multiplier")
    n_v, _ = nums.integer("number of vertical angles", minimum=1)
    n_h, _ = nums.integer("number of horizontal angles", minimum=1)
    ptype, ptype_line = nums.integer("photometric type")
    if ptype not in _TYPE_NAMES:
        raise IESError(f"{label}: line {ptype_line}, photometric type: {ptype} is not supported "
                       f"(1 = type C, 2 = type B, 3 = type A)")
    nums.integer("units type")
    for what in ("luminous width", "luminous length", "luminous height"):
        nums.number(what)
    ballast, _ = nums.number("ballast factor")
    ballast_lamp, _ = nums.number("ballast-lamp photometric factor")
    nums.number("input watts")
    nums.expected = nums.pos + n_v + n_h + n_v * n_h
    if nums.expected > len(tokens):
        missing = nums.expected - len(tokens)
        raise IESError(f"{label}: too few numbers: {n_v} vertical x {n_h} horizontal angles need "
                       f"{nums.expected} numbers after the TILT line, the file has "
                       f"{len(tokens)} ({missing} missing, data ends at line {len(lines)})")

    v, v_lines = nums.array(n_v, lambda i: f"vertical angle {i + 1}")
    h, h_lines = nums.array(n_h, lambda i: f"horizontal angle {i + 1}")
    cd, _ = nums.array(n_v * n_h, lambda k: f"candela value (horizontal {k // n_v + 1}, "
                                            f"vertical {k % n_v + 1})")
    _check_ascending(v, v_lines, "vertical", label)
    _check_ascending(h, h_lines, "horizontal", label)

    cd = cd.reshape(n_h, n_v) * (multiplier * ballast * ballast_lamp)
    process = {1: _process_type_c, 2: _process_type_b, 3: _process_type_a}[ptype]
    v, h, cd = process(v, h, cd)
    return IESProfile(v, h, cd, CYCLES_CANDELA_TO_WATT, name, ptype,
                      (("VERSION", version),) + tuple(keywords))


def _close(a, b):
    return abs(float(a) - float(b)) < _ANGLE_CLOSE


def _process_type_c(v, h, cd):
    """util/ies.cpp IESFile::process_type_c: H symmetry expansion; V kept as in the file."""
    h = h.copy()
    if _close(h[0], 90.0):
        h -= 90.0                                   # 90-270 files -> 0-180
    if h.size == 1:
        h = np.array([0.0, 360.0])                  # rotationally symmetric
        cd = np.concatenate([cd, cd])
    if _close(h[-1], 90.0):                         # one quadrant -> 0-180
        h = np.concatenate([h, 180.0 - h[-2::-1]])
        cd = np.concatenate([cd, cd[-2::-1]])
    if _close(h[-1], 180.0):                        # half -> 0-360
        h = np.concatenate([h, 360.0 - h[-2::-1]])
        cd = np.concatenate([cd, cd[-2::-1]])
    if _close(h[0], 0.0) and not _close(h[-1], 360.0):
        gap = 360.0 - h[-1]                         # a missing 360 column
        if _close(h[-1] - h[-2], gap) or _close(h[1] - h[0], gap):
            h = np.append(h, 360.0)
            cd = np.concatenate([cd, cd[:1]])
    return v, h, cd


def _process_type_b(v, h, cd):
    """util/ies.cpp IESFile::process_type_b: transpose, then mirror / shift both axes to 0-180."""
    h, v, cd = v.copy(), h.copy(), cd.T.copy()      # swap the roles of the angles
    if _close(h[0], 0.0):
        h = np.concatenate([90.0 - h[:0:-1], 90.0 + h])
        cd = np.concatenate([cd[:0:-1], cd])
    else:
        h = h + 90.0
    if _close(v[0], 0.0):
        v = np.concatenate([90.0 - v[:0:-1], 90.0 + v])
        cd = np.concatenate([cd[:, :0:-1], cd], axis=1)
    else:
        v = v + 90.0
    return v, h, cd


def _process_type_a(v, h, cd):
    """util/ies.cpp IESFile::process_type_a: V + 90, H -> 180 - H (mirrored if it starts at 0)."""
    v = v + 90.0
    new_h, new_cd = 180.0 - h[::-1], cd[::-1]
    if _close(h[0], 0.0):
        new_h = np.concatenate([new_h, 180.0 + h[1:]])
        new_cd = np.concatenate([new_cd, cd[1:]])
    return v, new_h, new_cd


def load_ies(path, *, ignore_tilt=False):
    """Read an .ies file (UTF-8, falling back to Latin-1) and parse it; the name is the file stem."""
    with open(path, "rb") as fh:
        raw = fh.read()
    try:
        text = raw.decode("utf-8")
    except UnicodeDecodeError:
        text = raw.decode("latin-1")
    name = os.path.splitext(os.path.basename(os.fspath(path)))[0]
    return parse_ies(text, name, ignore_tilt=ignore_tilt)


# --------------------------------------------------------------------------- writing

def _fmt(x):
    s = repr(float(x))
    return s[:-2] if s.endswith(".0") else s


def _wrap(values, per_line=8):
    vals = [_fmt(x) for x in np.asarray(values, dtype=np.float64).reshape(-1)]
    return [" ".join(vals[i:i + per_line]) for i in range(0, len(vals), per_line)]


def write_ies(path_or_None, vertical_deg, horizontal_deg, candela, lumens=-1, multiplier=1.0, *,
              photometric_type=PHOTOMETRIC_TYPE_C, ballast_factor=1.0, ballast_lamp_factor=1.0,
              keywords=None):
    """LM-63-2002 text for a profile (TILT=NONE, metres, zero luminous size); written to
    ``path_or_None`` unless it is None. ``candela`` is (n_horizontal, n_vertical) and is written
    as given (a reader multiplies it by ``multiplier`` and the ballast factors). ``lumens`` -1 is
    absolute photometry. ``keywords`` (dict) override / extend the default header keywords."""
    v = np.asarray(vertical_deg, dtype=np.float64).reshape(-1)
    h = np.asarray(horizontal_deg, dtype=np.float64).reshape(-1)
    cd = np.asarray(candela, dtype=np.float64)
    if cd.shape != (h.size, v.size):
        raise ValueError(f"candela has shape {cd.shape}, expected (n_horizontal, n_vertical) "
                         f"= ({h.size}, {v.size})")
    for arr, what in ((v, "vertical"), (h, "horizontal")):
        if arr.size == 0 or np.any(np.diff(arr) <= 0) or not np.all(np.isfinite(arr)):
            raise ValueError(f"{what} angles must be finite, non-empty and strictly ascending")
    if not np.all(np.isfinite(cd)):
        raise ValueError("candela values must be finite")
    if photometric_type not in _TYPE_NAMES:
        raise ValueError(f"photometric type must be 1, 2 or 3, not {photometric_type!r}")
    kw = {"TEST": "Firmament synthetic profile", "TESTLAB": "Firmament", "ISSUEDATE": "N/A",
          "MANUFAC": "Firmament", "LUMINAIRE": "synthetic"}
    kw.update({k.strip("[]").upper(): str(val) for k, val in (keywords or {}).items()})
    out = ["IESNA:LM-63-2002"]
    out += [f"[{k}] {val}".rstrip() for k, val in kw.items()]
    out.append("TILT=NONE")
    out.append(f"1 {_fmt(lumens)} {_fmt(multiplier)} {v.size} {h.size} {int(photometric_type)} 2 0 0 0")
    out.append(f"{_fmt(ballast_factor)} {_fmt(ballast_lamp_factor)} 0")
    out += _wrap(v)
    out += _wrap(h)
    for row in cd:
        out += _wrap(row)
    text = "\n".join(out) + "\n"
    if path_or_None is not None:
        with open(path_or_None, "w", encoding="latin-1", errors="replace", newline="\n") as fh:
            fh.write(text)
    return text


# --------------------------------------------------------------------------- evaluation

def cycles_angles(profile):
    """(h, v) angle tables in radians as Cycles stores them: float32 ``deg * (M_PI_F / 180.f)``
    (util/ies.cpp IESFile::process), returned as float64 arrays."""
    h = (profile.horizontal_deg.astype(_F32) * _DEG2RAD_F).astype(np.float64)
    v = (profile.vertical_deg.astype(_F32) * _DEG2RAD_F).astype(np.float64)
    return h, v


def cycles_wrap_flags(profile):
    """(wrap_h, wrap_vlow, wrap_vhigh) exactly as kernel_ies_interp computes them, in float32.
    For a 0-360 x 0-180 table this is (False, True, False): see the module docstring."""
    h = profile.horizontal_deg.astype(_F32) * _DEG2RAD_F
    v = profile.vertical_deg.astype(_F32) * _DEG2RAD_F
    wrap_h = bool(h[0] < _EPS_F and h[-1] > _F32(_2PI_F - _EPS_F))
    return wrap_h, bool(v[0] < _EPS_F), bool(v[-1] > _F32(_PI_F - _EPS_F))


def _cubic(a, b, c, d, x):
    """util/math_base.h cubic_interp (Catmull-Rom between b and c)."""
    return 0.5 * (((d + 3.0 * (b - c) - a) * x + (2.0 * a - 5.0 * b + 4.0 * c - d)) * x
                  + (c - a)) * x + b


def _interp(profile, h_angle, v_angle, closed=False):
    """kernel_ies_interp on radian arrays (broadcast). ``closed`` also accepts the last angle of
    each axis (the limit from below; Cycles returns 0 there) for baking tables."""
    h_angle, v_angle = np.broadcast_arrays(np.asarray(h_angle, np.float64),
                                           np.asarray(v_angle, np.float64))
    H, V = cycles_angles(profile)
    vals = profile.values
    h_num, v_num = H.size, V.size
    if h_num < 2 or v_num < 2:
        return np.zeros(h_angle.shape)
    if closed:
        valid = (v_angle >= V[0]) & (v_angle <= V[-1]) & (h_angle >= H[0]) & (h_angle <= H[-1])
    else:
        valid = (v_angle >= V[0]) & (v_angle < V[-1]) & (h_angle >= H[0]) & (h_angle < H[-1])
    wrap_h, wrap_vlow, wrap_vhigh = cycles_wrap_flags(profile)
    # for (h_i = 0; H[h_i + 1] < h_angle; h_i++);
    h_i = np.clip(np.searchsorted(H, h_angle, side="left") - 1, 0, h_num - 2)
    v_i = np.clip(np.searchsorted(V, v_angle, side="left") - 1, 0, v_num - 2)
    h_frac = (h_angle - H[h_i]) / (H[h_i + 1] - H[h_i])
    v_frac = (v_angle - V[v_i]) / (V[v_i + 1] - V[v_i])

    def vertical(col):
        b = vals[col, v_i]
        c = vals[col, v_i + 1]
        a = np.where(v_i > 0, vals[col, np.maximum(v_i - 1, 0)], vals[col, 1] if wrap_vlow else b)
        d_idx = np.minimum(v_i + 2, v_num - 1)
        d = np.where(v_i + 2 < v_num, vals[col, d_idx], vals[col, v_num - 2] if wrap_vhigh else c)
        return _cubic(a, b, c, d, v_frac)

    b = vertical(h_i)
    c = vertical(h_i + 1)
    a = np.where(h_i > 0, vertical(np.maximum(h_i - 1, 0)),
                 vertical(np.full_like(h_i, h_num - 2)) if wrap_h else b)
    d = np.where(h_i + 2 < h_num, vertical(np.minimum(h_i + 2, h_num - 1)),
                 vertical(np.ones_like(h_i)) if wrap_h else b)      # Cycles: b, not c
    out = np.maximum(_cubic(a, b, c, d, h_frac), 0.0)
    return np.where(valid, out, 0.0)


def _normalised(directions):
    d = np.asarray(directions, dtype=np.float64)
    if d.shape[-1:] != (3,):
        raise ValueError(f"directions must have shape (..., 3), got {d.shape}")
    n = np.linalg.norm(d, axis=-1, keepdims=True)
    ok = n[..., 0] > 0.0
    return np.where(n > 0.0, d / np.where(n > 0.0, n, 1.0), 0.0), ok


def evaluate(profile, directions, strength=1.0):
    """The IES node's Fac for light-local ``directions`` (..., 3) from the light towards the
    shading point (normalised here, like ``svm_node_ies``); shape (...). ``strength`` is the
    node's Strength input. Zero outside the profile's angle ranges and for zero vectors."""
    d, ok = _normalised(directions)
    d32 = d.astype(_F32)
    v_angle = np.arccos(np.clip(-d32[..., 2], _F32(-1.0), _F32(1.0)))       # safe_acosf(-z)
    h_angle = np.arctan2(d32[..., 0], d32[..., 1]) + _PI_F                   # atan2f(x, y) + pi
    out = _interp(profile, h_angle.astype(np.float64), v_angle.astype(np.float64))
    return np.where(ok, strength * out, 0.0)


def to_table(profile, n_theta=64, n_phi=32):
    """(n_phi, n_theta) float32 table of Fac: row i at H = 2 pi i / n_phi, column j at
    V = pi j / (n_theta - 1); sample it as :func:`sample_table` does."""
    if n_theta < 2 or n_phi < 1:
        raise ValueError("need n_theta >= 2 and n_phi >= 1")
    theta = math.pi * np.arange(n_theta) / (n_theta - 1)
    phi = 2.0 * math.pi * np.arange(n_phi) / n_phi
    return _interp(profile, phi[:, None], theta[None, :], closed=True).astype(np.float32)


def table_uv(directions, n_theta, n_phi):
    """Texture coordinates (u, v) of light-local ``directions`` in a :func:`to_table` texture:
    u = (theta / pi (n_theta - 1) + 0.5) / n_theta, v = phi / (2 pi) + 0.5 / n_phi, with
    theta = acos(-z), phi = atan2(x, y) + pi (the GLSL twin must use exactly this)."""
    d, _ = _normalised(directions)
    theta = np.arccos(np.clip(-d[..., 2], -1.0, 1.0))
    phi = np.arctan2(d[..., 0], d[..., 1]) + math.pi
    u = (theta / math.pi * (n_theta - 1) + 0.5) / n_theta
    v = phi / (2.0 * math.pi) + 0.5 / n_phi
    return u, v


def sample_table(table, directions):
    """Numpy twin of the shader lookup: OpenGL bilinear filtering of ``table`` (n_phi, n_theta)
    at :func:`table_uv`, clamp-to-edge along u (theta), repeat along v (phi). Zero vectors give 0."""
    table = np.asarray(table, dtype=np.float64)
    n_phi, n_theta = table.shape
    _, ok = _normalised(directions)
    u, v = table_uv(directions, n_theta, n_phi)
    x = u * n_theta - 0.5
    y = v * n_phi - 0.5
    x0 = np.floor(x)
    y0 = np.floor(y)
    fx, fy = x - x0, y - y0
    x0 = x0.astype(int)
    y0 = y0.astype(int)
    xa, xb = np.clip(x0, 0, n_theta - 1), np.clip(x0 + 1, 0, n_theta - 1)
    ya, yb = np.mod(y0, n_phi), np.mod(y0 + 1, n_phi)
    top = table[ya, xa] * (1.0 - fx) + table[ya, xb] * fx
    bottom = table[yb, xa] * (1.0 - fx) + table[yb, xb] * fx
    return np.where(ok, top * (1.0 - fy) + bottom * fy, 0.0)
