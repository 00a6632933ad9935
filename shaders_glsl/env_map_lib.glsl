/* The sky environment atlas (core/env_map.py, its numpy twin): GGX-prefiltered octahedral levels
 * side by side in one 2D texture, for the split-sum specular. env_radiance: bilinear within a
 * level (clamped to its rectangle), linear between the two levels around the roughness. */
#ifndef ENV_MAP_LIB_GLSL
#define ENV_MAP_LIB_GLSL

#include "gbuffer_lib.glsl"

#define ENV_LEVELS 6
const int ENV_SIZES[ENV_LEVELS] = int[](128, 64, 32, 32, 16, 16);
const ivec2 ENV_RECTS[ENV_LEVELS] = ivec2[](ivec2(0, 0), ivec2(128, 0), ivec2(128, 64), ivec2(160, 64),
                                            ivec2(128, 96), ivec2(144, 96));
const float ENV_ROUGHNESS[ENV_LEVELS] = float[](0.0, 0.2, 0.4, 0.6, 0.8, 1.0);

/* level k of an atlas laid out as ENV_RECTS from texel `origin` (the reflection probes stack
 * several such atlases in one texture: reflection_probe_lib.glsl), all four channels */
vec4 env_level_at(sampler2D atlas, int k, vec3 dir, ivec2 origin)
{
  float s = float(ENV_SIZES[k]);
  vec2 p = clamp((gbuf_encode_normal(dir) * 0.5 + 0.5) * s - 0.5, vec2(0.0), vec2(s - 1.0));
  ivec2 i0 = min(ivec2(floor(p)), ivec2(ENV_SIZES[k] - 2));
  vec2 f = p - vec2(i0);
  ivec2 o = origin + ENV_RECTS[k] + i0;
  vec4 c00 = texelFetch(atlas, o, 0);
  vec4 c10 = texelFetch(atlas, o + ivec2(1, 0), 0);
  vec4 c01 = texelFetch(atlas, o + ivec2(0, 1), 0);
  vec4 c11 = texelFetch(atlas, o + ivec2(1, 1), 0);
  return mix(mix(c00, c10, f.x), mix(c01, c11, f.x), f.y);
}

vec4 env_lookup_at(sampler2D atlas, vec3 dir, float roughness, ivec2 origin)
{
  float f = clamp(roughness, 0.0, 1.0) * float(ENV_LEVELS - 1);
  int k0 = min(int(floor(f)), ENV_LEVELS - 2);
  float t = f - float(k0);
  return mix(env_level_at(atlas, k0, dir, origin), env_level_at(atlas, k0 + 1, dir, origin), t);
}

vec3 env_radiance(sampler2D atlas, vec3 dir, float roughness)
{
  return env_lookup_at(atlas, dir, roughness, ivec2(0)).rgb;
}

#endif /* ENV_MAP_LIB_GLSL */
