/* Local occlusion of the indirect light: analytic AO spheres and the SSAO estimator.
 * Numpy twin: core/ao.py (the same names; its header has the formulas and their sources: the
 * sphere's form factor after Quilez and Lagarde & de Rousiers 2014, the 8-ray marched SSAO that
 * estimates Cycles' AO within the AO distance, interleaved gradient noise [Jimenez 2014]).
 * ssao_estimate reads depth_tx and gb1_tx (the G-buffer's depth and normals: gbuffer_lib.glsl)
 * and frame_data (frame_lib.glsl). */
#ifndef AO_LIB_GLSL
#define AO_LIB_GLSL

#include "common_lib.glsl"

#define AO_SAMPLES 8
#define AO_STEPS 4
#define AO_GOLDEN 0.6180339887498949
#define AO_PI 3.14159265358979

/* cosine-weighted fraction of the hemisphere (p, n) the sphere (c, r) covers */
float sphere_occlusion(vec3 p, vec3 n, vec3 c, float r)
{
  vec3 di = c - p;
  float d = length(di);
  float inside = clamp(d / max(r, 1e-30), 0.0, 1.0);
  float dd = max(d, r);
  float nl = clamp(dot(n, di) / max(d, 1e-30), -1.0, 1.0);
  float h = dd / r;
  float h2 = h * h;
  float k2 = 1.0 - h2 * nl * nl;
  float res = max(nl, 0.0) / h2;
  if (k2 > 0.0) {
    float hm = max(h2 - 1.0, 1e-12);
    float s2 = max(1.0 - nl * nl, 1e-12);
    res = (nl * acos(clamp(-nl * sqrt(hm / s2), -1.0, 1.0)) - sqrt(k2 * hm)) / h2 + atan(sqrt(k2 / hm));
    res /= AO_PI;
  }
  return clamp(res, 0.0, 1.0) * (d < r ? inside * inside : 1.0);
}

/* the linear fade over the last quarter of a sphere's reach */
float ao_window(float d, float reach)
{
  return clamp((reach - d) / max(0.25 * reach, 1e-30), 0.0, 1.0);
}

float ign(vec2 v)
{
  return fract(52.9829189 * fract(0.06711056 * v.x + 0.00583715 * v.y));
}

/* (azimuth rotation, radius offset, step offset) of a pixel and frame */
vec3 ssao_noise(vec2 px, float frame)
{
  float a = ign(px);
  float b = ign(vec2(px.y + 11.0, px.x + 7.0));
  float c = ign(px + vec2(37.0, 19.0));
  return fract(vec3(a + frame * AO_GOLDEN, b + frame * 0.7548776662466927, c + frame * 0.5698402909980532));
}

vec3 ray_dir(int k, float a, float b, vec3 n)
{
  float u = (float(k) + b) / float(AO_SAMPLES);
  float phi = 2.0 * AO_PI * fract(a + float(k) * AO_GOLDEN);
  vec3 t, bt;
  tangent_frame(n, t, bt);
  float r = sqrt(u);
  return t * (r * cos(phi)) + bt * (r * sin(phi)) + n * sqrt(1.0 - u);
}

#ifdef FRAME_LIB_GLSL     /* the estimator needs the camera (frame_lib.glsl) and depth_tx */
/* AO at view point p (unit view normal n) of the full-resolution texel px: 8 rays marched in
 * AO_STEPS steps up to `dist` against the depth buffer (`proj`: the jittered projection); a step
 * is a hit where the surface at its pixel hides it and it lies behind that surface's plane */
float ssao_estimate(vec3 p, vec3 n, ivec2 px, ivec2 size, mat4 proj, float dist, float frame)
{
  bool ortho = frame_data.flags.z != 0;
  float ps = 2.0 * (ortho ? 1.0 : abs(p.z)) / (proj[1][1] * float(size.y));
  float plane_eps = 0.5 * ps;
  vec3 origin = p + n * ps;
  vec3 nz = ssao_noise(vec2(px), frame);
  float hits = 0.0;
  for (int k = 0; k < AO_SAMPLES; k++) {
    vec3 dir = ray_dir(k, nz.x, nz.y, n);
    float ck = fract(nz.z + float(k) * (1.0 - AO_GOLDEN));
    for (int j = 0; j < AO_STEPS; j++) {
      float t = dist * (float(j) + ck) / (float(AO_STEPS - 1) + ck);   /* the last step at dist */
      vec3 q = origin + dir * t;
      vec4 clip = proj * vec4(q, 1.0);
      if (clip.w <= 0.0) {
        break;
      }
      vec2 uvq = clip.xy / clip.w * 0.5 + 0.5;
      if (any(lessThan(uvq, vec2(0.0))) || any(greaterThanEqual(uvq, vec2(1.0)))) {
        break;
      }
      ivec2 s = clamp(ivec2(floor(uvq * vec2(size))), ivec2(0), size - 1);
      float ds = texelFetch(depth_tx, s, 0).r;
      if (ds >= 1.0) {
        continue;
      }
      vec2 suv = (vec2(s) + 0.5) / vec2(size);
      /* the surface's view z alone first (rows 2 and 3 of inv_proj): frame_view_point's z */
      vec4 sh = vec4(suv * 2.0 - 1.0, ds * 2.0 - 1.0, 1.0);
      mat4 ip = frame_data.inv_proj;
      float sz = dot(vec4(ip[0][2], ip[1][2], ip[2][2], ip[3][2]), sh) /
                 dot(vec4(ip[0][3], ip[1][3], ip[2][3], ip[3][3]), sh);
      float dz = sz - q.z;
      if (dz > 0.0 && dz < dist) {           /* hidden: is it behind the surface's plane? */
        vec3 sp = frame_view_point(suv, ds);
        vec3 sn = mat3(frame_data.view) * gbuf_decode_normal(texelFetch(gb1_tx, s, 0).xy);
        if (dot(q - sp, sn) < -plane_eps) {
          hits += 1.0;
          break;
        }
      }
    }
  }
  return 1.0 - hits / float(AO_SAMPLES);
}
#endif

#endif /* AO_LIB_GLSL */
