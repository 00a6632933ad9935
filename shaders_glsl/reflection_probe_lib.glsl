/* The time-of-day reflection probes at a surface point (the talk's "Specular Reflection"): each
 * probe's three components relit with the current sky, A D_r + B + K_r M, looked up along the
 * box-projected reflection (Lagarde & Zanuttini 2012) at the surface's roughness, blended in
 * priority order by the box fade, over the fallback (the sky, occluded by the probe grids).
 * Twin of core/reflection_probe.py (engine_probe_radiance, engine_reflection,
 * box_projected_direction, influence_weight, decode). Resources (the LIGHTING group):
 *   refl_atlas  one RGBA32F texture (core.reflection_probe.engine_texture): texel row 0 the header
 *               (pack_engine_buffer: texel k its row k: (count), (D_r), then per probe (box min,
 *               fade), (box max, first atlas row), (capture centre)), then the probes' prefiltered
 *               atlases (engine_atlas: 256 rows each; rows 0-127 key RGB + R', rows 128-255 the
 *               mask M in R, each half laid out as env_map_lib's levels). A texture, not a storage
 *               buffer: the lit shaders use the 8 storage blocks OpenGL guarantees. */
#ifndef REFLECTION_PROBE_LIB_GLSL
#define REFLECTION_PROBE_LIB_GLSL

#include "env_map_lib.glsl"

#define REFL_HEADER_VEC4 2
#define REFL_PROBE_VEC4 3
#define REFL_MASK_ROW 128
#define MAX_ENGINE_PROBES 16

vec4 refl_row(int k)
{
  return texelFetch(refl_atlas, ivec2(k, 0), 0);
}

int refl_probe_count()
{
  return min(int(refl_row(0).x), MAX_ENGINE_PROBES);
}

/* a probe's half at texture row `row0` (env_map_lib's levels): bilinear within a level, linear
 * between the two around the roughness */
vec4 refl_lookup(int row0, vec3 dir, float roughness)
{
  return env_lookup_at(refl_atlas, dir, roughness, ivec2(0, row0));
}

/* core.reflection_probe.box_projected_direction */
vec3 refl_box_projected(vec3 p, vec3 d, vec3 lo, vec3 hi, vec3 centre)
{
  vec3 plane = mix(lo, hi, step(0.0, d));
  vec3 t3 = vec3(1e30);
  for (int a = 0; a < 3; a++) {
    if (d[a] != 0.0) {
      t3[a] = (plane[a] - p[a]) / d[a];
    }
  }
  float t = min(t3.x, min(t3.y, t3.z));
  vec3 v = p + t * d - centre;
  float n = length(v);
  return n > 0.0 ? v / n : normalize(d);
}

/* core.reflection_probe.influence_weight: 1 in the box and on its faces, to 0 at `fade` outside */
float refl_fade_weight(vec3 p, vec3 lo, vec3 hi, float fade)
{
  float dist = length(max(max(lo - p, p - hi), vec3(0.0)));
  if (fade <= 0.0) {
    return dist > 0.0 ? 0.0 : 1.0;
  }
  return clamp(1.0 - dist / fade, 0.0, 1.0);
}

/* core.reflection_probe.engine_probe_radiance of probe i along the box-projected dir */
vec3 refl_probe_radiance(int i, vec3 dir, float roughness, vec3 sky_colour, vec3 sky_radiance)
{
  int o = REFL_HEADER_VEC4 + REFL_PROBE_VEC4 * i;
  int row0 = int(refl_row(o + 1).w);
  vec4 kr = refl_lookup(row0, dir, roughness);
  float m = refl_lookup(row0 + REFL_MASK_ROW, dir, roughness).r;
  /* core.reflection_probe.decode: R' <= 1 -> the key is S_n, else L */
  bool s_is_key = kr.a <= 1.0;
  vec3 rk = (s_is_key ? kr.a : 2.0 - kr.a) * kr.rgb;
  vec3 a = s_is_key ? kr.rgb : rk;
  vec3 b = s_is_key ? rk : kr.rgb;
  return a * sky_colour + b + sky_radiance * m;
}

/* core.reflection_probe.engine_reflection at p along r: the probes over `fallback`; sky_radiance
 * is K_r, the live sky along r at this roughness; `covered` returns the probes' total weight */
vec3 reflection_probes(vec3 p, vec3 r, float roughness, vec3 sky_radiance, vec3 fallback, out float covered)
{
  vec3 sky_colour = refl_row(1).rgb;
  float left = 1.0;
  vec3 acc = vec3(0.0);
  int count = refl_probe_count();
  for (int i = 0; i < count && left > 0.0; i++) {
    int o = REFL_HEADER_VEC4 + REFL_PROBE_VEC4 * i;
    vec3 lo = refl_row(o).xyz, hi = refl_row(o + 1).xyz;
    float w = refl_fade_weight(p, lo, hi, refl_row(o).w) * left;
    if (w > 0.0) {
      vec3 dir = refl_box_projected(clamp(p, lo, hi), r, lo, hi, refl_row(o + 2).xyz);
      acc += w * refl_probe_radiance(i, dir, roughness, sky_colour, sky_radiance);
      left -= w;
    }
  }
  covered = 1.0 - left;
  return acc + left * fallback;
}

#endif /* REFLECTION_PROBE_LIB_GLSL */
