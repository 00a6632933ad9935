/* Screen-space reflections (the talk's "Specular Reflection": classic ray march, roughness-based
 * bilateral blur). Numpy twin: core/ssr.py (same names without the prefix, same conventions:
 * its docstring has the method). Window coordinates, origin bottom-left, window depth in [0, 1],
 * view space looking down -z. A shader including this declares the sampler `depth_tx` (DEPTH_2D). */
#ifndef SSR_LIB_GLSL
#define SSR_LIB_GLSL

#include "common_lib.glsl"

#define SSR_MIN_ROUGHNESS 0.02
#define SSR_EDGE 0.05
#define SSR_ROUGH_FADE_LO 0.45
#define SSR_ROUGH_FADE_HI 0.65
#define SSR_MAX_RADIUS_PX 6.0
#ifndef SSR_MAX_STEPS
#  define SSR_MAX_STEPS 48
#endif
#define SSR_REFINE 4

float ssr_alpha(float roughness)
{
  float r = clamp(roughness, SSR_MIN_ROUGHNESS, 1.0);
  return r * r;
}

/* Heitz 2018, listing 1: a GGX visible normal in the tangent frame */
vec3 ssr_sample_vndf(vec3 v, float alpha, float u1, float u2)
{
  vec3 vh = normalize(vec3(alpha * v.x, alpha * v.y, v.z));
  float lensq = vh.x * vh.x + vh.y * vh.y;
  vec3 t1 = lensq > 0.0 ? vec3(-vh.y, vh.x, 0.0) * inversesqrt(lensq) : vec3(1.0, 0.0, 0.0);
  vec3 t2 = cross(vh, t1);
  float r = sqrt(u1);
  float phi = 2.0 * M_PI * u2;
  float p1 = r * cos(phi);
  float p2 = r * sin(phi);
  float s = 0.5 * (1.0 + vh.z);
  p2 = (1.0 - s) * sqrt(max(1.0 - p1 * p1, 0.0)) + s * p2;
  vec3 nh = p1 * t1 + p2 * t2 + sqrt(max(1.0 - p1 * p1 - p2 * p2, 0.0)) * vh;
  return normalize(vec3(alpha * nh.x, alpha * nh.y, max(nh.z, 0.0)));
}

/* the reflected ray for normal n and direction to the viewer v (core.ssr.ray_direction) */
vec3 ssr_ray_direction(vec3 n, vec3 v, float roughness, float u1, float u2)
{
  vec3 mirror = 2.0 * dot(n, v) * n - v;
  vec3 t, b;
  tangent_frame(n, t, b);
  vec3 vl = vec3(dot(v, t), dot(v, b), max(dot(v, n), 1e-4));
  vec3 h = ssr_sample_vndf(vl, ssr_alpha(roughness), u1, u2);
  vec3 hw = h.x * t + h.y * b + h.z * n;
  vec3 r = 2.0 * dot(hw, v) * hw - v;
  bool ok = dot(r, n) > 1e-4 && dot(n, v) > 0.0;
  return normalize(ok ? r : mirror);
}

/* interleaved gradient noise of the pixel, rotated by the golden ratio each frame (core.ssr.noise) */
float ssr_noise(vec2 px, int frame, int salt)
{
  vec2 p = px + vec2(float(salt * 17), float(salt * 31));
  float ign = fract(52.9829189 * fract(0.06711056 * p.x + 0.00583715 * p.y));
  return fract(ign + 0.61803399 * float(frame % 1024));
}

float ssr_linear_distance(float depth_window, mat4 inv_proj)
{
  float z = 2.0 * depth_window - 1.0;
  return -(inv_proj[2][2] * z + inv_proj[3][2]) / (inv_proj[2][3] * z + inv_proj[3][3]);
}

/* The linear march of core.ssr.march for one ray (view space origin o, unit direction d).
 * Returns true on a hit; uv: the hit's (or the last sample's) uv, dist: metres along the ray. */
bool ssr_march(vec3 o, vec3 d, mat4 proj, mat4 inv_proj, float max_distance, float jitter, float thickness,
               out vec2 uv, out float dist)
{
  vec2 size = vec2(textureSize(depth_tx, 0));
  vec4 c0 = proj * vec4(o, 1.0);
  vec4 c1 = proj * vec4(o + d * max_distance, 1.0);
  float t_end = 1.0;
  float g0 = c0.z + c0.w, g1 = c1.z + c1.w;
  if (g1 < 0.0) {
    t_end = min(t_end, clamp(g0 / (g0 - g1), 0.0, 1.0));
  }
  g0 = c0.w - c0.z;
  g1 = c1.w - c1.z;
  if (g1 < 0.0) {
    t_end = min(t_end, clamp(g0 / (g0 - g1), 0.0, 1.0));
  }
  c1 = c0 + (c1 - c0) * t_end;
  vec3 s0 = c0.xyz / c0.w;
  vec3 s1 = c1.xyz / max(c1.w, 1e-9);
  vec3 w0 = vec3((s0.xy * 0.5 + 0.5) * size, s0.z * 0.5 + 0.5);
  vec3 w1 = vec3((s1.xy * 0.5 + 0.5) * size, s1.z * 0.5 + 0.5);
  vec3 delta = w1 - w0;
  float f_screen = 1.0;
  for (int k = 0; k < 2; k++) {
    float f = delta[k] > 0.0 ? (size[k] - w0[k]) / delta[k] : (delta[k] < 0.0 ? -w0[k] / delta[k] : 1.0);
    f_screen = min(f_screen, clamp(f, 0.0, 1.0));
  }
  delta *= f_screen;
  float length_px = max(abs(delta.x), abs(delta.y));
  float count = clamp(ceil(length_px), 1.0, float(SSR_MAX_STEPS));
  float surface = ssr_linear_distance(w0.z, inv_proj);
  ivec2 last = ivec2(size) - 1;
  bool hit = false;
  float f_hit = 1.0, f_prev = 0.0, f_last_miss = 0.0;
  float lin_prev = surface;
  for (int i = 0; i < SSR_MAX_STEPS; i++) {
    if (float(i) >= count) {
      break;
    }
    float f = (float(i) + jitter) / count;
    vec3 q = w0 + delta * f;
    float scene = texelFetch(depth_tx, clamp(ivec2(floor(q.xy)), ivec2(0), last), 0).r;
    bool back = q.z > scene && scene < 1.0;
    float lin_ray = ssr_linear_distance(q.z, inv_proj);
    float lin_scene = ssr_linear_distance(scene, inv_proj);
    float thick = abs(lin_ray - lin_prev) + thickness * max(surface, 0.0);
    if (back && lin_ray - lin_scene < thick && f * length_px >= 1.0) {
      hit = true;
      f_hit = f;
      break;
    }
    f_last_miss = f;
    lin_prev = lin_ray;
    f_prev = f;
  }
  float f_final = f_prev;
  if (hit) {
    float lo = f_last_miss, hi = f_hit;
    for (int k = 0; k < SSR_REFINE; k++) {
      float mid = 0.5 * (lo + hi);
      vec3 q = w0 + delta * mid;
      float scene = texelFetch(depth_tx, clamp(ivec2(floor(q.xy)), ivec2(0), last), 0).r;
      if (q.z > scene && scene < 1.0) {
        hi = mid;
      }
      else {
        lo = mid;
      }
    }
    f_final = hi;
  }
  vec3 q = w0 + delta * f_final;
  uv = q.xy / size;
  /* screen-space fraction -> fraction of the clipped view segment (1 / w is affine on screen) */
  float fs = f_final * f_screen;
  float k0 = 1.0 / c0.w, k1 = 1.0 / max(c1.w, 1e-9);
  dist = fs * k1 / ((1.0 - fs) * k0 + fs * k1) * t_end * max_distance;
  return hit;
}

float ssr_edge_fade(vec2 uv)
{
  vec2 e2 = min(uv, 1.0 - uv);
  return smoothstep(0.0, SSR_EDGE, min(e2.x, e2.y));
}

float ssr_roughness_fade(float roughness)
{
  return 1.0 - smoothstep(SSR_ROUGH_FADE_LO, SSR_ROUGH_FADE_HI, roughness);
}

/* the resolve filter's radius in pixels (core.ssr.footprint_px) */
float ssr_footprint_px(float roughness, float hit_distance, float view_distance, float px_per_m, bool ortho)
{
  float world = ssr_alpha(roughness) * hit_distance;
  float px = world * px_per_m / (ortho ? 1.0 : max(view_distance, 1e-4));
  return clamp(px, 0.0, SSR_MAX_RADIUS_PX);
}

#endif /* SSR_LIB_GLSL */
