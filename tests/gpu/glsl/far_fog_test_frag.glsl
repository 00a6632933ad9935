/* Test-only: one pixel per ray; rows of `points`: 0 (direction xyz, distance; >= 1e30 the sky),
 * 1 ff0, 2 ff1, 3 (camera height, 0, 0, 0). Out: far_fog_optical_depth (far_fog_lib.glsl) in r,
 * its transmittance in g. */
#include "far_fog_lib.glsl"

void main()
{
  int k = int(gl_FragCoord.x);
  vec4 r = texelFetch(points, ivec2(k, 0), 0);
  vec4 ff0 = texelFetch(points, ivec2(k, 1), 0);
  vec4 ff1 = texelFetch(points, ivec2(k, 2), 0);
  float cam_z = texelFetch(points, ivec2(k, 3), 0).x;
  float tau = far_fog_optical_depth(cam_z, r.xyz, r.w, ff0, ff1);
  out_color = vec4(tau, exp(-tau), 0.0, 1.0);
}
