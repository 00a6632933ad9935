/* Blender's shader nodes as Cycles evaluates them: the functions the generated material code
 * (addon/engine/node_compiler.py) calls. Twin: core/shader_nodes.py (same names less `node_`);
 * tests/gpu/test_node_glsl.py compares them over random inputs. Math: node_math_<OP>(a, b, c);
 * vector math: node_vmath_<OP>(a, b, c, scale) -> vec3 and node_vvalue_<OP> -> float; colour
 * mixing: node_mix_<BLEND>(t, c1, c2). */
#ifndef NODES_LIB_GLSL
#define NODES_LIB_GLSL

#define NODE_PI 3.14159265358979323846

float node_to_float(vec3 c)
{
  return dot(c, vec3(0.2126, 0.7152, 0.0722));
}

float node_vec_to_float(vec3 v)
{
  return (v.x + v.y + v.z) * (1.0 / 3.0);
}

/* ---------------------------------------------------------------------------------------------
 * Math
 * ------------------------------------------------------------------------------------------- */

float node_safe_div(float a, float b)
{
  return b != 0.0 ? a / b : 0.0;
}

float node_safe_pow(float a, float b)
{
  if (a < 0.0 && b != floor(b)) {
    return 0.0;
  }
  if (a == 0.0) {
    return b > 0.0 ? 0.0 : (b == 0.0 ? 1.0 : 1.0 / 0.0);
  }
  float r = pow(abs(a), b);
  return (a < 0.0 && mod(b, 2.0) == 1.0) ? -r : r;
}

float node_safe_fmod(float a, float b)
{
  return b != 0.0 ? a - b * trunc(a / b) : 0.0;
}

float node_floored_mod(float a, float b)
{
  return b != 0.0 ? a - floor(a / b) * b : 0.0;
}

float node_wrapf(float v, float vmax, float vmin)
{
  float r = vmax - vmin;
  return r != 0.0 ? v - r * floor((v - vmin) / r) : vmin;
}

float node_snapf(float a, float b)
{
  return b != 0.0 ? floor(a / b) * b : 0.0;
}

float node_pingpongf(float a, float b)
{
  if (b == 0.0) {
    return 0.0;
  }
  float x = (a - b) / (b * 2.0);
  return abs((x - floor(x)) * b * 2.0 - b);
}

float node_smoothminf(float a, float b, float c)
{
  if (c != 0.0) {
    float h = max(c - abs(a - b), 0.0) / c;
    return min(a, b) - h * h * h * c * (1.0 / 6.0);
  }
  return min(a, b);
}

float node_signf(float a)
{
  return a > 0.0 ? 1.0 : (a < 0.0 ? -1.0 : 0.0);
}

float node_math_ADD(float a, float b, float c) { return a + b; }
float node_math_SUBTRACT(float a, float b, float c) { return a - b; }
float node_math_MULTIPLY(float a, float b, float c) { return a * b; }
float node_math_DIVIDE(float a, float b, float c) { return node_safe_div(a, b); }
float node_math_MULTIPLY_ADD(float a, float b, float c) { return a * b + c; }
float node_math_POWER(float a, float b, float c) { return node_safe_pow(a, b); }
float node_math_LOGARITHM(float a, float b, float c) { return (a > 0.0 && b > 0.0) ? log(a) / log(b) : 0.0; }
float node_math_SQRT(float a, float b, float c) { return a > 0.0 ? sqrt(a) : 0.0; }
float node_math_INVERSE_SQRT(float a, float b, float c) { return a > 0.0 ? inversesqrt(a) : 0.0; }
float node_math_ABSOLUTE(float a, float b, float c) { return abs(a); }
float node_math_EXPONENT(float a, float b, float c) { return exp(a); }
float node_math_MINIMUM(float a, float b, float c) { return min(a, b); }
float node_math_MAXIMUM(float a, float b, float c) { return max(a, b); }
float node_math_LESS_THAN(float a, float b, float c) { return a < b ? 1.0 : 0.0; }
float node_math_GREATER_THAN(float a, float b, float c) { return a > b ? 1.0 : 0.0; }
float node_math_SIGN(float a, float b, float c) { return node_signf(a); }
float node_math_COMPARE(float a, float b, float c) { return abs(a - b) <= max(c, 1e-5) ? 1.0 : 0.0; }
float node_math_SMOOTH_MIN(float a, float b, float c) { return node_smoothminf(a, b, c); }
float node_math_SMOOTH_MAX(float a, float b, float c) { return -node_smoothminf(-a, -b, c); }
float node_math_ROUND(float a, float b, float c) { return floor(a + 0.5); }
float node_math_FLOOR(float a, float b, float c) { return floor(a); }
float node_math_CEIL(float a, float b, float c) { return ceil(a); }
float node_math_TRUNC(float a, float b, float c) { return trunc(a); }
float node_math_FRACT(float a, float b, float c) { return a - floor(a); }
float node_math_MODULO(float a, float b, float c) { return node_safe_fmod(a, b); }
float node_math_FLOORED_MODULO(float a, float b, float c) { return node_floored_mod(a, b); }
float node_math_WRAP(float a, float b, float c) { return node_wrapf(a, b, c); }
float node_math_SNAP(float a, float b, float c) { return node_snapf(a, b); }
float node_math_PINGPONG(float a, float b, float c) { return node_pingpongf(a, b); }
float node_math_SINE(float a, float b, float c) { return sin(a); }
float node_math_COSINE(float a, float b, float c) { return cos(a); }
float node_math_TANGENT(float a, float b, float c) { return tan(a); }
float node_math_ARCSINE(float a, float b, float c) { return asin(clamp(a, -1.0, 1.0)); }
float node_math_ARCCOSINE(float a, float b, float c) { return acos(clamp(a, -1.0, 1.0)); }
float node_math_ARCTANGENT(float a, float b, float c) { return atan(a); }
float node_math_ARCTAN2(float a, float b, float c) { return atan(a, b); }
float node_math_SINH(float a, float b, float c) { return sinh(a); }
float node_math_COSH(float a, float b, float c) { return cosh(a); }
float node_math_TANH(float a, float b, float c) { return tanh(a); }
float node_math_RADIANS(float a, float b, float c) { return a * (NODE_PI / 180.0); }
float node_math_DEGREES(float a, float b, float c) { return a * (180.0 / NODE_PI); }

/* ---------------------------------------------------------------------------------------------
 * Vector math
 * ------------------------------------------------------------------------------------------- */

vec3 node_safe_normalize(vec3 v)
{
  float l = length(v);
  return l > 0.0 ? v / l : vec3(0.0);
}

#define NODE_V3(f) vec3(f(a.x, b.x, c.x), f(a.y, b.y, c.y), f(a.z, b.z, c.z))
vec3 node_vmath_ADD(vec3 a, vec3 b, vec3 c, float s) { return a + b; }
vec3 node_vmath_SUBTRACT(vec3 a, vec3 b, vec3 c, float s) { return a - b; }
vec3 node_vmath_MULTIPLY(vec3 a, vec3 b, vec3 c, float s) { return a * b; }
vec3 node_vmath_DIVIDE(vec3 a, vec3 b, vec3 c, float s) { return NODE_V3(node_math_DIVIDE); }
vec3 node_vmath_MULTIPLY_ADD(vec3 a, vec3 b, vec3 c, float s) { return a * b + c; }
vec3 node_vmath_CROSS_PRODUCT(vec3 a, vec3 b, vec3 c, float s) { return cross(a, b); }
vec3 node_vmath_PROJECT(vec3 a, vec3 b, vec3 c, float s)
{
  float bb = dot(b, b);
  return bb != 0.0 ? b * (dot(a, b) / bb) : vec3(0.0);
}
vec3 node_vmath_REFLECT(vec3 a, vec3 b, vec3 c, float s)
{
  vec3 n = node_safe_normalize(b);
  return a - 2.0 * dot(n, a) * n;
}
vec3 node_vmath_REFRACT(vec3 a, vec3 b, vec3 c, float s)
{
  vec3 n = node_safe_normalize(b);
  float d = dot(n, a);
  float k = 1.0 - s * s * (1.0 - d * d);
  return k < 0.0 ? vec3(0.0) : s * a - (s * d + sqrt(k)) * n;
}
vec3 node_vmath_FACEFORWARD(vec3 a, vec3 b, vec3 c, float s) { return dot(c, b) < 0.0 ? a : -a; }
vec3 node_vmath_DOT_PRODUCT(vec3 a, vec3 b, vec3 c, float s) { return vec3(0.0); }
vec3 node_vmath_DISTANCE(vec3 a, vec3 b, vec3 c, float s) { return vec3(0.0); }
vec3 node_vmath_LENGTH(vec3 a, vec3 b, vec3 c, float s) { return vec3(0.0); }
vec3 node_vmath_SCALE(vec3 a, vec3 b, vec3 c, float s) { return a * s; }
vec3 node_vmath_NORMALIZE(vec3 a, vec3 b, vec3 c, float s) { return node_safe_normalize(a); }
vec3 node_vmath_ABSOLUTE(vec3 a, vec3 b, vec3 c, float s) { return abs(a); }
vec3 node_vmath_POWER(vec3 a, vec3 b, vec3 c, float s) { return NODE_V3(node_math_POWER); }
vec3 node_vmath_SIGN(vec3 a, vec3 b, vec3 c, float s) { return NODE_V3(node_math_SIGN); }
vec3 node_vmath_MINIMUM(vec3 a, vec3 b, vec3 c, float s) { return min(a, b); }
vec3 node_vmath_MAXIMUM(vec3 a, vec3 b, vec3 c, float s) { return max(a, b); }
vec3 node_vmath_FLOOR(vec3 a, vec3 b, vec3 c, float s) { return floor(a); }
vec3 node_vmath_CEIL(vec3 a, vec3 b, vec3 c, float s) { return ceil(a); }
vec3 node_vmath_FRACTION(vec3 a, vec3 b, vec3 c, float s) { return a - floor(a); }
vec3 node_vmath_MODULO(vec3 a, vec3 b, vec3 c, float s) { return NODE_V3(node_math_MODULO); }
vec3 node_vmath_FLOORED_MODULO(vec3 a, vec3 b, vec3 c, float s) { return NODE_V3(node_math_FLOORED_MODULO); }
vec3 node_vmath_WRAP(vec3 a, vec3 b, vec3 c, float s) { return NODE_V3(node_math_WRAP); }
vec3 node_vmath_SNAP(vec3 a, vec3 b, vec3 c, float s) { return NODE_V3(node_math_SNAP); }
vec3 node_vmath_SINE(vec3 a, vec3 b, vec3 c, float s) { return sin(a); }
vec3 node_vmath_COSINE(vec3 a, vec3 b, vec3 c, float s) { return cos(a); }
vec3 node_vmath_TANGENT(vec3 a, vec3 b, vec3 c, float s) { return tan(a); }
#undef NODE_V3

float node_vvalue_DOT_PRODUCT(vec3 a, vec3 b, vec3 c, float s) { return dot(a, b); }
float node_vvalue_DISTANCE(vec3 a, vec3 b, vec3 c, float s) { return distance(a, b); }
float node_vvalue_LENGTH(vec3 a, vec3 b, vec3 c, float s) { return length(a); }

/* ---------------------------------------------------------------------------------------------
 * Colour
 * ------------------------------------------------------------------------------------------- */

vec3 node_rgb_to_hsv(vec3 rgb)
{
  float cmax = max(rgb.x, max(rgb.y, rgb.z));
  float cmin = min(rgb.x, min(rgb.y, rgb.z));
  float delta = cmax - cmin;
  float s = cmax != 0.0 ? delta / cmax : 0.0;
  float h = 0.0;
  if (s != 0.0) {
    vec3 c = (vec3(cmax) - rgb) / delta;
    if (rgb.x == cmax) {
      h = c.z - c.y;
    }
    else if (rgb.y == cmax) {
      h = 2.0 + c.x - c.z;
    }
    else {
      h = 4.0 + c.y - c.x;
    }
    h /= 6.0;
    if (h < 0.0) {
      h += 1.0;
    }
  }
  return vec3(h, s, cmax);
}

vec3 node_hsv_to_rgb(vec3 hsv)
{
  float h = hsv.x, s = hsv.y, v = hsv.z;
  if (s == 0.0) {
    return vec3(v);
  }
  if (h == 1.0) {
    h = 0.0;
  }
  h *= 6.0;
  float i = floor(h);
  float f = h - i;
  float p = v * (1.0 - s);
  float q = v * (1.0 - s * f);
  float t = v * (1.0 - s * (1.0 - f));
  if (i == 0.0) return vec3(v, t, p);
  if (i == 1.0) return vec3(q, v, p);
  if (i == 2.0) return vec3(p, v, t);
  if (i == 3.0) return vec3(p, q, v);
  if (i == 4.0) return vec3(t, p, v);
  return vec3(v, p, q);
}

vec3 node_rgb_to_hsl(vec3 rgb)
{
  float cmax = max(rgb.x, max(rgb.y, rgb.z));
  float cmin = min(rgb.x, min(rgb.y, rgb.z));
  float l = min(1.0, (cmax + cmin) * 0.5);
  if (cmax == cmin) {
    return vec3(0.0, 0.0, l);
  }
  float d = cmax - cmin;
  float s = l > 0.5 ? d / (2.0 - cmax - cmin) : d / (cmax + cmin);
  float h;
  if (cmax == rgb.x) {
    h = (rgb.y - rgb.z) / d + (rgb.y < rgb.z ? 6.0 : 0.0);
  }
  else if (cmax == rgb.y) {
    h = (rgb.z - rgb.x) / d + 2.0;
  }
  else {
    h = (rgb.x - rgb.y) / d + 4.0;
  }
  return vec3(h / 6.0, s, l);
}

vec3 node_hsl_to_rgb(vec3 hsl)
{
  float h = hsl.x, s = hsl.y, l = hsl.z;
  vec3 n = clamp(vec3(abs(h * 6.0 - 3.0) - 1.0, 2.0 - abs(h * 6.0 - 2.0), 2.0 - abs(h * 6.0 - 4.0)), 0.0, 1.0);
  float chroma = (1.0 - abs(2.0 * l - 1.0)) * s;
  return (n - 0.5) * chroma + l;
}

vec3 node_mix_MIX(float t, vec3 a, vec3 b) { return mix(a, b, t); }
vec3 node_mix_DARKEN(float t, vec3 a, vec3 b) { return mix(a, min(a, b), t); }
vec3 node_mix_LIGHTEN(float t, vec3 a, vec3 b) { return mix(a, max(a, b), t); }
vec3 node_mix_MULTIPLY(float t, vec3 a, vec3 b) { return mix(a, a * b, t); }
vec3 node_mix_SCREEN(float t, vec3 a, vec3 b) { return vec3(1.0) - (vec3(1.0 - t) + t * (vec3(1.0) - b)) * (vec3(1.0) - a); }
float node_overlay1(float t, float a, float b)
{
  return a < 0.5 ? a * ((1.0 - t) + 2.0 * t * b) : 1.0 - ((1.0 - t) + 2.0 * t * (1.0 - b)) * (1.0 - a);
}
vec3 node_mix_OVERLAY(float t, vec3 a, vec3 b)
{
  return vec3(node_overlay1(t, a.x, b.x), node_overlay1(t, a.y, b.y), node_overlay1(t, a.z, b.z));
}
vec3 node_mix_SUBTRACT(float t, vec3 a, vec3 b) { return a - t * b; }
vec3 node_mix_ADD(float t, vec3 a, vec3 b) { return a + t * b; }
float node_div1(float t, float a, float b) { return b != 0.0 ? (1.0 - t) * a + t * a / b : a; }
vec3 node_mix_DIVIDE(float t, vec3 a, vec3 b) { return vec3(node_div1(t, a.x, b.x), node_div1(t, a.y, b.y), node_div1(t, a.z, b.z)); }
vec3 node_mix_DIFFERENCE(float t, vec3 a, vec3 b) { return mix(a, abs(a - b), t); }
vec3 node_mix_EXCLUSION(float t, vec3 a, vec3 b) { return max(mix(a, a + b - 2.0 * a * b, t), vec3(0.0)); }
float node_dodge1(float t, float a, float b)
{
  if (a == 0.0) {
    return a;
  }
  float tmp = 1.0 - t * b;
  if (tmp <= 0.0) {
    return 1.0;
  }
  tmp = a / tmp;
  return tmp > 1.0 ? 1.0 : tmp;
}
vec3 node_mix_DODGE(float t, vec3 a, vec3 b) { return vec3(node_dodge1(t, a.x, b.x), node_dodge1(t, a.y, b.y), node_dodge1(t, a.z, b.z)); }
float node_burn1(float t, float a, float b)
{
  float tmp = (1.0 - t) + t * b;
  if (tmp <= 0.0) {
    return 0.0;
  }
  return clamp(1.0 - (1.0 - a) / tmp, 0.0, 1.0);
}
vec3 node_mix_BURN(float t, vec3 a, vec3 b) { return vec3(node_burn1(t, a.x, b.x), node_burn1(t, a.y, b.y), node_burn1(t, a.z, b.z)); }
vec3 node_mix_SOFT_LIGHT(float t, vec3 a, vec3 b)
{
  vec3 scr = vec3(1.0) - (vec3(1.0) - b) * (vec3(1.0) - a);
  return (1.0 - t) * a + t * ((vec3(1.0) - a) * b * a + a * scr);
}
vec3 node_mix_LINEAR_LIGHT(float t, vec3 a, vec3 b) { return a + t * (2.0 * b - vec3(1.0)); }
vec3 node_mix_HUE(float t, vec3 a, vec3 b)
{
  vec3 h2 = node_rgb_to_hsv(b);
  if (h2.y == 0.0) {
    return a;
  }
  vec3 h1 = node_rgb_to_hsv(a);
  return mix(a, node_hsv_to_rgb(vec3(h2.x, h1.y, h1.z)), t);
}
vec3 node_mix_COLOR(float t, vec3 a, vec3 b)
{
  vec3 h2 = node_rgb_to_hsv(b);
  if (h2.y == 0.0) {
    return a;
  }
  vec3 h1 = node_rgb_to_hsv(a);
  return mix(a, node_hsv_to_rgb(vec3(h2.x, h2.y, h1.z)), t);
}
vec3 node_mix_SATURATION(float t, vec3 a, vec3 b)
{
  vec3 h1 = node_rgb_to_hsv(a);
  if (h1.y == 0.0) {
    return a;
  }
  vec3 h2 = node_rgb_to_hsv(b);
  return node_hsv_to_rgb(vec3(h1.x, (1.0 - t) * h1.y + t * h2.y, h1.z));
}
vec3 node_mix_VALUE(float t, vec3 a, vec3 b)
{
  vec3 h1 = node_rgb_to_hsv(a);
  vec3 h2 = node_rgb_to_hsv(b);
  return node_hsv_to_rgb(vec3(h1.x, h1.y, (1.0 - t) * h1.z + t * h2.z));
}

float node_map_range(float v, float a, float b, float c, float d, float steps, int interp, bool clamp_result)
{
  float fac;
  if (interp <= 1) {
    fac = a != b ? (v - a) / (b - a) : 0.0;
    if (interp == 1) {
      fac = steps > 0.0 ? floor(fac * (steps + 1.0)) / steps : 0.0;
    }
  }
  else {
    float lo = min(a, b), hi = max(a, b);
    float x = hi != lo ? clamp((v - lo) / (hi - lo), 0.0, 1.0) : (v < lo ? 0.0 : 1.0);
    float s = interp == 2 ? x * x * (3.0 - 2.0 * x) : x * x * x * (x * (x * 6.0 - 15.0) + 10.0);
    fac = a > b ? 1.0 - s : s;
  }
  float r = c + fac * (d - c);
  if (clamp_result && interp <= 1) {
    r = c > d ? clamp(r, d, c) : clamp(r, c, d);
  }
  return r;
}

float node_clamp_range(float v, float a, float b)
{
  return a > b ? min(max(v, b), a) : min(max(v, a), b);
}

vec3 node_invert(float fac, vec3 c)
{
  return mix(c, vec3(1.0) - c, fac);
}

vec3 node_gamma(vec3 c, float g)
{
  return vec3(c.x > 0.0 ? pow(c.x, g) : c.x, c.y > 0.0 ? pow(c.y, g) : c.y, c.z > 0.0 ? pow(c.z, g) : c.z);
}

vec3 node_bright_contrast(vec3 c, float bright, float contrast)
{
  return max((1.0 + contrast) * c + (bright - contrast * 0.5), vec3(0.0));
}

vec3 node_hue_sat_val(float hue, float sat, float val, float fac, vec3 c)
{
  vec3 hsv = node_rgb_to_hsv(c);
  float h = hsv.x + hue + 0.5;
  hsv.x = h - floor(h);
  hsv.y = clamp(hsv.y * sat, 0.0, 1.0);
  hsv.z *= val;
  return max(fac * node_hsv_to_rgb(hsv) + (1.0 - fac) * c, vec3(0.0));
}

/* Cycles rgb_ramp_lookup over row `row` of the LUT texture (RAMP columns), f in [0, 1] unless
 * extrapolating. */
vec4 node_ramp_lookup(sampler2D lut, int row, float f, bool interpolate, bool extrapolate)
{
  int n = textureSize(lut, 0).x;
  if (extrapolate && (f < 0.0 || f > 1.0)) {
    vec4 e0 = texelFetch(lut, ivec2(f < 0.0 ? 0 : n - 1, row), 0);
    vec4 e1 = texelFetch(lut, ivec2(f < 0.0 ? 1 : n - 2, row), 0);
    float over = f < 0.0 ? -f : f - 1.0;
    return e0 + (e0 - e1) * (over * float(n - 1));
  }
  float x = clamp(f, 0.0, 1.0) * float(n - 1);
  int i = clamp(int(x), 0, n - 1);
  float t = x - float(i);
  vec4 a = texelFetch(lut, ivec2(i, row), 0);
  if (!interpolate) {
    return a;
  }
  vec4 b = texelFetch(lut, ivec2(min(i + 1, n - 1), row), 0);
  return mix(a, b, t);
}

/* ---------------------------------------------------------------------------------------------
 * Inputs that see the view (I: unit vector towards the viewer)
 * ------------------------------------------------------------------------------------------- */

float node_fresnel_dielectric_cos(float cosi, float eta)
{
  float c = abs(cosi);
  float g = eta * eta - 1.0 + c * c;
  if (g > 0.0) {
    g = sqrt(g);
    float a = (g - c) / (g + c);
    float b = (c * (g + c) - 1.0) / (c * (g - c) + 1.0);
    return 0.5 * a * a * (1.0 + b * b);
  }
  return 1.0;
}

float node_fresnel(float ior, float cos_view, bool backfacing)
{
  float eta = max(ior, 1e-5);
  return node_fresnel_dielectric_cos(cos_view, backfacing ? 1.0 / eta : eta);
}

vec2 node_layer_weight(float blend, float cos_view, bool backfacing)
{
  float eta = max(1.0 - blend, 1e-5);
  float fr = node_fresnel_dielectric_cos(cos_view, backfacing ? eta : 1.0 / eta);
  float f = abs(cos_view);
  if (blend != 0.5) {
    float b = clamp(blend, 0.0, 1.0 - 1e-5);
    b = b < 0.5 ? 2.0 * b : 0.5 / (1.0 - b);
    f = pow(f, b);
  }
  return vec2(fr, 1.0 - f);
}

vec3 node_dielectric_f0(float specular, float ior, vec3 tint)
{
  float r0 = (ior - 1.0) / (ior + 1.0);
  return clamp(r0 * r0 * specular * 2.0 * tint, 0.0, 1.0);
}

/* ---------------------------------------------------------------------------------------------
 * Image Texture: filtered by hand with texelFetch (interpolation 0 Closest, 1 Linear, 2 Cubic
 * B-spline; extension 0 REPEAT, 1 EXTEND, 2 CLIP, 3 MIRROR), as Cycles samples (no mipmaps).
 * ------------------------------------------------------------------------------------------- */

/* floored modulo (GLSL's % is undefined for negative operands) */
int node_imod(int i, int n)
{
  return i - n * int(floor(float(i) / float(n)));
}

int node_wrap_index(int i, int n, int ext)
{
  if (ext == 0) {
    return node_imod(i, n);
  }
  if (ext == 3) {
    int m = node_imod(i, 2 * n);
    return m < n ? m : 2 * n - 1 - m;
  }
  return clamp(i, 0, n - 1);
}

vec4 node_tap(sampler2D t, ivec2 size, int x, int y, int ext)
{
  if (ext == 2 && (x < 0 || y < 0 || x >= size.x || y >= size.y)) {
    return vec4(0.0);
  }
  return texelFetch(t, ivec2(node_wrap_index(x, size.x, ext), node_wrap_index(y, size.y, ext)), 0);
}

vec4 node_bspline(float t)
{
  float t2 = t * t, t3 = t2 * t;
  return vec4(1.0 - 3.0 * t + 3.0 * t2 - t3, 4.0 - 6.0 * t2 + 3.0 * t3, 1.0 + 3.0 * t + 3.0 * t2 - 3.0 * t3, t3) / 6.0;
}

vec4 node_image_sample(sampler2D t, vec2 uv, int interp, int ext)
{
  if (ext == 2 && (uv.x < 0.0 || uv.x > 1.0 || uv.y < 0.0 || uv.y > 1.0)) {
    return vec4(0.0);
  }
  ivec2 size = textureSize(t, 0);
  float x = uv.x * float(size.x) - 0.5;
  float y = uv.y * float(size.y) - 0.5;
  if (interp == 0) {
    return node_tap(t, size, int(floor(x + 0.5)), int(floor(y + 0.5)), ext);
  }
  float x0 = floor(x), y0 = floor(y);
  float fx = x - x0, fy = y - y0;
  int ix = int(x0), iy = int(y0);
  if (interp == 1) {
    return mix(mix(node_tap(t, size, ix, iy, ext), node_tap(t, size, ix + 1, iy, ext), fx),
               mix(node_tap(t, size, ix, iy + 1, ext), node_tap(t, size, ix + 1, iy + 1, ext), fx), fy);
  }
  vec4 wx = node_bspline(fx), wy = node_bspline(fy);
  vec4 out_c = vec4(0.0);
  for (int j = 0; j < 4; j++) {
    vec4 row = vec4(0.0);
    for (int i = 0; i < 4; i++) {
      row += node_tap(t, size, ix - 1 + i, iy - 1 + j, ext) * wx[i];
    }
    out_c += row * wy[j];
  }
  return out_c;
}

/* ---------------------------------------------------------------------------------------------
 * Normals
 * ------------------------------------------------------------------------------------------- */

/* Blender's Bump (EEVEE node_bump): dh = (dFdx, dFdy) of the height, dpdx/dpdy of the position. */
vec3 node_bump(float strength, float dist, vec2 dh, vec3 n, vec3 dpdx, vec3 dpdy, bool invert, bool front)
{
  n = normalize(n);
  dist *= (invert ? -1.0 : 1.0) * (front ? 1.0 : -1.0);
  vec3 rx = cross(dpdy, n);
  vec3 ry = cross(n, dpdx);
  float det = dot(dpdx, rx);
  vec3 surfgrad = dh.x * rx + dh.y * ry;
  float s = max(strength, 0.0);
  vec3 r = normalize(abs(det) * n - dist * sign(det) * surfgrad);
  return normalize(mix(n, r, s));
}

/* Tangent-space normal map as Cycles does it (svm_node_normal_map), in OBJECT space: tangent
 * (xyz, w the bitangent sign) and the unnormalised interpolated normal n, both object space;
 * returns the unnormalised mapped normal (object space: the caller transforms it as a normal). */
vec3 node_normal_map_tangent(vec4 tangent, vec3 n, vec3 color)
{
  vec3 m = color * 2.0 - 1.0;
  vec3 b = tangent.w * cross(n, tangent.xyz);
  return m.x * tangent.xyz + m.y * b + m.z * n;
}

/* ---------------------------------------------------------------------------------------------
 * Mapping (Cycles svm_mapping; type 0 POINT, 1 TEXTURE, 2 VECTOR, 3 NORMAL)
 * ------------------------------------------------------------------------------------------- */

/* Cycles' euler_to_transform (R = Rz Ry Rx): its rows as the columns of the returned matrix,
 * which is therefore transpose(R) (GLSL's mat3(a, b, c) takes columns) */
mat3 node_euler_rows(vec3 r)
{
  float cx = cos(r.x), cy = cos(r.y), cz = cos(r.z);
  float sx = sin(r.x), sy = sin(r.y), sz = sin(r.z);
  return mat3(vec3(cy * cz, sy * sx * cz - cx * sz, sy * cx * cz + sx * sz),
              vec3(cy * sz, sy * sx * sz + cx * cz, sy * cx * sz - sx * cz),
              vec3(-sy, cy * sx, cy * cx));
}

vec3 node_safe_div3(vec3 a, vec3 b)
{
  return vec3(node_safe_div(a.x, b.x), node_safe_div(a.y, b.y), node_safe_div(a.z, b.z));
}

vec3 node_mapping(vec3 v, vec3 loc, vec3 rot, vec3 scale, int type)
{
  mat3 rows = node_euler_rows(rot);      /* column k = row k of R */
  mat3 r = transpose(rows);               /* R */
  if (type == 0) {
    return r * (v * scale) + loc;
  }
  if (type == 1) {
    return node_safe_div3(rows * (v - loc), scale);
  }
  if (type == 2) {
    return r * (v * scale);
  }
  return node_safe_normalize(r * node_safe_div3(v, scale));
}

#endif /* NODES_LIB_GLSL */
