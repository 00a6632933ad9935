/* Test-only: a guarded library with a deliberate compile error (tests/gpu/test_shader_loader.py).
 * The test finds the error line by its marker comment, so lines may move. */
#ifndef BROKEN_LIB_GLSL
#define BROKEN_LIB_GLSL

float broken_helper(float x)
{
  float y = x * 2.0;
  return y + undefined_in_lib; /* EXPECTED-ERROR */
}

#endif /* BROKEN_LIB_GLSL */
