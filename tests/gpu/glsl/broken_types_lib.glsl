/* Test-only: typedef source with a misspelt type. */
#ifndef BROKEN_TYPES_LIB_GLSL
#define BROKEN_TYPES_LIB_GLSL

struct ProbeParams {
  vec4 origin_and_radius;
  flaot intensity_typo; /* EXPECTED-ERROR */
};

#endif /* BROKEN_TYPES_LIB_GLSL */
