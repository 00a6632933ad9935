/* The talk's basic BRDF: GGX (Trowbridge-Reitz) D, Schlick-Smith G, Schlick F, Lambert diffuse,
 * roughness/metallic control with the Principled BSDF's parameters.
 * Numpy twin: core/brdf.py (same formulas, same clamps; tests/gpu/test_engine_glsl.py compares). */
#ifndef BRDF_LIB_GLSL
#define BRDF_LIB_GLSL

#include "common_lib.glsl"

#define BRDF_MIN_ROUGHNESS 0.02

struct BrdfMaterial {
  vec3 base_color;
  float metallic;
  float roughness;
  vec3 f0_dielectric; /* the dielectric layer's F0: core.brdf.dielectric_f0 */
  float transmission;
  float multiscatter; /* 1: Blender's Multiscatter GGX (the energy the single-scatter lobe loses comes back) */
};

float brdf_alpha(float roughness)
{
  float r = clamp(roughness, BRDF_MIN_ROUGHNESS, 1.0);
  return r * r;
}

float brdf_d_ggx(float n_h, float alpha)
{
  float a2 = alpha * alpha;
  n_h = saturate(n_h);
  float t = n_h * n_h * (a2 - 1.0) + 1.0;
  return a2 / (M_PI * t * t);
}

float brdf_g1_schlick(float n_x, float alpha)
{
  float k = alpha * 0.5;
  n_x = max(n_x, 1e-6);
  return n_x / (n_x * (1.0 - k) + k);
}

/* core.brdf.f90: Schlick's grazing reflectance, 1 for every real dielectric and metal, 0 for F0 = 0 */
float brdf_f90(vec3 f0)
{
  return saturate(50.0 * (f0.r + f0.g + f0.b) / 3.0);
}

vec3 brdf_fresnel_schlick(vec3 f0, float v_h)
{
  float w = pow(1.0 - saturate(v_h), 5.0);
  return f0 + (brdf_f90(f0) - f0) * w;
}

/* The split-sum terms (A, B) of this BRDF's specular lobe (directional albedo F0 A + F90 B), from
 * `dfg_lut`: core/brdf.py dfg_table, texel (i, j) at n.v = i / (size - 1), roughness = j / (size - 1),
 * bilinear between texels exactly as core.brdf.env_brdf. A shader including this library declares
 * the sampler dfg_lut (FLOAT_2D). */
vec2 brdf_env(float roughness, float n_v)
{
  int size = textureSize(dfg_lut, 0).x;
  float x = saturate(n_v) * float(size - 1);
  float y = saturate(roughness) * float(size - 1);
  int x0 = min(int(floor(x)), size - 2);
  int y0 = min(int(floor(y)), size - 2);
  float fx = x - float(x0);
  float fy = y - float(y0);
  vec2 top = mix(texelFetch(dfg_lut, ivec2(x0, y0), 0).rg, texelFetch(dfg_lut, ivec2(x0 + 1, y0), 0).rg, fx);
  vec2 bottom = mix(texelFetch(dfg_lut, ivec2(x0, y0 + 1), 0).rg, texelFetch(dfg_lut, ivec2(x0 + 1, y0 + 1), 0).rg, fx);
  return mix(top, bottom, fy);
}

/* The dielectric specular layer's directional albedo: what the diffuse under it loses. */
vec3 brdf_layer_albedo(vec3 f0_dielectric, float roughness, float n_v)
{
  vec2 ab = brdf_env(roughness, n_v);
  return f0_dielectric * ab.x + brdf_f90(f0_dielectric) * ab.y;
}

/* The multiple-scattering energy compensation of the specular lobe (Fdez-Aguera 2019, as Filament
 * does it): the single-scatter lobe's directional albedo at F0 = 1 is E = A + B; the lobe times
 * 1 + F0 (1 / E - 1) returns what the microfacets' inter-reflections keep, which Blender's
 * Multiscatter GGX (the Principled BSDF's default) computes by a random walk. 1 when off. */
vec3 brdf_ms_compensation(vec3 f0, float roughness, float n_v, float multiscatter)
{
  if (multiscatter < 0.5) {
    return vec3(1.0);
  }
  vec2 ab = brdf_env(roughness, n_v);
  return 1.0 + f0 * (1.0 / max(ab.x + ab.y, 1e-3) - 1.0);
}

/* f(l, v) for unit n, v, l (1/sr, RGB); zero where n.l <= 0 or n.v <= 0. */
vec3 brdf_eval(vec3 n, vec3 v, vec3 l, BrdfMaterial m)
{
  float n_l = dot(n, l);
  float n_v = dot(n, v);
  if (n_l <= 0.0 || n_v <= 0.0) {
    return vec3(0.0);
  }
  vec3 h = normalize(v + l);
  float alpha = brdf_alpha(m.roughness);
  vec3 f0_d = m.f0_dielectric;
  vec3 f0 = mix(f0_d, m.base_color, m.metallic);
  vec3 F = brdf_fresnel_schlick(f0, dot(v, h));
  float DG = brdf_d_ggx(dot(n, h), alpha) * brdf_g1_schlick(n_l, alpha) * brdf_g1_schlick(n_v, alpha);
  vec3 spec = F * (DG / (4.0 * max(n_l, 1e-6) * max(n_v, 1e-6))) * brdf_ms_compensation(f0, m.roughness, n_v, m.multiscatter);
  vec3 coat = brdf_layer_albedo(f0_d, m.roughness, n_v) * brdf_ms_compensation(f0_d, m.roughness, n_v, m.multiscatter);
  vec3 diffuse = m.base_color * (M_1_PI * (1.0 - m.metallic) * (1.0 - m.transmission)) * (1.0 - coat);
  return diffuse + spec;
}

/* Outgoing radiance from one light of irradiance `e` at normal incidence. */
vec3 brdf_shade(vec3 n, vec3 v, vec3 l, vec3 e, BrdfMaterial m)
{
  return brdf_eval(n, v, l, m) * e * max(dot(n, l), 0.0);
}

#endif /* BRDF_LIB_GLSL */
