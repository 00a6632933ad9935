/* Test-only: one column per point; rows of `points`: 0 (p, 0), 1 (ray direction, ray length);
 * `vols` the boxes (core.fog.pack_volumes, u_count of them). Out row 0: (sigma_t, anisotropy, optical
 * depth along the ray, 0) of fog_volume_media / fog_volume_optical_depth (fog_lib.glsl); row 1:
 * (sigma_s rgb, 0). */
#include "fog_lib.glsl"

void main()
{
  int k = int(gl_FragCoord.x);
  vec4 a = texelFetch(points, ivec2(k, 0), 0);
  vec4 b = texelFetch(points, ivec2(k, 1), 0);
  float st, g;
  vec3 ss;
  fog_volume_media(vols, u_count, a.xyz, st, ss, g);
  out_color = int(gl_FragCoord.y) == 0 ? vec4(st, g, fog_volume_optical_depth(vols, u_count, a.xyz, b.xyz, b.w), 0.0)
                                       : vec4(ss, 0.0);
}
