/* Test pattern: a known function of uv and push constants, checked against numpy by
 * tests/gpu/test_shader_loader.py (keep the two in step).
 *   r = uv.x * u_gain
 *   g = saturate(uv.y * 2.0 - u_offset)
 *   b = luminance(vec3(uv, u_offset))          (Rec.709 weights, common_lib.glsl)
 *   a = sin(M_PI * uv.x) * float(u_mode)
 * Resources: push constants u_gain (FLOAT), u_offset (FLOAT), u_mode (INT); out out_color. */
#include "common_lib.glsl"

void main()
{
  out_color = vec4(uv.x * u_gain,
                   saturate(uv.y * 2.0 - u_offset),
                   luminance(vec3(uv, u_offset)),
                   sin(M_PI * uv.x) * float(u_mode));
}
