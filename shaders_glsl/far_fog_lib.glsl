/* The talk's far fog: the twin of core.far_fog.optical_depth (the closed-form optical depth of
 * sigma_0 H(h) R(t) along a ray from the camera; see that module's docstring).
 *   ff0 = (sigma_0 per metre, height rate beta, bottom height z_b (camera-relative already applied),
 *          distance decay), ff1 = (depth rate a, znear, zfar, 0). */
#ifndef FAR_FOG_LIB_GLSL
#define FAR_FOG_LIB_GLSL

/* (1 - e^-x) / x for x >= 0 */
float far_fog_g(float x)
{
  return x < 1e-4 ? 1.0 - 0.5 * x : (1.0 - exp(-x)) / x;
}

/* int over a piece of `len` of exp(E), E linear from e0 to e1 (both <= 0) */
float far_fog_exp_integral(float e0, float e1, float len)
{
  return exp(max(e0, e1)) * len * far_fog_g(abs(e1 - e0));
}

/* tau from camera height cam_z along unit direction dir up to distance dist (>= 1e30: the sky) */
float far_fog_optical_depth(float cam_z, vec3 dir, float dist, vec4 ff0, vec4 ff1)
{
  float znear = ff1.y;
  float zfar = ff1.z;
  if (ff0.x <= 0.0 || zfar <= znear || ff0.w <= 0.0) {
    return 0.0;
  }
  float v = dir.z;
  float h0 = cam_z - ff0.z;
  float t0 = znear;
  float t1 = min(max(dist, znear), zfar);
  float tc = abs(v) > 1e-12 ? -h0 / v : (h0 > 0.0 ? 1e30 : -1e30);
  tc = clamp(tc, t0, t1);
  float beta = ff0.y;
  float tau = 0.0;
  for (int k = 0; k < 2; k++) {
    float rho = k == 0 ? ff1.x : ff1.x + ff0.w;
    float sgn = k == 0 ? 1.0 : -1.0;
    for (int piece = 0; piece < 2; piece++) {
      float a = piece == 0 ? t0 : tc;
      float b = piece == 0 ? tc : t1;
      float len = max(b - a, 0.0);
      bool above = h0 + v * 0.5 * (a + b) > 0.0;
      float ea = -rho * (a - znear) - (above ? beta * max(h0 + v * a, 0.0) : 0.0);
      float eb = -rho * (b - znear) - (above ? beta * max(h0 + v * b, 0.0) : 0.0);
      tau += sgn * far_fog_exp_integral(ea, eb, len);
    }
  }
  return max(ff0.x * tau, 0.0);
}

#endif /* FAR_FOG_LIB_GLSL */
