/* The probe grids at a surface point: the talk's w_1 C_1 + ... + w_N C_N + (1 - sum w) K.
 * Twin of core/probe_grid.py (grid_weights, lattice_local, the trilinear interpolation, irradiance)
 * over the engine's packed storage buffer `probe_buf` (vec4[]; core.probe_grid.pack_probe_buffer
 * writes it, passes/probes.py uploads it once per bake or sky change):
 *   probe_buf[0].x                   grid count G (0: no grid, the sky alone)
 *   per grid g < G, in priority order, PROBE_HEADER_VEC4 = 8 rows from 1 + 8 g:
 *     rows 0-3   the columns of world -> grid-local ([-1, 1]^3 inside the box)
 *     row 4      (nx, ny, nz, first SH row)
 *     row 5      (fade margin xyz, first column-height row or -1: a flat box)
 *   column heights (grid-local z units, 4 per row, index i + nx j) and each probe's radiance SH in
 *   the WORLD frame (9 rows per probe, probe i + nx (j + ny k), RGB in xyz): the PRT transfer of the
 *   current sky plus the local lights, rotated for moving grids, on the CPU.
 * K, the unoccluded sky, is `sky_sh_buf` (shading_lib.glsl). */
#ifndef PROBE_LIB_GLSL
#define PROBE_LIB_GLSL

#include "sh_lib.glsl"

#define PROBE_HEADER_VEC4 8
#define MAX_ENGINE_GRIDS 64

int probe_grid_count()
{
  return min(int(probe_buf[0].x), MAX_ENGINE_GRIDS);
}

float probe_height(int first, int index)
{
  vec4 r = probe_buf[first + (index >> 2)];
  int c = index & 3;
  return c == 0 ? r.x : c == 1 ? r.y : c == 2 ? r.z : r.w;
}

/* core.probe_grid.lattice_local for grid g: the point's lattice coordinates */
vec3 probe_lattice_local(int g, vec3 p)
{
  int h0 = 1 + PROBE_HEADER_VEC4 * g;
  mat4 to_grid = mat4(probe_buf[h0], probe_buf[h0 + 1], probe_buf[h0 + 2], probe_buf[h0 + 3]);
  vec3 q = (to_grid * vec4(p, 1.0)).xyz;
  int heights = int(probe_buf[h0 + 5].w);
  if (heights >= 0) {
    ivec3 res = ivec3(probe_buf[h0 + 4].xyz);
    vec2 f = clamp((q.xy + 1.0) * 0.5 * vec2(res.xy - 1), vec2(0.0), vec2(res.xy - 1));
    ivec2 i0 = min(ivec2(floor(f)), res.xy - 2);
    vec2 t = f - vec2(i0);
    int i = i0.x + res.x * i0.y;
    float h00 = probe_height(heights, i), h10 = probe_height(heights, i + 1);
    float h01 = probe_height(heights, i + res.x), h11 = probe_height(heights, i + res.x + 1);
    q.z -= mix(mix(h00, h10, t.x), mix(h01, h11, t.x), t.y);
  }
  return q;
}

/* core.probe_grid.grid_fade_weight of grid g at lattice coordinates q */
float probe_grid_weight(int g, vec3 q)
{
  vec3 fade = max(probe_buf[1 + PROBE_HEADER_VEC4 * g + 5].xyz, vec3(1e-9));
  vec3 per_axis = clamp((1.0 + fade - abs(q)) / fade, 0.0, 1.0);
  return per_axis.x * per_axis.y * per_axis.z;
}

/* irradiance of probe `row` (its first SH row) for the normal's weights w */
vec3 probe_irradiance_row(int row, float w[9])
{
  vec3 e = vec3(0.0);
  for (int k = 0; k < 9; k++) {
    e += w[k] * probe_buf[row + k].xyz;
  }
  return e;
}

/* E(C_g(q), n): trilinear between the grid's probes at lattice coordinates q (clamped to the box) */
vec3 probe_grid_irradiance_at(int g, vec3 q, float w[9])
{
  vec4 r4 = probe_buf[1 + PROBE_HEADER_VEC4 * g + 4];
  ivec3 res = ivec3(r4.xyz);
  int first = int(r4.w);
  vec3 f = clamp((q + 1.0) * 0.5 * vec3(res - 1), vec3(0.0), vec3(res - 1));
  ivec3 i0 = min(ivec3(floor(f)), res - 2);
  vec3 t = f - vec3(i0);
  vec3 e = vec3(0.0);
  for (int c = 0; c < 8; c++) {
    ivec3 o = ivec3(c & 1, (c >> 1) & 1, (c >> 2) & 1);
    ivec3 ijk = i0 + o;
    vec3 wt = mix(1.0 - t, t, vec3(o));
    int probe = ijk.x + res.x * (ijk.y + res.y * ijk.z);
    e += wt.x * wt.y * wt.z * probe_irradiance_row(first + 9 * probe, w);
  }
  return e;
}

/* core.probe_grid.irradiance: the grids over the sky K (sky coefficients `sky`) at p for normal n;
 * `covered` returns sum w (0 outside every grid) */
vec3 probe_irradiance(vec3 sky[9], vec3 p, vec3 n, out float covered)
{
  float w[9];
  sh9_irradiance_weights(n, w);
  vec3 e = vec3(0.0);
  float left = 1.0;
  int count = probe_grid_count();
  for (int g = 0; g < count && left > 0.0; g++) {
    vec3 q = probe_lattice_local(g, p);
    float wg = probe_grid_weight(g, q) * left;
    if (wg > 0.0) {
      e += wg * probe_grid_irradiance_at(g, q, w);
      left -= wg;
    }
  }
  covered = 1.0 - left;
  if (left > 0.0) {
    vec3 k = vec3(0.0);
    for (int i = 0; i < 9; i++) {
      k += w[i] * sky[i];
    }
    e += left * k;
  }
  return e;
}

#endif /* PROBE_LIB_GLSL */
