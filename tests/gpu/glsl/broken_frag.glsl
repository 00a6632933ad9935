/* Test-only: includes common_lib.glsl and a library that does not compile. */
#include "common_lib.glsl"
#include "broken_lib.glsl"

void main()
{
  out_color = vec4(broken_helper(uv.x), saturate(uv.y), 0.0, 1.0);
}
