/* The radiance SH of the sky environment (core.env_map.project_sh, its numpy twin): fragment k of
 * a 9 x 1 target sums level 0's texels x their solid angle x basis function k. Level 0 holds the
 * sky and the user's ground below the horizon, relative to the sky's intensity (sky_env), so the
 * result is too. The talk's "SH projection of cubemap: for diffuse lighting by skylight". */
#include "env_map_lib.glsl"
#include "sh_lib.glsl"

void main()
{
  int k = int(gl_FragCoord.x);
  int s = ENV_SIZES[0];
  vec3 acc = vec3(0.0);
  float wsum = 0.0;
  for (int j = 0; j < s; j++) {
    for (int i = 0; i < s; i++) {
      vec3 d = gbuf_decode_normal((vec2(i, j) + 0.5) / float(s) * 2.0 - 1.0);
      float l1 = abs(d.x) + abs(d.y) + abs(d.z);
      float w = l1 * l1 * l1;                 /* d(omega) = du dv |d|_1^3 (core.env_map.texel_solid_angles) */
      float y[9];
      sh9_basis(d, y);
      acc += texelFetch(env_atlas, ENV_RECTS[0] + ivec2(i, j), 0).rgb * (w * y[k]);
      wsum += w;
    }
  }
  out_color = vec4(acc * (4.0 * M_PI / wsum), 1.0);
}
