/* Test-only: one pixel per test point; row 0 of `points` holds positions, row 1 normals. */
#include "sh_lib.glsl"

void main()
{
  int k = int(gl_FragCoord.x);
  vec3 p = texelFetch(points, ivec2(k, 0), 0).rgb;
  vec3 n = texelFetch(points, ivec2(k, 1), 0).rgb;
  out_color = vec4(probe_grid_irradiance(probes, u_res, u_world_to_grid, u_fade, sky, u_terrain, heights, p, n), 1.0);
}
