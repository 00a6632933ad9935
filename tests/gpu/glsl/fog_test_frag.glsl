/* Test-only: one pixel per test case; rows of `points`: 0 (density, falloff, base height, g),
 * 1 (sun irradiance rgb, cos between the sun's travel and the reversed view), 2 (depth, camera
 * height, the view's vertical component, albedo), 3 the surface colour, 4 (near, far, distribution,
 * slices). The column is integrated slice by slice (the extinction at each slice's middle depth)
 * and read at `depth` between the two boundaries around it (fog_lib.glsl). */
#include "fog_lib.glsl"

void main()
{
  int k = int(gl_FragCoord.x);
  vec4 a = texelFetch(points, ivec2(k, 0), 0);
  vec4 b = texelFetch(points, ivec2(k, 1), 0);
  vec4 c = texelFetch(points, ivec2(k, 2), 0);
  vec3 surface = texelFetch(points, ivec2(k, 3), 0).rgb;
  vec4 g = texelFetch(points, ivec2(k, 4), 0);
  float s = fog_slice_of_depth(c.x, g.x, g.y, g.z, g.w);
  int k0 = min(int(floor(s)), int(g.w) - 1);
  float phase = fog_phase_hg(b.w, a.w);
  vec3 scatter = vec3(0.0), s0 = vec3(0.0);
  float trans = 1.0, t0 = 1.0;
  for (int i = 0; i <= k0; i++) {
    float d0 = fog_depth_of_slice(float(i), g.x, g.y, g.z, g.w);
    float d1 = fog_depth_of_slice(float(i + 1), g.x, g.y, g.z, g.w);
    float z = c.y + c.z * 0.5 * (d0 + d1);
    float sigma_t = fog_height_extinction(z, a.x, a.y, a.z);
    s0 = scatter;
    t0 = trans;
    fog_step(sigma_t, c.w * sigma_t * phase * b.rgb, d1 - d0, scatter, trans);
  }
  float f = s - float(k0);
  out_color = vec4(fog_apply(surface, mix(s0, scatter, f), mix(t0, trans, f)), mix(t0, trans, f));
}
