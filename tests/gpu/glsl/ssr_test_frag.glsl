/* Test harness for ssr_lib.glsl against core/ssr.py: output texel x evaluates case x from the vec4
 * texels (x, 0..3) of `inputs`; row 3's x picks the function (0: ssr_ray_direction, 1: ssr_march
 * over `depth_tx`, an R32F window-depth image, with u_proj / u_inv_proj). */
#include "ssr_lib.glsl"

vec4 in_(int row)
{
  return texelFetch(inputs, ivec2(int(gl_FragCoord.x), row), 0);
}

void main()
{
  vec4 r = vec4(0.0);
  int mode = int(in_(3).x + 0.5);
  if (mode == 0) {
    vec4 c = in_(2);
    r = vec4(ssr_ray_direction(in_(0).xyz, in_(1).xyz, c.x, c.y, c.z), 0.0);
  }
  else {
    vec2 uv_hit;
    float dist;
    bool hit = ssr_march(in_(0).xyz, in_(1).xyz, u_proj, u_inv_proj, in_(2).y, in_(2).x, in_(2).z, uv_hit, dist);
    r = vec4(hit ? 1.0 : 0.0, uv_hit, dist);
  }
  out_color = r;
}
