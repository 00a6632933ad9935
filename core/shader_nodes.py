"""The numpy twin of shaders_glsl/nodes_lib.glsl: Blender's shader nodes as Cycles evaluates them.

The engine compiles a material's node tree into GLSL (addon/engine/node_compiler.py); every node
function the generated code calls lives in nodes_lib.glsl and here, with the same name less the
`node_` prefix, and tests/gpu compares the two over random inputs. The definitions follow Cycles'
kernel (intern/cycles/kernel/svm/math_util.h, color_util.h, mix.h, map_range.h, brightness.h,
gamma.h, invert.h, hsv.h, ramp.h, fresnel.h; Blender 5.3), which is also what tests/blender's
Cycles renders of node graphs check: the "safe" operations return 0 where the plain one is
undefined (division by zero, the logarithm or square root of a negative, ...).

Floats are arrays of shape (...), vectors and colours (..., 3). Nothing here imports bpy.
"""
import numpy as np

from .colour import REC709_LUMINANCE

__all__ = ("MATH_OPS", "VECTOR_OPS", "BLEND_MODES", "math", "vector_math", "mix_color", "map_range",
           "clamp", "invert", "gamma", "bright_contrast", "hue_sat_val", "rgb_to_hsv", "hsv_to_rgb",
           "rgb_to_hsl", "hsl_to_rgb", "ramp_lookup", "fresnel", "layer_weight", "fresnel_dielectric_cos",
           "image_sample", "INTERPOLATIONS", "EXTENSIONS", "bump", "dielectric_f0", "LUMINANCE", "to_float",
           "euler_matrix", "mapping", "normal_map_tangent", "object_random")

LUMINANCE = REC709_LUMINANCE   # Cycles' colour -> float: the scene's luminance (Rec.709)

MATH_OPS = ("ADD", "SUBTRACT", "MULTIPLY", "DIVIDE", "MULTIPLY_ADD", "POWER", "LOGARITHM", "SQRT",
            "INVERSE_SQRT", "ABSOLUTE", "EXPONENT", "MINIMUM", "MAXIMUM", "LESS_THAN", "GREATER_THAN",
            "SIGN", "COMPARE", "SMOOTH_MIN", "SMOOTH_MAX", "ROUND", "FLOOR", "CEIL", "TRUNC", "FRACT",
            "MODULO", "FLOORED_MODULO", "WRAP", "SNAP", "PINGPONG", "SINE", "COSINE", "TANGENT",
            "ARCSINE", "ARCCOSINE", "ARCTANGENT", "ARCTAN2", "SINH", "COSH", "TANH", "RADIANS", "DEGREES")

VECTOR_OPS = ("ADD", "SUBTRACT", "MULTIPLY", "DIVIDE", "MULTIPLY_ADD", "CROSS_PRODUCT", "PROJECT",
              "REFLECT", "REFRACT", "FACEFORWARD", "DOT_PRODUCT", "DISTANCE", "LENGTH", "SCALE",
              "NORMALIZE", "ABSOLUTE", "POWER", "SIGN", "MINIMUM", "MAXIMUM", "FLOOR", "CEIL", "FRACTION",
              "MODULO", "FLOORED_MODULO", "WRAP", "SNAP", "SINE", "COSINE", "TANGENT")

BLEND_MODES = ("MIX", "DARKEN", "MULTIPLY", "BURN", "LIGHTEN", "SCREEN", "DODGE", "ADD", "OVERLAY",
               "SOFT_LIGHT", "LINEAR_LIGHT", "DIFFERENCE", "EXCLUSION", "SUBTRACT", "DIVIDE", "HUE",
               "SATURATION", "COLOR", "VALUE")

INTERPOLATIONS = ("Closest", "Linear", "Cubic", "Smart")
EXTENSIONS = ("REPEAT", "EXTEND", "CLIP", "MIRROR")


def _f(x):
    return np.asarray(x, np.float64)


def to_float(colour):
    """Cycles' implicit colour -> float conversion (luminance)."""
    return _f(colour) @ LUMINANCE


# ------------------------------------------------------------------------------------------------
# Math
# ------------------------------------------------------------------------------------------------

def _safe_div(a, b):
    return np.where(b != 0.0, a / np.where(b != 0.0, b, 1.0), 0.0)


def _safe_pow(a, b):
    # Cycles safe_powf: a negative base with a non-integer exponent gives 0
    bad = (a < 0.0) & (b != np.floor(b))
    with np.errstate(all="ignore"):
        out = np.power(np.where(bad, 1.0, a), b)
    return np.where(bad, 0.0, out)


def _safe_fmod(a, b):
    return np.where(b != 0.0, np.fmod(a, np.where(b != 0.0, b, 1.0)), 0.0)


def _floored_mod(a, b):
    safe = np.where(b != 0.0, b, 1.0)
    return np.where(b != 0.0, a - np.floor(a / safe) * safe, 0.0)


def _wrap(v, vmax, vmin):
    rng = vmax - vmin
    safe = np.where(rng != 0.0, rng, 1.0)
    return np.where(rng != 0.0, v - safe * np.floor((v - vmin) / safe), vmin)


def _snap(a, b):
    safe = np.where(b != 0.0, b, 1.0)
    return np.where(b != 0.0, np.floor(a / safe) * safe, 0.0)


def _pingpong(a, b):
    safe = np.where(b != 0.0, b, 1.0)
    x = (a - safe) / (safe * 2.0)
    return np.where(b != 0.0, np.abs((x - np.floor(x)) * safe * 2.0 - safe), 0.0)


def _smoothmin(a, b, c):
    safe = np.where(c != 0.0, c, 1.0)
    h = np.maximum(safe - np.abs(a - b), 0.0) / safe
    return np.where(c != 0.0, np.minimum(a, b) - h * h * h * safe * (1.0 / 6.0), np.minimum(a, b))


def _sign(a):
    return np.where(a > 0.0, 1.0, np.where(a < 0.0, -1.0, 0.0))


def _trunc(a):
    return np.where(a >= 0.0, np.floor(a), np.ceil(a))


def math(op, a, b=0.0, c=0.0, use_clamp=False):
    """Blender's Math node (operation `op`, inputs a, b, c), Cycles' definitions."""
    a, b, c = _f(a), _f(b), _f(c)
    with np.errstate(all="ignore"):
        r = {
            "ADD": lambda: a + b,
            "SUBTRACT": lambda: a - b,
            "MULTIPLY": lambda: a * b,
            "DIVIDE": lambda: _safe_div(a, b),
            "MULTIPLY_ADD": lambda: a * b + c,
            "POWER": lambda: _safe_pow(a, b),
            "LOGARITHM": lambda: np.where((a > 0.0) & (b > 0.0),
                                          np.log(np.where(a > 0.0, a, 1.0)) / np.log(np.where(b > 0.0, b, 2.0)), 0.0),
            "SQRT": lambda: np.where(a > 0.0, np.sqrt(np.maximum(a, 0.0)), 0.0),
            "INVERSE_SQRT": lambda: np.where(a > 0.0, 1.0 / np.sqrt(np.where(a > 0.0, a, 1.0)), 0.0),
            "ABSOLUTE": lambda: np.abs(a),
            "EXPONENT": lambda: np.exp(a),
            "MINIMUM": lambda: np.minimum(a, b),
            "MAXIMUM": lambda: np.maximum(a, b),
            "LESS_THAN": lambda: (a < b).astype(np.float64),
            "GREATER_THAN": lambda: (a > b).astype(np.float64),
            "SIGN": lambda: _sign(a),
            "COMPARE": lambda: (np.abs(a - b) <= np.maximum(c, 1e-5)).astype(np.float64),
            "SMOOTH_MIN": lambda: _smoothmin(a, b, c),
            "SMOOTH_MAX": lambda: -_smoothmin(-a, -b, c),
            "ROUND": lambda: np.floor(a + 0.5),
            "FLOOR": lambda: np.floor(a),
            "CEIL": lambda: np.ceil(a),
            "TRUNC": lambda: _trunc(a),
            "FRACT": lambda: a - np.floor(a),
            "MODULO": lambda: _safe_fmod(a, b),
            "FLOORED_MODULO": lambda: _floored_mod(a, b),
            "WRAP": lambda: _wrap(a, b, c),
            "SNAP": lambda: _snap(a, b),
            "PINGPONG": lambda: _pingpong(a, b),
            "SINE": lambda: np.sin(a),
            "COSINE": lambda: np.cos(a),
            "TANGENT": lambda: np.tan(a),
            "ARCSINE": lambda: np.arcsin(np.clip(a, -1.0, 1.0)),
            "ARCCOSINE": lambda: np.arccos(np.clip(a, -1.0, 1.0)),
            "ARCTANGENT": lambda: np.arctan(a),
            "ARCTAN2": lambda: np.arctan2(a, b),
            "SINH": lambda: np.sinh(a),
            "COSH": lambda: np.cosh(a),
            "TANH": lambda: np.tanh(a),
            "RADIANS": lambda: a * (np.pi / 180.0),
            "DEGREES": lambda: a * (180.0 / np.pi),
        }[op]()
    return np.clip(r, 0.0, 1.0) if use_clamp else r


def _dot(a, b):
    return np.sum(a * b, -1)


def _normalize(v):
    n = np.linalg.norm(v, axis=-1, keepdims=True)
    return np.where(n > 0.0, v / np.where(n > 0.0, n, 1.0), 0.0)


def vector_math(op, a, b=(0.0, 0.0, 0.0), c=(0.0, 0.0, 0.0), scale=1.0):
    """Blender's Vector Math node: (vector (..., 3), value (...)); the Value output is 0 for the
    operations that make a vector, the Vector output 0 for those that make a value."""
    a, b, c = np.broadcast_arrays(_f(a), _f(b), _f(c))
    s = _f(scale)
    zero_v = np.zeros_like(a)
    zero_f = np.zeros(a.shape[:-1])
    with np.errstate(all="ignore"):
        if op == "DOT_PRODUCT":
            return zero_v, _dot(a, b)
        if op == "DISTANCE":
            return zero_v, np.linalg.norm(a - b, axis=-1)
        if op == "LENGTH":
            return zero_v, np.linalg.norm(a, axis=-1)
        if op == "PROJECT":
            bb = _dot(b, b)[..., None]
            v = np.where(bb != 0.0, b * _dot(a, b)[..., None] / np.where(bb != 0.0, bb, 1.0), 0.0)
        elif op == "REFLECT":
            n = _normalize(b)
            v = a - 2.0 * _dot(n, a)[..., None] * n
        elif op == "REFRACT":
            n = _normalize(b)
            eta = s[..., None] if np.ndim(s) else s
            d = _dot(n, a)[..., None]
            k = 1.0 - eta * eta * (1.0 - d * d)
            v = np.where(k < 0.0, 0.0, eta * a - (eta * d + np.sqrt(np.maximum(k, 0.0))) * n)
        elif op == "FACEFORWARD":
            v = np.where((_dot(c, b) < 0.0)[..., None], a, -a)
        else:
            v = {
                "ADD": lambda: a + b,
                "SUBTRACT": lambda: a - b,
                "MULTIPLY": lambda: a * b,
                "DIVIDE": lambda: _safe_div(a, b),
                "MULTIPLY_ADD": lambda: a * b + c,
                "CROSS_PRODUCT": lambda: np.cross(a, b),
                "SCALE": lambda: a * (s[..., None] if np.ndim(s) else s),
                "NORMALIZE": lambda: _normalize(a),
                "ABSOLUTE": lambda: np.abs(a),
                "POWER": lambda: _safe_pow(a, b),
                "SIGN": lambda: _sign(a),
                "MINIMUM": lambda: np.minimum(a, b),
                "MAXIMUM": lambda: np.maximum(a, b),
                "FLOOR": lambda: np.floor(a),
                "CEIL": lambda: np.ceil(a),
                "FRACTION": lambda: a - np.floor(a),
                "MODULO": lambda: _safe_fmod(a, b),
                "FLOORED_MODULO": lambda: _floored_mod(a, b),
                "WRAP": lambda: _wrap(a, b, c),
                "SNAP": lambda: _snap(a, b),
                "SINE": lambda: np.sin(a),
                "COSINE": lambda: np.cos(a),
                "TANGENT": lambda: np.tan(a),
            }[op]()
    return v, zero_f


# ------------------------------------------------------------------------------------------------
# Colour
# ------------------------------------------------------------------------------------------------

def rgb_to_hsv(rgb):
    rgb = _f(rgb)
    cmax = rgb.max(-1)
    cmin = rgb.min(-1)
    delta = cmax - cmin
    s = np.where(cmax != 0.0, delta / np.where(cmax != 0.0, cmax, 1.0), 0.0)
    safe = np.where(delta != 0.0, delta, 1.0)[..., None]
    c = (cmax[..., None] - rgb) / safe
    h = np.where(rgb[..., 0] == cmax, c[..., 2] - c[..., 1],
                 np.where(rgb[..., 1] == cmax, 2.0 + c[..., 0] - c[..., 2], 4.0 + c[..., 1] - c[..., 0]))
    h = h / 6.0
    h = np.where(h < 0.0, h + 1.0, h)
    h = np.where(s != 0.0, h, 0.0)
    return np.stack([h, s, cmax], -1)


def hsv_to_rgb(hsv):
    hsv = _f(hsv)
    h, s, v = hsv[..., 0], hsv[..., 1], hsv[..., 2]
    h = np.where(h == 1.0, 0.0, h) * 6.0
    i = np.floor(h)
    f = h - i
    p = v * (1.0 - s)
    q = v * (1.0 - s * f)
    t = v * (1.0 - s * (1.0 - f))
    cases = [np.stack(x, -1) for x in ((v, t, p), (q, v, p), (p, v, t), (p, q, v), (t, p, v), (v, p, q))]
    out = cases[5]
    for k in range(4, -1, -1):
        out = np.where((i == k)[..., None], cases[k], out)
    return np.where((s != 0.0)[..., None], out, np.stack([v, v, v], -1))


def rgb_to_hsl(rgb):
    rgb = _f(rgb)
    r, g, b = rgb[..., 0], rgb[..., 1], rgb[..., 2]
    cmax, cmin = rgb.max(-1), rgb.min(-1)
    l = np.minimum(1.0, (cmax + cmin) / 2.0)
    d = cmax - cmin
    same = cmax == cmin
    sd = np.where(same, 1.0, d)
    s = np.where(l > 0.5, d / np.where(same, 1.0, 2.0 - cmax - cmin), d / np.where(same, 1.0, cmax + cmin))
    h = np.where(cmax == r, (g - b) / sd + np.where(g < b, 6.0, 0.0),
                 np.where(cmax == g, (b - r) / sd + 2.0, (r - g) / sd + 4.0)) / 6.0
    return np.stack([np.where(same, 0.0, h), np.where(same, 0.0, s), l], -1)


def hsl_to_rgb(hsl):
    hsl = _f(hsl)
    h, s, l = hsl[..., 0], hsl[..., 1], hsl[..., 2]
    nr = np.clip(np.abs(h * 6.0 - 3.0) - 1.0, 0.0, 1.0)
    ng = np.clip(2.0 - np.abs(h * 6.0 - 2.0), 0.0, 1.0)
    nb = np.clip(2.0 - np.abs(h * 6.0 - 4.0), 0.0, 1.0)
    chroma = (1.0 - np.abs(2.0 * l - 1.0)) * s
    return np.stack([(nr - 0.5) * chroma + l, (ng - 0.5) * chroma + l, (nb - 0.5) * chroma + l], -1)


def mix_color(blend, t, c1, c2, clamp_factor=True, clamp_result=False):
    """The Mix node on colours (Cycles svm_mix), blend mode `blend`, factor t."""
    t = _f(t)
    if clamp_factor:
        t = np.clip(t, 0.0, 1.0)
    c1, c2 = np.broadcast_arrays(_f(c1), _f(c2))
    t3 = t[..., None] if np.ndim(t) else t
    tm = 1.0 - t3
    with np.errstate(all="ignore"):
        if blend == "MIX":
            out = c1 * tm + c2 * t3
        elif blend == "DARKEN":
            out = c1 * tm + np.minimum(c1, c2) * t3
        elif blend == "LIGHTEN":
            out = c1 * tm + np.maximum(c1, c2) * t3
        elif blend == "MULTIPLY":
            out = c1 * tm + c1 * c2 * t3
        elif blend == "SCREEN":
            out = 1.0 - (tm + t3 * (1.0 - c2)) * (1.0 - c1)
        elif blend == "OVERLAY":
            out = np.where(c1 < 0.5, c1 * (tm + 2.0 * t3 * c2), 1.0 - (tm + 2.0 * t3 * (1.0 - c2)) * (1.0 - c1))
        elif blend == "SUBTRACT":
            out = c1 - t3 * c2
        elif blend == "ADD":
            out = c1 + t3 * c2
        elif blend == "DIVIDE":
            out = np.where(c2 != 0.0, tm * c1 + t3 * c1 / np.where(c2 != 0.0, c2, 1.0), c1)
        elif blend == "DIFFERENCE":
            out = c1 * tm + np.abs(c1 - c2) * t3
        elif blend == "EXCLUSION":
            out = np.maximum(c1 * tm + (c1 + c2 - 2.0 * c1 * c2) * t3, 0.0)
        elif blend == "DODGE":
            tmp = 1.0 - t3 * c2
            q = c1 / np.where(tmp > 0.0, tmp, 1.0)
            out = np.where(c1 != 0.0, np.where(tmp <= 0.0, 1.0, np.where(q > 1.0, 1.0, q)), c1)
        elif blend == "BURN":
            tmp = tm + t3 * c2
            q = 1.0 - (1.0 - c1) / np.where(tmp > 0.0, tmp, 1.0)
            out = np.where(tmp <= 0.0, 0.0, np.clip(q, 0.0, 1.0))
        elif blend == "SOFT_LIGHT":
            scr = 1.0 - (1.0 - c2) * (1.0 - c1)
            out = tm * c1 + t3 * ((1.0 - c1) * c2 * c1 + c1 * scr)
        elif blend == "LINEAR_LIGHT":
            out = c1 + t3 * (2.0 * c2 - 1.0)
        elif blend in ("HUE", "SATURATION", "VALUE", "COLOR"):
            h1, h2 = rgb_to_hsv(c1), rgb_to_hsv(c2)
            if blend == "HUE":
                hsv = np.concatenate([h2[..., :1], h1[..., 1:]], -1)
                out = np.where((h2[..., 1:2] != 0.0), c1 * tm + hsv_to_rgb(hsv) * t3, c1)
            elif blend == "COLOR":
                hsv = np.concatenate([h2[..., :2], h1[..., 2:]], -1)
                out = np.where((h2[..., 1:2] != 0.0), c1 * tm + hsv_to_rgb(hsv) * t3, c1)
            elif blend == "SATURATION":
                hsv = np.concatenate([h1[..., :1], tm * h1[..., 1:2] + t3 * h2[..., 1:2], h1[..., 2:]], -1)
                out = np.where((h1[..., 1:2] != 0.0), hsv_to_rgb(hsv), c1)
            else:
                hsv = np.concatenate([h1[..., :2], tm * h1[..., 2:] + t3 * h2[..., 2:]], -1)
                out = hsv_to_rgb(hsv)
        else:
            raise ValueError(f"unknown blend mode {blend!r}")
    return np.clip(out, 0.0, 1.0) if clamp_result else out


def map_range(value, from_min, from_max, to_min, to_max, steps=4.0, interpolation="LINEAR", clamp_result=True):
    """The Map Range node (float), Cycles svm_node_map_range."""
    v, a, b, c, d, n = (_f(x) for x in (value, from_min, from_max, to_min, to_max, steps))
    with np.errstate(all="ignore"):
        same = a == b
        den = np.where(same, 1.0, b - a)
        if interpolation == "LINEAR":
            fac = np.where(same, 0.0, (v - a) / den)
        elif interpolation == "STEPPED":
            fac = np.where(same, 0.0, (v - a) / den)
            fac = np.where(n > 0.0, np.floor(fac * (n + 1.0)) / np.where(n > 0.0, n, 1.0), 0.0)
        elif interpolation in ("SMOOTHSTEP", "SMOOTHERSTEP"):
            lo, hi = np.minimum(a, b), np.maximum(a, b)
            x = np.clip((v - lo) / np.where(hi != lo, hi - lo, 1.0), 0.0, 1.0)
            x = np.where(hi != lo, x, np.where(v < lo, 0.0, 1.0))
            s = x * x * (3.0 - 2.0 * x) if interpolation == "SMOOTHSTEP" else x * x * x * (x * (x * 6.0 - 15.0) + 10.0)
            fac = np.where(a > b, 1.0 - s, s)
        else:
            raise ValueError(f"unknown interpolation {interpolation!r}")
        r = c + fac * (d - c)
    if clamp_result and interpolation in ("LINEAR", "STEPPED"):
        r = np.where(c > d, np.clip(r, d, c), np.clip(r, c, d))
    return r


def clamp(value, vmin, vmax, clamp_type="MINMAX"):
    v, a, b = _f(value), _f(vmin), _f(vmax)
    if clamp_type == "RANGE":
        return np.where(a > b, np.minimum(np.maximum(v, b), a), np.minimum(np.maximum(v, a), b))
    return np.minimum(np.maximum(v, a), b)


def invert(fac, colour):
    c = _f(colour)
    f = _f(fac)
    f3 = f[..., None] if np.ndim(f) else f
    return c * (1.0 - f3) + (1.0 - c) * f3


def gamma(colour, g):
    c = _f(colour)
    g3 = _f(g)[..., None] if np.ndim(g) else _f(g)
    with np.errstate(all="ignore"):
        return np.where(c > 0.0, np.power(np.where(c > 0.0, c, 1.0), g3), c)


def bright_contrast(colour, bright, contrast):
    c = _f(colour)
    br = _f(bright)[..., None] if np.ndim(bright) else _f(bright)
    co = _f(contrast)[..., None] if np.ndim(contrast) else _f(contrast)
    return np.maximum((1.0 + co) * c + (br - co * 0.5), 0.0)


def hue_sat_val(hue, sat, val, fac, colour):
    c = _f(colour)
    hsv = rgb_to_hsv(c)
    hue, sat, val, fac = (_f(x) for x in (hue, sat, val, fac))
    h = hsv[..., 0] + hue + 0.5
    h = h - np.floor(h)
    out = hsv_to_rgb(np.stack([h, np.clip(hsv[..., 1] * sat, 0.0, 1.0), hsv[..., 2] * val], -1))
    f3 = fac[..., None] if np.ndim(fac) else fac
    return np.maximum(f3 * out + (1.0 - f3) * c, 0.0)


def ramp_lookup(table, f, interpolate=True, extrapolate=False):
    """Cycles rgb_ramp_lookup: a (N, C) table over [0, 1] read at f (...), linearly between entries."""
    t = _f(table)
    n = len(t)
    f = _f(f)
    if extrapolate:
        lo = t[0] + (t[0] - t[1]) * (-f[..., None] * (n - 1))
        hi = t[n - 1] + (t[n - 1] - t[n - 2]) * ((f[..., None] - 1.0) * (n - 1))
    x = np.clip(f, 0.0, 1.0) * (n - 1)
    i = np.clip(x.astype(np.int64), 0, n - 1)
    frac = x - i
    a = t[i]
    if interpolate:
        b = t[np.minimum(i + 1, n - 1)]
        out = a * (1.0 - frac[..., None]) + b * frac[..., None]
    else:
        out = a
    if extrapolate:
        out = np.where((f < 0.0)[..., None], lo, np.where((f > 1.0)[..., None], hi, out))
    return out


# ------------------------------------------------------------------------------------------------
# Input nodes that see the view
# ------------------------------------------------------------------------------------------------

def fresnel_dielectric_cos(cosi, eta):
    c = np.abs(_f(cosi))
    eta = _f(eta)
    g = eta * eta - 1.0 + c * c
    gs = np.sqrt(np.maximum(g, 0.0))
    a = (gs - c) / np.where(gs + c != 0.0, gs + c, 1.0)
    b = (c * (gs + c) - 1.0) / (c * (gs - c) + 1.0)
    return np.where(g > 0.0, 0.5 * a * a * (1.0 + b * b), 1.0)


def fresnel(ior, cos_view, backfacing=False):
    """The Fresnel node: cos_view = dot(to the viewer, N)."""
    eta = np.maximum(_f(ior), 1e-5)
    eta = np.where(backfacing, 1.0 / eta, eta)
    return fresnel_dielectric_cos(cos_view, eta)


def layer_weight(blend, cos_view, backfacing=False):
    """The Layer Weight node: (Fresnel, Facing)."""
    blend = _f(blend)
    eta = np.maximum(1.0 - blend, 1e-5)
    eta = np.where(backfacing, eta, 1.0 / eta)
    fr = fresnel_dielectric_cos(cos_view, eta)
    f = np.abs(_f(cos_view))
    b = np.clip(blend, 0.0, 1.0 - 1e-5)
    b = np.where(b < 0.5, 2.0 * b, 0.5 / (1.0 - b))
    facing = 1.0 - np.where(blend != 0.5, np.power(f, b), f)
    return fr, facing


def dielectric_f0(specular, ior, tint):
    """Principled F0 of the dielectric layer (core.brdf.dielectric_f0 for linked inputs)."""
    ior = _f(ior)
    r0 = ((ior - 1.0) / (ior + 1.0)) ** 2
    return np.clip((r0 * _f(specular) * 2.0)[..., None] * _f(tint), 0.0, 1.0)


# ------------------------------------------------------------------------------------------------
# Image Texture
# ------------------------------------------------------------------------------------------------

def _wrap_index(i, n, extension):
    if extension == "REPEAT":
        return np.mod(i, n), np.ones(np.shape(i), bool)
    if extension == "MIRROR":
        m = np.mod(i, 2 * n)
        return np.where(m < n, m, 2 * n - 1 - m), np.ones(np.shape(i), bool)
    if extension == "CLIP":
        return np.clip(i, 0, n - 1), (i >= 0) & (i < n)
    return np.clip(i, 0, n - 1), np.ones(np.shape(i), bool)      # EXTEND


def _bspline(t):
    """Cubic B-spline weights of the 4 taps around a sample at fraction t (Cycles' "Cubic")."""
    t2, t3 = t * t, t * t * t
    return ((1.0 - 3.0 * t + 3.0 * t2 - t3) / 6.0, (4.0 - 6.0 * t2 + 3.0 * t3) / 6.0,
            (1.0 + 3.0 * t + 3.0 * t2 - 3.0 * t3) / 6.0, t3 / 6.0)


def image_sample(pixels, uv, interpolation="Linear", extension="REPEAT"):
    """Sample an (H, W, 4) image (row 0 at v = 0, texel centres at (i + 0.5) / W) at uv (..., 2)
    as Cycles does: Closest, Linear (bilinear) or Cubic / Smart (cubic B-spline), with the
    extension REPEAT, EXTEND, CLIP (transparent black outside [0, 1]) or MIRROR."""
    img = _f(pixels)
    h, w = img.shape[:2]
    uv = _f(uv)
    x = uv[..., 0] * w - 0.5
    y = uv[..., 1] * h - 0.5
    if extension == "CLIP":
        inside = (uv[..., 0] >= 0.0) & (uv[..., 0] <= 1.0) & (uv[..., 1] >= 0.0) & (uv[..., 1] <= 1.0)
    else:
        inside = np.ones(uv.shape[:-1], bool)

    def tap(ix, iy):
        ix, okx = _wrap_index(ix, w, extension)
        iy, oky = _wrap_index(iy, h, extension)
        return img[iy, ix] * (okx & oky)[..., None]

    if interpolation == "Closest":
        out = tap(np.floor(x + 0.5).astype(np.int64), np.floor(y + 0.5).astype(np.int64))
    elif interpolation == "Linear":
        x0, y0 = np.floor(x), np.floor(y)
        fx, fy = (x - x0)[..., None], (y - y0)[..., None]
        x0, y0 = x0.astype(np.int64), y0.astype(np.int64)
        out = ((tap(x0, y0) * (1 - fx) + tap(x0 + 1, y0) * fx) * (1 - fy)
               + (tap(x0, y0 + 1) * (1 - fx) + tap(x0 + 1, y0 + 1) * fx) * fy)
    else:
        x0, y0 = np.floor(x), np.floor(y)
        wx, wy = _bspline(x - x0), _bspline(y - y0)
        x0, y0 = x0.astype(np.int64), y0.astype(np.int64)
        out = 0.0
        for j in range(4):
            row = 0.0
            for i in range(4):
                row = row + tap(x0 - 1 + i, y0 - 1 + j) * wx[i][..., None]
            out = out + row * wy[j][..., None]
    return np.where(inside[..., None], out, 0.0)


# ------------------------------------------------------------------------------------------------
# Bump
# ------------------------------------------------------------------------------------------------

def bump(strength, distance, height, dhdx, dhdy, n, dpdx, dpdy, invert=False, front=True):
    """Blender's Bump node (EEVEE's node_bump): the perturbed normal from the height's screen-space
    differences dhdx, dhdy and the position's dpdx, dpdy (all (..., 3) or (...))."""
    n = _normalize(_f(n))
    dist = _f(distance) * ((-1.0 if invert else 1.0) * (1.0 if front else -1.0))
    dpdx, dpdy = _f(dpdx), _f(dpdy)
    rx = np.cross(dpdy, n)
    ry = np.cross(n, dpdx)
    det = _dot(dpdx, rx)
    surfgrad = _f(dhdx)[..., None] * rx + _f(dhdy)[..., None] * ry
    s = np.maximum(_f(strength), 0.0)
    out = _normalize(np.abs(det)[..., None] * n - (dist * np.sign(det))[..., None] * surfgrad)
    s3 = s[..., None] if np.ndim(s) else s
    return _normalize(n * (1.0 - s3) + out * s3)


# ------------------------------------------------------------------------------------------------
# Mapping
# ------------------------------------------------------------------------------------------------

def euler_matrix(rotation):
    """Cycles euler_to_transform: the XYZ Euler rotation R = Rz Ry Rx (rows), (..., 3, 3)."""
    r = _f(rotation)
    cx, cy, cz = np.cos(r[..., 0]), np.cos(r[..., 1]), np.cos(r[..., 2])
    sx, sy, sz = np.sin(r[..., 0]), np.sin(r[..., 1]), np.sin(r[..., 2])
    row0 = np.stack([cy * cz, sy * sx * cz - cx * sz, sy * cx * cz + sx * sz], -1)
    row1 = np.stack([cy * sz, sy * sx * sz + cx * cz, sy * cx * sz - sx * cz], -1)
    row2 = np.stack([-sy, cy * sx, cy * cx], -1)
    return np.stack([row0, row1, row2], -2)


def mapping(vector, location, rotation, scale, vector_type="POINT"):
    """The Mapping node (Cycles svm_mapping)."""
    v, loc, s = _f(vector), _f(location), _f(scale)
    m = euler_matrix(rotation)
    if vector_type == "POINT":
        return np.einsum("...ij,...j->...i", m, v * s) + loc
    if vector_type == "TEXTURE":
        return _safe_div(np.einsum("...ji,...j->...i", m, v - loc), s)
    if vector_type == "VECTOR":
        return np.einsum("...ij,...j->...i", m, v * s)
    if vector_type == "NORMAL":
        return _normalize(np.einsum("...ij,...j->...i", m, _safe_div(v, s)))
    raise ValueError(f"unknown vector type {vector_type!r}")


def normal_map_tangent(tangent, normal, colour):
    """Cycles' tangent-space normal map in object space: tangent (..., 4) with the bitangent sign in
    w, the (unnormalised) object-space normal, the map's colour -> the unnormalised mapped normal."""
    t = _f(tangent)
    n = _f(normal)
    m = _f(colour) * 2.0 - 1.0
    b = t[..., 3:4] * np.cross(n, t[..., :3])
    return m[..., 0:1] * t[..., :3] + m[..., 1:2] * b + m[..., 2:3] * n


# ------------------------------------------------------------------------------------------------
# Object Info > Random (Cycles: blender/object.cpp, util/hash.h)
# ------------------------------------------------------------------------------------------------

_M32 = 0xFFFFFFFF


def _rot(x, k):
    return ((x << k) | (x >> (32 - k))) & _M32


def hash_uint2(kx, ky):
    """Bob Jenkins' lookup3 final mix of two words (Cycles hash_uint2)."""
    a = b = c = (0xDEADBEEF + (2 << 2) + 13) & _M32
    b = (b + ky) & _M32
    a = (a + kx) & _M32
    c ^= b; c = (c - _rot(b, 14)) & _M32          # noqa: E702
    a ^= c; a = (a - _rot(c, 11)) & _M32          # noqa: E702
    b ^= a; b = (b - _rot(a, 25)) & _M32          # noqa: E702
    c ^= b; c = (c - _rot(b, 16)) & _M32          # noqa: E702
    a ^= c; a = (a - _rot(c, 4)) & _M32           # noqa: E702
    b ^= a; b = (b - _rot(a, 14)) & _M32          # noqa: E702
    c ^= b; c = (c - _rot(b, 24)) & _M32          # noqa: E702
    return c


def object_random(name, random_id=None):
    """Object Info's Random as Cycles makes it: an instance's depsgraph random_id, else
    hash_uint2(hash_string(object name), 0), as a float in [0, 1] (x / 0xFFFFFFFF)."""
    if random_id is None:
        h = 0
        for ch in str(name).encode("utf-8"):
            h = (h * 37 + ch) & _M32
        random_id = hash_uint2(h, 0)
    return (int(random_id) & _M32) / float(_M32)
