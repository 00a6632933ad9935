/* The talk's clouds on the GPU: the twin of core/clouds.py (noise sampling, the 7-octave density
 * layer, the ray march in 'etm' mode with the phase factored out, E2 ambient, Wrenninge octaves),
 * of core/cloud_etm.py (ETM reconstruction and lookup) and of core/cloud_dome.py (the dome's
 * hemispherical octahedral map). Formulas: the numpy modules' docstrings; conventions:
 * docs/clouds.md "For the GLSL twin".
 * Resources (addon/engine/cloud_dome.py CLOUDS): the uniform block `cloud_data` (CloudData,
 * engine_blocks_lib.glsl), samplers `cloud_noise` (FLOAT_3D, 32^3 RGBA32F, tex[z, y, x]),
 * `etm_coeffs0`/`etm_range0` (sun) and `etm_coeffs1`/`etm_range1` (moon): RGBA32F a0..a3 and
 * RG32F start/end, S x S, row j = y, column i = x on the layer's top plane.
 * Defines (from core, so the twins share one value): CLOUD_NOISE_N, CLOUD_EDGE, CLOUD_BOTTOM_ROUND,
 * CLOUD_TOP_DOME, CLOUD_RADIAL_FADE, CLOUD_MAX_LIGHTS (2), CLOUD_MAX_MS_OCTAVES. */
#ifndef CLOUDS_LIB_GLSL
#define CLOUDS_LIB_GLSL

#include "common_lib.glsl"
#include "cloud_dome_lib.glsl"

/* ---- noise: sample_noise (common_lib's noise3d_trilinear: manual trilinear, REPEAT) ---- */
vec4 cloud_noise_sample(vec3 uvw)
{
  return noise3d_trilinear(cloud_noise, CLOUD_NOISE_N, uvw);
}

float cloud_smoothstep(float e0, float e1, float x)
{
  float t = clamp((x - e0) / (e1 - e0), 0.0, 1.0);
  return t * t * (3.0 - 2.0 * t);
}

/* n(p): the octaves' weighted mean (core.clouds.noise_sum) */
float cloud_noise_sum(vec3 p)
{
  float total = 0.0;
  for (int i = 0; i < 7; i++) {
    vec4 o = cloud_data.octave[i];
    vec4 n = cloud_noise_sample(p * o.w + o.xyz);
    total += cloud_data.octave_amp[i / 4][i % 4] * n[cloud_data.octave_channel[i / 4][i % 4]];
  }
  return total / cloud_data.shape.y;
}

float cloud_height_profile(float t)
{
  return cloud_smoothstep(0.0, CLOUD_BOTTOM_ROUND, t) * (1.0 - cloud_smoothstep(CLOUD_TOP_DOME, 1.0, t));
}

/* extinction per metre at p (core.clouds.cloud_density) */
float cloud_density(vec3 p)
{
  if (cloud_data.shape.w != 0.0) {
    return 0.0;
  }
  float base = cloud_data.layer.x, top = cloud_data.layer.y, radius = cloud_data.layer.z;
  float t = (p.z - base) / (top - base);
  float r = length(p.xy);
  if (!(t > 0.0 && t < 1.0 && r < radius)) {
    return 0.0;
  }
  float n = cloud_noise_sum(p);
  float thr = (1.0 + CLOUD_EDGE) + (cloud_data.shape.x - (1.0 + CLOUD_EDGE)) * cloud_height_profile(t);
  float ramp = clamp((n - thr) / CLOUD_EDGE, 0.0, 1.0);
  float radial = 1.0 - cloud_smoothstep(CLOUD_RADIAL_FADE * radius, radius, r);
  return cloud_data.layer.w * ramp * radial;
}

/* ---- ETM (core.cloud_etm._texel_tau, etm_optical_depth) ---- */
float cloud_etm_texel_tau(vec4 a, vec2 se, float s)
{
  float len = se.y - se.x;
  if (len <= 0.0) {
    return 0.0;
  }
  float x = clamp((s - se.x) / len, 0.0, 1.0);
  float lin = 1.0 - x;
  float tau = a.x * x + a.y * (cos(M_PI * x) - lin) + a.z * (cos(2.0 * M_PI * x) - lin) +
              a.w * (cos(3.0 * M_PI * x) - lin);
  float tau_end = max(a.x - a.y + a.z - a.w, 0.0);
  return clamp(tau, 0.0, tau_end);
}

/* one map's optical depth at texel-space (fu, fv) = (u S - 0.5, v S - 0.5), depth s */
#define CLOUD_ETM_BILINEAR(coeffs, range, fu, fv, s, out_tau) \
  { \
    int n_ = textureSize(coeffs, 0).x; \
    float i0f_ = floor(fu), j0f_ = floor(fv); \
    float wu_ = fu - i0f_, wv_ = fv - j0f_; \
    int i0_ = int(i0f_), j0_ = int(j0f_); \
    out_tau = 0.0; \
    for (int dj_ = 0; dj_ < 2; dj_++) { \
      int j_ = clamp(j0_ + dj_, 0, n_ - 1); \
      float w_j_ = dj_ == 1 ? wv_ : 1.0 - wv_; \
      for (int di_ = 0; di_ < 2; di_++) { \
        int i_ = clamp(i0_ + di_, 0, n_ - 1); \
        float w_ = w_j_ * (di_ == 1 ? wu_ : 1.0 - wu_); \
        out_tau += w_ * cloud_etm_texel_tau(texelFetch(coeffs, ivec2(i_, j_), 0), \
                                            texelFetch(range, ivec2(i_, j_), 0).xy, s); \
      } \
    } \
  }

/* optical depth from light l (0 sun, 1 moon) to world point p */
float cloud_etm_tau(int l, vec3 p)
{
  vec4 p1 = vec4(p, 1.0);
  float tu = dot(cloud_data.etm_u[l], p1);
  float tv = dot(cloud_data.etm_v[l], p1);
  float s = dot(cloud_data.etm_s[l], p1);
  float tau;
  if (l == 0) {
    float n = float(textureSize(etm_coeffs0, 0).x);
    CLOUD_ETM_BILINEAR(etm_coeffs0, etm_range0, tu * n - 0.5, tv * n - 0.5, s, tau)
  }
  else {
    float n = float(textureSize(etm_coeffs1, 0).x);
    CLOUD_ETM_BILINEAR(etm_coeffs1, etm_range1, tu * n - 0.5, tv * n - 0.5, s, tau)
  }
  return tau;
}

/* ---- lighting ---- */
float cloud_phase_hg(float cos_t, float g)
{
  float d = 1.0 + g * g - 2.0 * g * cos_t;
  return (1.0 - g * g) / (4.0 * M_PI * d * sqrt(d));
}

float cloud_phase_lobes(float cos_t, float g_scale)
{
  vec4 ph = cloud_data.phase;
  float p = ph.y * cloud_phase_hg(cos_t, ph.x * g_scale);
  if (ph.w != 0.0) {
    p += ph.w * cloud_phase_hg(cos_t, ph.z * g_scale);
  }
  return p;
}

/* E2(x), x >= 0 (core.clouds.expint_e2: A&S 5.1.53 / 5.1.56) */
float cloud_expint_e2(float x)
{
  x = max(x, 0.0);
  if (x == 0.0) {
    return 1.0;
  }
  if (x <= 1.0) {
    float e1 = -log(x) - 0.57721566 +
               x * (0.99999193 + x * (-0.24991055 + x * (0.05519968 + x * (-0.00976004 + x * 0.00107857))));
    return exp(-x) - x * e1;
  }
  float num = x * (x * (x * (x + 8.5733287401) + 18.0590169730) + 8.6347608925) + 0.2677737343;
  float den = x * (x * (x * (x + 9.5733223454) + 25.6329561486) + 21.0996530827) + 3.9584969228;
  return exp(-x) * (1.0 - num / den);
}

/* (t_near, t_far) of the ray against the layer's box (core.clouds.ray_box) */
vec2 cloud_ray_box(vec3 o, vec3 d)
{
  float radius = cloud_data.layer.z;
  vec3 lo = vec3(-radius, -radius, cloud_data.layer.x);
  vec3 hi = vec3(radius, radius, cloud_data.layer.y);
  vec3 safe = vec3(d.x == 0.0 ? 1e-30 : d.x, d.y == 0.0 ? 1e-30 : d.y, d.z == 0.0 ? 1e-30 : d.z);
  vec3 inv = 1.0 / safe;
  vec3 t0 = (lo - o) * inv;
  vec3 t1 = (hi - o) * inv;
  vec3 tn = min(t0, t1), tf = max(t0, t1);
  return vec2(max(max(tn.x, tn.y), tn.z), min(min(tf.x, tf.y), tf.z));
}

/* core.clouds.march_clouds in 'etm' mode: the in-scatter (rgb) and transmittance (a) along the unit
 * ray o + t d, cloud_data.counts.y midpoint steps over its span in the layer's box */
vec4 cloud_march(vec3 o, vec3 d)
{
  int steps = max(cloud_data.counts.y, 1);
  int n_lights = clamp(cloud_data.counts.x, 0, CLOUD_MAX_LIGHTS);
  int octs = clamp(cloud_data.counts.z, 1, CLOUD_MAX_MS_OCTAVES);
  vec2 span = cloud_ray_box(o, d);
  float t0 = max(span.x, 0.0);
  float t1 = span.y;
  if (cloud_data.shape.w != 0.0 || !(t1 > t0)) {
    return vec4(0.0, 0.0, 0.0, 1.0);
  }
  float dt = (t1 - t0) / float(steps);
  float J[CLOUD_MAX_LIGHTS * CLOUD_MAX_MS_OCTAVES];
  for (int k = 0; k < CLOUD_MAX_LIGHTS * CLOUD_MAX_MS_OCTAVES; k++) {
    J[k] = 0.0;
  }
  vec3 amb = vec3(0.0);
  float trans = 1.0;
  float albedo = cloud_data.shape.z;
  vec3 sky = cloud_data.sky_above.rgb, ground = cloud_data.ground_below.rgb;
  for (int k = 0; k < steps; k++) {
    if (!(trans > 1e-5)) {
      break;
    }
    vec3 x = o + d * (t0 + (float(k) + 0.5) * dt);
    float sigma = cloud_density(x);
    if (!(sigma > 0.0)) {
      continue;
    }
    float seg = exp(-sigma * dt);
    float w = trans * (1.0 - seg) * albedo;
    for (int l = 0; l < n_lights; l++) {
      float tau = cloud_etm_tau(l, x);
      float a_i = 1.0, b_i = 1.0;
      for (int i = 0; i < octs; i++) {
        J[l * CLOUD_MAX_MS_OCTAVES + i] += w * a_i * exp(-b_i * tau);
        a_i *= cloud_data.ms.x;
        b_i *= cloud_data.ms.y;
      }
    }
    float h_top = max(cloud_data.layer.y - x.z, 0.0);
    float h_bottom = max(x.z - cloud_data.layer.x, 0.0);
    amb += w * 0.5 * (cloud_expint_e2(sigma * h_top) * sky + cloud_expint_e2(sigma * h_bottom) * ground);
    trans *= seg;
  }
  /* the factored-out phase, per light and octave (core.clouds.combine_terms) */
  vec3 result = amb;
  for (int l = 0; l < n_lights; l++) {
    float cos_t = dot(d, cloud_data.light_dir[l].xyz);
    float c_i = 1.0;
    for (int i = 0; i < octs; i++) {
      result += cloud_data.light_colour[l].rgb * (cloud_phase_lobes(cos_t, c_i) * J[l * CLOUD_MAX_MS_OCTAVES + i]);
      c_i *= cloud_data.ms.z;
    }
  }
  return vec4(result, trans);
}

#endif /* CLOUDS_LIB_GLSL */
