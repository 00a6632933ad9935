"""shaders_glsl/nodes_lib.glsl against its numpy twin core/shader_nodes.py on llvmpipe: every Math
and Vector Math operation, every colour blend mode, the colour-space conversions, Map Range, Clamp,
Invert, Gamma, Bright/Contrast, Hue/Saturation/Value, Mapping, Fresnel, Layer Weight, the
Principled F0, the tangent-space normal map and the hand-filtered image sampling (every
interpolation and extension), over random inputs. The test fragment shader is generated: case k
of a table calls one function on the inputs of texel column x."""
import os
import tempfile

import gpu
import numpy as np
import pytest

from bl_ext.user_default.firmament.addon.engine import shaders
from bl_ext.user_default.firmament.addon.engine.gpu_scene import float_texture
from bl_ext.user_default.firmament.core import shader_nodes as sn

N = 256          # cases per function
ROWS = 4         # vec4 inputs per case

_DIR = tempfile.mkdtemp(prefix="firmament_node_twins_")


def _shader(calls):
    """A fullscreen shader whose u_mode = k evaluates calls[k] (GLSL returning vec4 from a, b, c, d)."""
    body = "\n".join(f"  {'if' if k == 0 else 'else if'} (u_mode == {k}) {{ r = {call}; }}" for k, call in enumerate(calls))
    src = f"""#include "nodes_lib.glsl"
vec4 in_(int row) {{ return texelFetch(inputs, ivec2(int(gl_FragCoord.x), row), 0); }}
void main()
{{
  vec4 a = in_(0), b = in_(1), c = in_(2), d = in_(3);
  vec4 r = vec4(0.0);
{body}
  out_color = r;
}}
"""
    name = f"node_twins_{abs(hash(src)) % 10**12}_frag.glsl"
    path = os.path.join(_DIR, name)
    with open(path, "w") as f:
        f.write(src)
    desc = shaders.fullscreen_desc("node_twins", name, include_dirs=(_DIR,),
                                   samplers=((0, "FLOAT_2D", "inputs"), (1, "FLOAT_2D", "image")),
                                   push_constants=(("INT", "u_mode"),))
    return shaders.load_shader(desc)


def run(calls, inputs, image=None):
    """inputs (ROWS, N, 4) -> (len(calls), N, 4) float32 results."""
    shader = _shader(calls)
    n = inputs.shape[1]
    tex = float_texture(inputs.astype(np.float32))
    img = float_texture(image if image is not None else np.zeros((1, 1, 4)))
    target = gpu.types.GPUTexture((n, 1), format="RGBA32F")
    fb = gpu.types.GPUFrameBuffer(color_slots=(target,))
    out = []
    with fb.bind():
        for k in range(len(calls)):
            fb.clear(color=(0, 0, 0, 0))
            shaders.draw_fullscreen(shader, {"inputs": tex, "image": img}, {"u_mode": k})
            out.append(np.frombuffer(fb.read_color(0, 0, n, 1, 4, 0, "FLOAT"), np.float32).reshape(n, 4).copy())
    return np.stack(out)


def _f32(x):
    return np.asarray(x, np.float32).astype(np.float64)


def _close(got, want, rtol, atol, what):
    got, want = np.asarray(got, np.float64), np.asarray(want, np.float64)
    with np.errstate(invalid="ignore"):
        bad = ~((got == want) | (np.abs(got - want) <= atol + rtol * np.abs(want)))
    assert not bad.any(), (what, int(bad.sum()), got[bad][:5], want[bad][:5])


def test_math_operations_match_numpy():
    rng = np.random.default_rng(1)
    inputs = np.zeros((ROWS, N, 4))
    inputs[0, :, 0] = rng.uniform(-4, 4, N)
    inputs[1, :, 0] = rng.uniform(-4, 4, N)
    inputs[2, :, 0] = rng.uniform(-4, 4, N)
    inputs[0, :16, 0] = np.round(inputs[0, :16, 0])     # integers: POWER of negatives, COMPARE, ROUND
    inputs[1, :16, 0] = np.round(inputs[1, :16, 0])
    inputs[1, 16:20, 0] = 0.0                            # the safe operations' zero divisors
    a, b, c = (_f32(inputs[i, :, 0]) for i in range(3))
    ops = list(sn.MATH_OPS)
    got = run([f"vec4(node_math_{op}(a.x, b.x, c.x))" for op in ops], inputs)
    # llvmpipe's inverse trigonometry is a polynomial good to ~3e-4 rad (GLSL leaves its precision
    # to the implementation); everything else a few ulps (pow / exp / sinh of 4 are large: relative)
    loose = {"ARCSINE": 5e-4, "ARCCOSINE": 5e-4, "ARCTANGENT": 5e-4, "ARCTAN2": 5e-4}
    for k, op in enumerate(ops):
        want = sn.math(op, a, b, c)
        _close(got[k, :, 0], want, 2e-5, loose.get(op, 2e-6), op)


def test_vector_math_operations_match_numpy():
    rng = np.random.default_rng(2)
    inputs = np.zeros((ROWS, N, 4))
    for r in range(3):
        inputs[r, :, :3] = rng.uniform(-3, 3, (N, 3))
    inputs[3, :, 0] = rng.uniform(0.3, 1.5, N)
    inputs[1, :8, :3] = 0.0
    a, b, c = (_f32(inputs[i, :, :3]) for i in range(3))
    s = _f32(inputs[3, :, 0])
    ops = list(sn.VECTOR_OPS)
    calls = []
    for op in ops:
        if op in ("DOT_PRODUCT", "DISTANCE", "LENGTH"):
            calls.append(f"vec4(node_vvalue_{op}(a.xyz, b.xyz, c.xyz, d.x))")
        else:
            calls.append(f"vec4(node_vmath_{op}(a.xyz, b.xyz, c.xyz, d.x), 0.0)")
    got = run(calls, inputs)
    for k, op in enumerate(ops):
        v, val = sn.vector_math(op, a, b, c, s)
        want = val if op in ("DOT_PRODUCT", "DISTANCE", "LENGTH") else v
        g = got[k, :, 0] if op in ("DOT_PRODUCT", "DISTANCE", "LENGTH") else got[k, :, :3]
        _close(g, want, 2e-5, 2e-5, op)


def test_blend_modes_and_colour_conversions_match_numpy():
    rng = np.random.default_rng(3)
    inputs = np.zeros((ROWS, N, 4))
    inputs[0, :, :3] = rng.uniform(0, 1, (N, 3))
    inputs[1, :, :3] = rng.uniform(0, 1, (N, 3))
    inputs[2, :, 0] = rng.uniform(0, 1, N)
    inputs[1, :8, :3] = 0.0
    inputs[0, 8:16, :3] = inputs[0, 8:16, :1]           # greys: zero saturation branches
    c1, c2 = _f32(inputs[0, :, :3]), _f32(inputs[1, :, :3])
    t = _f32(inputs[2, :, 0])
    modes = list(sn.BLEND_MODES)
    calls = [f"vec4(node_mix_{m}(c.x, a.rgb, b.rgb), 0.0)" for m in modes]
    calls += ["vec4(node_rgb_to_hsv(a.rgb), 0.0)", "vec4(node_hsv_to_rgb(a.rgb), 0.0)",
              "vec4(node_rgb_to_hsl(a.rgb), 0.0)", "vec4(node_hsl_to_rgb(a.rgb), 0.0)",
              "vec4(node_invert(c.x, a.rgb), 0.0)", "vec4(node_gamma(a.rgb, c.x * 3.0), 0.0)",
              "vec4(node_bright_contrast(a.rgb, b.x - 0.5, b.y - 0.5), 0.0)",
              "vec4(node_hue_sat_val(b.x, b.y * 2.0, b.z * 2.0, c.x, a.rgb), 0.0)",
              "vec4(node_to_float(a.rgb))"]
    got = run(calls, inputs)
    for k, m in enumerate(modes):
        _close(got[k, :, :3], sn.mix_color(m, t, c1, c2), 1e-5, 2e-6, m)
    k = len(modes)
    wants = [sn.rgb_to_hsv(c1), sn.hsv_to_rgb(c1), sn.rgb_to_hsl(c1), sn.hsl_to_rgb(c1), sn.invert(t, c1),
             sn.gamma(c1, t * 3.0), sn.bright_contrast(c1, c2[:, 0] - 0.5, c2[:, 1] - 0.5),
             sn.hue_sat_val(c2[:, 0], c2[:, 1] * 2.0, c2[:, 2] * 2.0, t, c1)]
    names = ["rgb_to_hsv", "hsv_to_rgb", "rgb_to_hsl", "hsl_to_rgb", "invert", "gamma", "bright_contrast", "hsv"]
    for j, (w, name) in enumerate(zip(wants, names)):
        _close(got[k + j, :, :3], w, 1e-5, 3e-6, name)
    _close(got[k + len(wants), :, 0], sn.to_float(c1), 1e-6, 1e-7, "to_float")


@pytest.mark.parametrize("interp", ["LINEAR", "STEPPED", "SMOOTHSTEP", "SMOOTHERSTEP"])
def test_map_range_clamp_and_mapping_match_numpy(interp):
    rng = np.random.default_rng(4)
    inputs = np.zeros((ROWS, N, 4))
    inputs[0] = rng.uniform(-2, 2, (N, 4))
    inputs[1] = rng.uniform(-2, 2, (N, 4))
    inputs[2] = rng.uniform(-2, 2, (N, 4))
    inputs[3] = rng.uniform(0.2, 2, (N, 4))
    inputs[1, :8, 1] = inputs[1, :8, 0]                  # from_min == from_max
    a, b, c, d = (_f32(inputs[i]) for i in range(4))
    k = sn.MAP_RANGE_INTERP[interp] if hasattr(sn, "MAP_RANGE_INTERP") else \
        ["LINEAR", "STEPPED", "SMOOTHSTEP", "SMOOTHERSTEP"].index(interp)
    calls = [f"vec4(node_map_range(a.x, b.x, b.y, b.z, b.w, d.x * 4.0, {k}, true))",
             f"vec4(node_map_range(a.x, b.x, b.y, b.z, b.w, d.x * 4.0, {k}, false))",
             "vec4(node_clamp_range(a.x, b.x, b.y))",
             "vec4(node_mapping(a.xyz, b.xyz, c.xyz, d.xyz, 0), 0.0)",
             "vec4(node_mapping(a.xyz, b.xyz, c.xyz, d.xyz, 1), 0.0)",
             "vec4(node_mapping(a.xyz, b.xyz, c.xyz, d.xyz, 2), 0.0)",
             "vec4(node_mapping(a.xyz, b.xyz, c.xyz, d.xyz, 3), 0.0)"]
    got = run(calls, inputs)
    for j, clamp_r in enumerate((True, False)):
        want = sn.map_range(a[:, 0], b[:, 0], b[:, 1], b[:, 2], b[:, 3], d[:, 0] * 4.0, interp, clamp_r)
        _close(got[j, :, 0], want, 1e-4, 1e-5, f"map_range {interp} clamp={clamp_r}")
    _close(got[2, :, 0], sn.clamp(a[:, 0], b[:, 0], b[:, 1], "RANGE"), 0, 0, "clamp range")
    for j, vt in enumerate(("POINT", "TEXTURE", "VECTOR", "NORMAL")):
        _close(got[3 + j, :, :3], sn.mapping(a[:, :3], b[:, :3], c[:, :3], d[:, :3], vt), 2e-5, 2e-5, vt)


def test_view_dependent_nodes_and_normal_map_match_numpy():
    rng = np.random.default_rng(5)
    inputs = np.zeros((ROWS, N, 4))
    inputs[0, :, 0] = rng.uniform(-1, 1, N)                # cos(view, N)
    inputs[0, :, 1] = rng.uniform(1.0, 2.5, N)             # IOR
    inputs[0, :, 2] = rng.uniform(0, 1, N)                 # blend
    inputs[0, :, 3] = rng.uniform(0, 1, N) < 0.5           # backfacing
    t = rng.normal(size=(N, 3))
    inputs[1, :, :3] = t
    inputs[1, :, 3] = np.where(rng.uniform(size=N) < 0.5, -1.0, 1.0)
    inputs[2, :, :3] = rng.normal(size=(N, 3))
    inputs[3, :, :3] = rng.uniform(0, 1, (N, 3))
    x = _f32(inputs[0])
    got = run(["vec4(node_fresnel(a.y, a.x, a.w > 0.5))", "vec4(node_layer_weight(a.z, a.x, a.w > 0.5), 0.0, 0.0)",
               "vec4(node_dielectric_f0(a.z, a.y, d.rgb), 0.0)",
               "vec4(node_normal_map_tangent(b, c.xyz, d.rgb), 0.0)"], inputs)
    back = x[:, 3] > 0.5
    _close(got[0, :, 0], sn.fresnel(x[:, 1], x[:, 0], back), 2e-5, 1e-6, "fresnel")
    fr, facing = sn.layer_weight(x[:, 2], x[:, 0], back)
    _close(got[1, :, 0], fr, 2e-5, 1e-6, "layer_weight fresnel")
    _close(got[1, :, 1], facing, 2e-5, 2e-6, "layer_weight facing")
    _close(got[2, :, :3], sn.dielectric_f0(x[:, 2], x[:, 1], _f32(inputs[3, :, :3])), 1e-5, 1e-7, "f0")
    _close(got[3, :, :3], sn.normal_map_tangent(_f32(inputs[1]), _f32(inputs[2, :, :3]), _f32(inputs[3, :, :3])),
           1e-5, 1e-5, "normal map")


@pytest.mark.parametrize("interp,ext", [(i, e) for i in ("Closest", "Linear", "Cubic") for e in sn.EXTENSIONS])
def test_image_sampling_matches_numpy(interp, ext):
    rng = np.random.default_rng(6)
    img = rng.uniform(0, 1, (7, 5, 4)).astype(np.float32)     # odd sizes: wrap and mirror arithmetic
    inputs = np.zeros((ROWS, N, 4))
    inputs[0, :, :2] = rng.uniform(-1.5, 2.5, (N, 2))
    uv = _f32(inputs[0, :, :2])
    codes = {"Closest": 0, "Linear": 1, "Cubic": 2}
    got = run([f"node_image_sample(image, a.xy, {codes[interp]}, {list(sn.EXTENSIONS).index(ext)})"], inputs, img)
    want = sn.image_sample(img.astype(np.float64), uv, interp, ext)
    if interp == "Closest":
        # a sample exactly between two texels may round either way in float32: compare away from them
        f = np.stack([uv[:, 0] * 5, uv[:, 1] * 7], -1)
        keep = (np.abs(f - np.round(f)) > 1e-4).all(-1)
        _close(got[0][keep], want[keep], 0, 1e-6, f"{interp} {ext}")
    else:
        _close(got[0], want, 1e-5, 2e-6, f"{interp} {ext}")
