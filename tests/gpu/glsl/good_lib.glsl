/* Test-only: a guarded library that includes common_lib.glsl again (pasted once). */
#ifndef GOOD_LIB_GLSL
#define GOOD_LIB_GLSL

#include "common_lib.glsl"

float good_helper(float x)
{
  return saturate(x * M_PI);
}

#endif /* GOOD_LIB_GLSL */
