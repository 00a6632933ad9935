/* Test-only: one pixel per case; row 0 of `inputs` holds points, row 1 normals, row 2 spheres
 * (centre, radius), row 3 (strength, reach, 0, 0). Out: (sphere_occlusion, the sphere's visibility
 * 1 - s F w, ign of the pixel, 0). */
#include "ao_lib.glsl"

void main()
{
  int k = int(gl_FragCoord.x);
  vec3 p = texelFetch(inputs, ivec2(k, 0), 0).xyz;
  vec3 n = texelFetch(inputs, ivec2(k, 1), 0).xyz;
  vec4 s0 = texelFetch(inputs, ivec2(k, 2), 0);
  vec4 s1 = texelFetch(inputs, ivec2(k, 3), 0);
  float occ = sphere_occlusion(p, n, s0.xyz, s0.w);
  float vis = 1.0 - s1.x * occ * ao_window(distance(p, s0.xyz), s1.y);
  out_color = vec4(occ, vis, ign(vec2(float(k), 3.0)), 0.0);
}
