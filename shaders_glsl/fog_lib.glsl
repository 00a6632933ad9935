/* Volumetric fog: the froxel grid's slice mapping, exponential height fog, the Henyey-Greenstein
 * phase and the energy-conserving front-to-back step. Twin of core/fog.py (FroxelGrid.depth_of_slice
 * / slice_of_depth, height_fog_extinction, phase_hg, integrate, apply);
 * tests/gpu/test_fog_glsl.py compares them. The engine's froxel passes (issue 15) build on it. */
#ifndef FOG_LIB_GLSL
#define FOG_LIB_GLSL

#include "common_lib.glsl"

#define FOG_PI 3.14159265358979
#define FOG_MIN_EXTINCTION 1e-7
/* the pass defines these from core.fog (NOISE_CHANNEL, NOISE_CONTRAST) and core.cloud_noise */
#ifndef FOG_NOISE_CHANNEL
#  define FOG_NOISE_CHANNEL 2
#endif
#ifndef FOG_NOISE_CONTRAST
#  define FOG_NOISE_CONTRAST 3.0
#endif
#ifndef FOG_VOLUME_SHADOW_STEPS
#  define FOG_VOLUME_SHADOW_STEPS 8
#endif
#ifndef FOG_NOISE_N
#  define FOG_NOISE_N 32
#endif

/* core.fog.FroxelGrid._blend: linear and exponential slice depths mixed by `dist` */
float fog_blend(float t, float near, float far, float dist)
{
  return mix(near + (far - near) * t, near * pow(far / near, t), dist);
}

/* core.fog.FroxelGrid.depth_of_slice: boundary k at s = k, linear from the eye in the first slice */
float fog_depth_of_slice(float s, float near, float far, float dist, float slices)
{
  s = clamp(s, 0.0, slices);
  float first = fog_blend(1.0 / slices, near, far, dist);
  return s < 1.0 ? s * first : fog_blend(s / slices, near, far, dist);
}

/* core.fog.FroxelGrid.slice_of_depth: the inverse (Newton steps for a mixed distribution) */
float fog_slice_of_depth(float depth, float near, float far, float dist, float slices)
{
  depth = clamp(depth, 0.0, far);
  float first = fog_blend(1.0 / slices, near, far, dist);
  if (depth < first) {
    return depth / first;
  }
  float t_lin = (depth - near) / (far - near);
  float span = log(far / near);
  float t_exp = log(depth / near) / span;
  float t = mix(t_lin, t_exp, dist);
  if (dist > 0.0 && dist < 1.0) {
    for (int i = 0; i < 30; i++) {
      float f = fog_blend(t, near, far, dist) - depth;
      float df = (1.0 - dist) * (far - near) + dist * near * span * pow(far / near, t);
      t = clamp(t - f / df, 0.0, 1.0);
    }
  }
  return t * slices;
}

/* core.fog.height_fog_extinction (inputs already sanitised by the caller) */
float fog_height_extinction(float z, float density, float falloff, float base_height)
{
  return density * exp(-falloff * max(z - base_height, 0.0));
}

/* core.fog.height_fog_optical_depth: the fog's optical depth along p0 -> p1, exact */
float fog_height_optical_depth(vec3 p0, vec3 p1, float density, float falloff, float base_height)
{
  float a = p0.z - base_height;
  float b = p1.z - base_height;
  float lo = min(a, b);
  float hi = max(a, b);
  float below = min(hi, 0.0) - min(lo, 0.0);
  float u = max(lo, 0.0);
  float v = max(hi, 0.0);
  float x = falloff * (v - u);
  float g = x < 1e-4 ? 1.0 - 0.5 * x : (1.0 - exp(-x)) / x;
  float span = below + (v - u);
  float mean = span < 1e-6 ? exp(-falloff * u) : (below + exp(-falloff * u) * (v - u) * g) / span;
  return density * mean * length(p1 - p0);
}

/* core.fog.noise_factor: the fog's noise at world point p, `tex` the clouds' n^3 noise texture,
 * u_noise = core.fog.FogParams.noise_uniform() (amount, 1 / size, u, v offset of the wind); channel
 * and contrast: the defines FOG_NOISE_CHANNEL, FOG_NOISE_CONTRAST from core.fog */
float fog_noise_factor(sampler3D tex, int n, vec3 p, vec4 u_noise)
{
  if (u_noise.x <= 0.0) {
    return 1.0;
  }
  vec3 uvw = p * u_noise.y + vec3(u_noise.z, u_noise.w, 0.0);
  float v = noise3d_trilinear(tex, n, uvw)[FOG_NOISE_CHANNEL];
  return max(1.0 + u_noise.x * FOG_NOISE_CONTRAST * (v - 0.5), 0.0);
}

/* core.fog.volume_media: the fog boxes at world point p, summed (sigma_t, sigma_s rgb, and the
 * anisotropy weighted by each box's mean sigma_s); `vols` the (5 x count) texture of
 * core.fog.pack_volumes (texel (row, box)) */
void fog_volume_media(sampler2D vols, int count, vec3 p, out float sigma_t, out vec3 sigma_s, out float g)
{
  sigma_t = 0.0;
  sigma_s = vec3(0.0);
  float w = 0.0;
  float wg = 0.0;
  for (int i = 0; i < count; i++) {
    vec4 r0 = texelFetch(vols, ivec2(0, i), 0);
    vec4 r1 = texelFetch(vols, ivec2(1, i), 0);
    vec4 r2 = texelFetch(vols, ivec2(2, i), 0);
    vec3 q = abs(vec3(dot(r0.xyz, p) + r0.w, dot(r1.xyz, p) + r1.w, dot(r2.xyz, p) + r2.w));
    float k = max(q.x, max(q.y, q.z));
    if (k >= 1.0) {
      continue;
    }
    vec4 cd = texelFetch(vols, ivec2(3, i), 0);
    vec4 fg = texelFetch(vols, ivec2(4, i), 0);
    float s = cd.w * clamp((1.0 - k) / max(fg.x, 1e-6), 0.0, 1.0);
    sigma_t += s;
    sigma_s += s * cd.rgb;
    float wi = s * (cd.r + cd.g + cd.b) / 3.0;
    w += wi;
    wg += wi * fg.y;
  }
  g = w > 0.0 ? wg / w : 0.0;
}

/* core.fog.volume_optical_depth: the boxes' optical depth along o + t dir, t in [0, len] (dir a
 * unit world vector, len may be huge): the exact chord, the faded density by the midpoint rule */
float fog_volume_optical_depth(sampler2D vols, int count, vec3 o, vec3 dir, float len)
{
  float tau = 0.0;
  for (int i = 0; i < count; i++) {
    vec4 r0 = texelFetch(vols, ivec2(0, i), 0);
    vec4 r1 = texelFetch(vols, ivec2(1, i), 0);
    vec4 r2 = texelFetch(vols, ivec2(2, i), 0);
    vec3 lo = vec3(dot(r0.xyz, o) + r0.w, dot(r1.xyz, o) + r1.w, dot(r2.xyz, o) + r2.w);
    vec3 ld = vec3(dot(r0.xyz, dir), dot(r1.xyz, dir), dot(r2.xyz, dir));
    ld = mix(ld, vec3(1e-30), lessThan(abs(ld), vec3(1e-30)));
    vec3 inv = 1.0 / ld;
    vec3 t0 = (-1.0 - lo) * inv;
    vec3 t1 = (1.0 - lo) * inv;
    vec3 tn = min(t0, t1);
    vec3 tf = max(t0, t1);
    float enter = max(max(tn.x, max(tn.y, tn.z)), 0.0);
    float leave = min(min(tf.x, min(tf.y, tf.z)), len);
    float chord = leave - enter;
    if (chord <= 0.0) {
      continue;
    }
    float fade = max(texelFetch(vols, ivec2(4, i), 0).x, 1e-6);
    float f = 0.0;
    for (int k = 0; k < FOG_VOLUME_SHADOW_STEPS; k++) {
      vec3 q = abs(lo + (enter + chord * (float(k) + 0.5) / float(FOG_VOLUME_SHADOW_STEPS)) * ld);
      f += clamp((1.0 - max(q.x, max(q.y, q.z))) / fade, 0.0, 1.0);
    }
    tau += chord * f / float(FOG_VOLUME_SHADOW_STEPS) * texelFetch(vols, ivec2(3, i), 0).w;
  }
  return tau;
}

/* core.fog.phase_hg */
float fog_phase_hg(float cos_theta, float g)
{
  g = clamp(g, -0.99, 0.99);
  return (1.0 - g * g) / (4.0 * FOG_PI * pow(1.0 + g * g - 2.0 * g * cos_theta, 1.5));
}

/* One slice of core.fog.integrate: extinction sigma_t and in-scatter ls (per metre) over `len`
 * metres, added behind what the column has accumulated (scatter, trans). */
void fog_step(float sigma_t, vec3 ls, float len, inout vec3 scatter, inout float trans)
{
  sigma_t = max(sigma_t, 0.0);
  float tau = sigma_t * len;
  float own = sigma_t < FOG_MIN_EXTINCTION ? len * (1.0 - 0.5 * tau) : (1.0 - exp(-tau)) / sigma_t;
  scatter += trans * own * ls;
  trans *= exp(-tau);
}

/* core.fog.apply for one column value: a surface's colour behind the fog */
vec3 fog_apply(vec3 colour, vec3 scatter, float trans)
{
  return colour * trans + scatter;
}

#endif /* FOG_LIB_GLSL */
