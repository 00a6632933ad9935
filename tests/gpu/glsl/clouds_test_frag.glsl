/* Test-only: clouds_lib.glsl's pieces at the points of the `points` texture (one per pixel):
 * u_mode 0 the noise sample (rgba) at uvw = points.xyz; 1 (density, n(p), 0, 0) at the world point
 * points.xyz; 2 the ETM optical depth of light u_light at points.xyz; 3 E2(points.x). */
#include "clouds_lib.glsl"

void main()
{
  vec4 p = texelFetch(points, ivec2(gl_FragCoord.xy), 0);
  if (u_mode == 0) {
    out_color = cloud_noise_sample(p.xyz);
  }
  else if (u_mode == 1) {
    out_color = vec4(cloud_density(p.xyz), cloud_noise_sum(p.xyz), 0.0, 0.0);
  }
  else if (u_mode == 2) {
    out_color = vec4(cloud_etm_tau(u_light, p.xyz), 0.0, 0.0, 0.0);
  }
  else {
    out_color = vec4(cloud_expint_e2(p.x), 0.0, 0.0, 0.0);
  }
}
