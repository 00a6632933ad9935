/* Order-3 real spherical harmonics (9 coefficients) and the talk's probe-grid irradiance.
 * Twins of core/sh.py (sh9_basis, the cosine lobe, sh9_irradiance) and core/probe_grid.py
 * (trilinear between probes, terrain-following columns, the fade weight, w E(C, n) + (1 - w) E(K, n)
 * for one grid); same
 * convention (no Condon-Shortley phase, z up, index l(l+1)+m), same units.
 *
 * Probe data layout (what the engine uploads): a FLOAT_2D texture, one row per probe, 9 texels per
 * row (coefficient k in texel x = k, RGB), probe index i + nx (j + ny k) for lattice (i, j, k) --
 * core.probe_grid.probe_sh(grid, sky) flattened, i.e. the probes' radiance SH for this frame in the
 * WORLD frame (the transfer and the grid's rotation are applied once per frame on the CPU). The
 * sky K is a 9 x 1 texture of the same form. */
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

/* irradiance of the radiance SH in row `row` of `coeffs` (9 texels, RGB) for normal n */
vec3 sh9_irradiance_row(sampler2D coeffs, int row, vec3 n)
{
  vec3 c[9];
  for (int k = 0; k < 9; k++) {
    c[k] = texelFetch(coeffs, ivec2(k, row), 0).rgb;
  }
  return sh9_irradiance_of(c, n);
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

/* radiance of the SH in row `row` of `coeffs` towards unit direction d */
vec3 sh9_radiance_row(sampler2D coeffs, int row, vec3 d)
{
  vec3 c[9];
  for (int k = 0; k < 9; k++) {
    c[k] = texelFetch(coeffs, ivec2(k, row), 0).rgb;
  }
  return sh9_radiance_of(c, d);
}

/* core.probe_grid.grid_fade_weight for grid-local coordinates q: 1 inside the box, falling linearly
 * to 0 over the fade margin OUTSIDE it */
float probe_grid_fade(vec3 q, vec3 fade)
{
  vec3 per_axis = clamp((1.0 + fade - abs(q)) / max(fade, vec3(1e-9)), 0.0, 1.0);
  return per_axis.x * per_axis.y * per_axis.z;
}

/* core.probe_grid._column_offset_local: bilinear column height h at grid-local (q.x, q.y) from an
 * nx x ny texture (R = column_heights[i, j] at texel (i, j)) */
float probe_grid_column_offset(sampler2D heights, ivec3 res, vec2 qxy)
{
  vec2 f = clamp((qxy + 1.0) * 0.5 * vec2(res.xy - 1), vec2(0.0), vec2(res.xy - 1));
  ivec2 i0 = min(ivec2(floor(f)), res.xy - 2);
  vec2 t = f - vec2(i0);
  float h00 = texelFetch(heights, i0, 0).r;
  float h10 = texelFetch(heights, i0 + ivec2(1, 0), 0).r;
  float h01 = texelFetch(heights, i0 + ivec2(0, 1), 0).r;
  float h11 = texelFetch(heights, i0 + ivec2(1, 1), 0).r;
  return mix(mix(h00, h10, t.x), mix(h01, h11, t.x), t.y);
}

/* One grid over the sky: w E(C(p), n) + (1 - w) E(K, n). world_to_grid maps world points to the
 * grid's [-1, 1]^3; res = (nx, ny, nz); terrain != 0: a terrain-following grid whose column heights
 * (grid-local z units) are in `heights` (core.probe_grid.lattice_local), else `heights` is unused. */
vec3 probe_grid_irradiance(sampler2D probes, ivec3 res, mat4 world_to_grid, vec3 fade, sampler2D sky,
                           int terrain, sampler2D heights, vec3 p, vec3 n)
{
  vec3 q = (world_to_grid * vec4(p, 1.0)).xyz;
  if (terrain != 0) {
    q.z -= probe_grid_column_offset(heights, res, q.xy);
  }
  float w = probe_grid_fade(q, fade);
  vec3 e_sky = sh9_irradiance_row(sky, 0, n);
  if (w <= 0.0) {
    return e_sky;
  }
  vec3 f = clamp((q + 1.0) * 0.5 * vec3(res - 1), vec3(0.0), vec3(res - 1));
  ivec3 i0 = min(ivec3(floor(f)), res - 2);
  vec3 t = f - vec3(i0);
  vec3 e = vec3(0.0);
  for (int c = 0; c < 8; c++) {
    ivec3 o = ivec3(c & 1, (c >> 1) & 1, (c >> 2) & 1);
    ivec3 ijk = i0 + o;
    vec3 wt = mix(1.0 - t, t, vec3(o));
    int row = ijk.x + res.x * (ijk.y + res.y * ijk.z);
    e += wt.x * wt.y * wt.z * sh9_irradiance_row(probes, row, n);
  }
  return w * e + (1.0 - w) * e_sky;
}

#endif /* SH_LIB_GLSL */
