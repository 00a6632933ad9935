/* The G-buffer layout (talk: "G-buffer layout for basic BRDF material"), three RGBA16F targets
 * plus a 32-bit float depth buffer; numpy twin of the encodings: core/gbuffer.py.
 *   gb0 = base_color.rgb,                  metallic
 *   gb1 = octahedral normal (world) .xy,   roughness,          dielectric F0 (grey)
 *   gb2 = emission.rgb (W/m^2/sr),         material flags (GBUF_FLAG_*; 0 = no surface: sky)
 * Flags identify the BRDF and the processes a pixel takes part in, as in the talk. */
#ifndef GBUFFER_LIB_GLSL
#define GBUFFER_LIB_GLSL

#define GBUF_FLAG_LIT 1.0
#define GBUF_FLAG_LIT_MULTISCATTER 2.0   /* lit, Multiscatter GGX (brdf_ms_compensation) */

vec2 gbuf_oct_wrap(vec2 v)
{
  return (1.0 - abs(v.yx)) * vec2(v.x >= 0.0 ? 1.0 : -1.0, v.y >= 0.0 ? 1.0 : -1.0);
}

/* Unit vector -> [-1, 1]^2 (octahedral map, Cigolle et al. 2014). */
vec2 gbuf_encode_normal(vec3 n)
{
  n /= (abs(n.x) + abs(n.y) + abs(n.z));
  return n.z >= 0.0 ? n.xy : gbuf_oct_wrap(n.xy);
}

vec3 gbuf_decode_normal(vec2 e)
{
  vec3 n = vec3(e.xy, 1.0 - abs(e.x) - abs(e.y));
  float t = max(-n.z, 0.0);
  n.x += n.x >= 0.0 ? -t : t;
  n.y += n.y >= 0.0 ? -t : t;
  return normalize(n);
}

#endif /* GBUFFER_LIB_GLSL */
