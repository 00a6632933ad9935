/* Test-only: a fullscreen vertex stage with a deliberate error after an include. */
#include "common_lib.glsl"

void main()
{
  uv = pos * 0.5 + 0.5;
  gl_Position = vec4(pos, 0.0, undefined_in_vert); // EXPECTED-ERROR
}
