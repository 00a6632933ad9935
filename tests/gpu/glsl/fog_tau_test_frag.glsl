/* Test-only: one pixel per segment; rows of `points`: 0 (p0, density), 1 (p1, falloff),
 * 2 (base height, 0, 0, 0). Out: fog_height_optical_depth (fog_lib.glsl) in r. */
#include "fog_lib.glsl"

void main()
{
  int k = int(gl_FragCoord.x);
  vec4 a = texelFetch(points, ivec2(k, 0), 0);
  vec4 b = texelFetch(points, ivec2(k, 1), 0);
  vec4 c = texelFetch(points, ivec2(k, 2), 0);
  out_color = vec4(fog_height_optical_depth(a.xyz, b.xyz, a.w, b.w, c.x), 0.0, 0.0, 1.0);
}
