/* Test-only: one pixel per test point; row 0 of `points` holds positions, row 1 normals; the sky K
 * in sky_sh_buf (9 vec4), the grids in probe_buf (probe_lib.glsl). */
#include "probe_lib.glsl"

void main()
{
  int k = int(gl_FragCoord.x);
  vec3 p = texelFetch(points, ivec2(k, 0), 0).rgb;
  vec3 n = texelFetch(points, ivec2(k, 1), 0).rgb;
  vec3 sky[9];
  for (int i = 0; i < 9; i++) {
    sky[i] = sky_sh_buf[i].xyz;
  }
  float covered;
  vec3 e = probe_irradiance(sky, p, n, covered);
  out_color = vec4(e, covered);
}
