/* Test-only: the error is in this file, after two nested includes. */
#include "common_lib.glsl"
#include "good_lib.glsl"

void main()
{
  float l = luminance(vec3(uv, 0.0)) + good_helper(uv.x);
  out_color = vec4(l, undefined_in_main, 0.0, 1.0); // EXPECTED-ERROR
}
