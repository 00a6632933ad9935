/* Test-only: one pixel per test point; rows of `points`: 0 positions, 1 reflection directions,
 * 2 roughness in x, 3 the live sky K_r, 4 the fallback; the probes in refl_atlas / refl_buf
 * (reflection_probe_lib.glsl). Out: the reflection, the probes' weight in a. */
#include "reflection_probe_lib.glsl"

void main()
{
  int k = int(gl_FragCoord.x);
  vec3 p = texelFetch(points, ivec2(k, 0), 0).rgb;
  vec3 r = texelFetch(points, ivec2(k, 1), 0).rgb;
  float rough = texelFetch(points, ivec2(k, 2), 0).r;
  vec3 sky = texelFetch(points, ivec2(k, 3), 0).rgb;
  vec3 fallback = texelFetch(points, ivec2(k, 4), 0).rgb;
  float covered;
  vec3 c = reflection_probes(p, r, rough, sky, fallback, covered);
  out_color = vec4(c, covered);
}
