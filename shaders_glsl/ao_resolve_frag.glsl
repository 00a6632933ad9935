/* The full-resolution AO the deferred pass multiplies into the indirect light: the half-resolution
 * SSAO blurred and upsampled by a joint bilateral filter (3 x 3 half-resolution texels: Gaussian
 * distance, view depth and normal weights), times the AO spheres of the pixel's screen tile (the
 * talk's tiled analytic AO). Numpy twin: core/ao.py bilateral_upsample, ao_spheres, sphere_tiles.
 *   ao_params_buf [8].w flags: 1 SSAO, 2 AO spheres; [9] sizes; [10] (tile_px, tiles_x, tiles_y, 0)
 *   ao_spheres_buf: 2 vec4 per sphere ((centre, radius), (strength, reach, 0, 0))
 *   ao_tiles_buf: (first, count) per tile; ao_items_buf: sphere indices */
#include "gbuffer_lib.glsl"
#include "frame_lib.glsl"
#include "ao_lib.glsl"

#define AO_MAX_PER_TILE 32

float bilateral_upsample(ivec2 px, ivec2 size, ivec2 half_size, float zp, vec3 np)
{
  ivec2 q0 = px / 2;
  float wsum = 0.0;
  float acc = 0.0;
  for (int j = -1; j <= 1; j++) {
    for (int i = -1; i <= 1; i++) {
      ivec2 q = clamp(q0 + ivec2(i, j), ivec2(0), half_size - 1);
      ivec2 f = min(2 * q, size - 1);
      vec4 sq = texelFetch(ssao_tx, q, 0);        /* AO, window depth, view z of the texel 2 q */
      if (sq.g >= 1.0) {
        continue;
      }
      vec3 nq = gbuf_decode_normal(texelFetch(gb1_tx, f, 0).xy);   /* world: the dot is the view one's */
      vec2 r = vec2(f - px);
      float c = max(dot(nq, np), 0.0);
      c *= c;
      c *= c;
      float w = exp(-dot(r, r) / (2.0 * 1.5 * 1.5) - abs(sq.b - zp) / (0.05 * abs(zp) + 1e-6)) * (c * c);
      wsum += w;
      acc += w * sq.r;
    }
  }
  return wsum > 1e-6 ? acc / wsum : texelFetch(ssao_tx, min(q0, half_size - 1), 0).r;
}

float ao_spheres_tiled(vec3 p, vec3 n, ivec2 px)
{
  vec4 tiles = ao_params_buf[10];
  ivec2 tile = clamp(px / int(tiles.x), ivec2(0), ivec2(tiles.yz) - 1);
  int t = tile.y * int(tiles.y) + tile.x;
  int first = int(ao_tiles_buf[2 * t] + 0.5);
  int count = min(int(ao_tiles_buf[2 * t + 1] + 0.5), AO_MAX_PER_TILE);
  float vis = 1.0;
  for (int k = 0; k < count; k++) {
    int i = int(ao_items_buf[first + k] + 0.5);
    vec4 s0 = ao_spheres_buf[2 * i];
    vec4 s1 = ao_spheres_buf[2 * i + 1];
    float d = distance(s0.xyz, p);
    if (d < s1.y) {
      vis *= 1.0 - s1.x * sphere_occlusion(p, n, s0.xyz, s0.w) * ao_window(d, s1.y);
    }
  }
  return vis;
}

void main()
{
  ivec2 px = ivec2(gl_FragCoord.xy);
  ivec2 size = ivec2(ao_params_buf[9].xy);
  ivec2 half_size = ivec2(ao_params_buf[9].zw);
  int flags = int(ao_params_buf[8].w + 0.5);
  float d = texelFetch(depth_tx, px, 0).r;
  if (d >= 1.0) {
    out_color = vec4(1.0);
    return;
  }
  vec3 vp = frame_view_point((vec2(px) + 0.5) / vec2(size), d);
  vec3 nw = gbuf_decode_normal(texelFetch(gb1_tx, px, 0).xy);
  float ao = 1.0;
  if ((flags & 1) != 0) {
    ao = bilateral_upsample(px, size, half_size, vp.z, nw);
  }
  if ((flags & 2) != 0) {
    ao *= ao_spheres_tiled(frame_world_point(vp), nw, px);
  }
  out_color = vec4(ao, ao, ao, 1.0);
}
