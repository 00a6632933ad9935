/* Order-3 real spherical harmonics (9 coefficients): twins of core/sh.py (sh9_basis, the cosine
 * lobe, sh9_irradiance, sh9_evaluate); same convention (no Condon-Shortley phase, z up, index
 * l(l+1)+m), same units. The probe grids that use them are probe_lib.glsl. */
#ifndef SH_LIB_GLSL
#define SH_LIB_GLSL

#include "common_lib.glsl"

#define SH9_C0 0.28209479177387814
#define SH9_C1 0.4886025119029199
#define SH9_C2 1.0925484305920792
#define SH9_C3 0.31539156525252005
#define SH9_C4 0.5462742152960396
#define SH9_A0 3.141592653589793
#define SH9_A1 2.0943951023931953
#define SH9_A2 0.7853981633974483

/* basis times the cosine lobe: E(n) = sum_k c_k sh9_irradiance_weight(n, k) */
void sh9_irradiance_weights(vec3 n, out float w[9])
{
  n = normalize(n);
  w[0] = SH9_A0 * SH9_C0;
  w[1] = SH9_A1 * SH9_C1 * n.y;
  w[2] = SH9_A1 * SH9_C1 * n.z;
  w[3] = SH9_A1 * SH9_C1 * n.x;
  w[4] = SH9_A2 * SH9_C2 * n.x * n.y;
  w[5] = SH9_A2 * SH9_C2 * n.y * n.z;
  w[6] = SH9_A2 * SH9_C3 * (3.0 * n.z * n.z - 1.0);
  w[7] = SH9_A2 * SH9_C2 * n.x * n.z;
  w[8] = SH9_A2 * SH9_C4 * (n.x * n.x - n.y * n.y);
}

/* irradiance of radiance SH coefficients c for normal n (core.sh.sh9_irradiance) */
vec3 sh9_irradiance_of(vec3 c[9], vec3 n)
{
  float w[9];
  sh9_irradiance_weights(n, w);
  vec3 e = vec3(0.0);
  for (int k = 0; k < 9; k++) {
    e += w[k] * c[k];
  }
  return e;
}

/* the nine basis functions at unit direction d (core.sh.sh9_basis) */
void sh9_basis(vec3 d, out float y[9])
{
  y[0] = SH9_C0;
  y[1] = SH9_C1 * d.y;
  y[2] = SH9_C1 * d.z;
  y[3] = SH9_C1 * d.x;
  y[4] = SH9_C2 * d.x * d.y;
  y[5] = SH9_C2 * d.y * d.z;
  y[6] = SH9_C3 * (3.0 * d.z * d.z - 1.0);
  y[7] = SH9_C2 * d.x * d.z;
  y[8] = SH9_C4 * (d.x * d.x - d.y * d.y);
}

/* radiance of SH coefficients c towards unit direction d (core.sh.sh9_evaluate) */
vec3 sh9_radiance_of(vec3 c[9], vec3 d)
{
  float y[9];
  sh9_basis(d, y);
  vec3 l = vec3(0.0);
  for (int k = 0; k < 9; k++) {
    l += y[k] * c[k];
  }
  return l;
}

#endif /* SH_LIB_GLSL */
