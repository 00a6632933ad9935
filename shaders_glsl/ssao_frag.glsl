/* SSAO at half resolution with temporal reprojection (the talk's local occlusion; numpy twin:
 * core/ao.py ssao, temporal, temporal_alpha). Writes (AO, window depth, view z, 1) per half-resolution
 * texel q (the full-resolution texel 2 q; the upsample reads its z from here); the history is the
 * previous frame's output.
 *   ao_params_buf: [0..3] jittered projection, [4..7] reprojection (current clip -> previous
 *   clip), [8] (AO distance, temporal alpha, frame, flags), [9] (full w, h, half w, h) */
#include "gbuffer_lib.glsl"
#include "frame_lib.glsl"
#include "ao_lib.glsl"

void main()
{
  ivec2 q = ivec2(gl_FragCoord.xy);
  ivec2 size = ivec2(ao_params_buf[9].xy);
  ivec2 half_size = ivec2(ao_params_buf[9].zw);
  ivec2 px = min(2 * q, size - 1);
  float d0 = texelFetch(depth_tx, px, 0).r;
  if (d0 >= 1.0) {
    out_color = vec4(1.0, 1.0, 0.0, 1.0);
    return;
  }
  mat4 proj = mat4(ao_params_buf[0], ao_params_buf[1], ao_params_buf[2], ao_params_buf[3]);
  vec4 params = ao_params_buf[8];
  vec2 uv0 = (vec2(px) + 0.5) / vec2(size);
  vec3 p = frame_view_point(uv0, d0);
  vec3 n = normalize(mat3(frame_data.view) * gbuf_decode_normal(texelFetch(gb1_tx, px, 0).xy));
  float ao = ssao_estimate(p, n, px, size, proj, params.x, params.z);
  float alpha = params.y;
  if (alpha < 1.0) {
    mat4 reproject = mat4(ao_params_buf[4], ao_params_buf[5], ao_params_buf[6], ao_params_buf[7]);
    vec4 prev = reproject * vec4(uv0 * 2.0 - 1.0, d0 * 2.0 - 1.0, 1.0);
    if (prev.w > 0.0) {
      vec2 puv = prev.xy / prev.w * 0.5 + 0.5;
      float pd = prev.z / prev.w * 0.5 + 0.5;
      if (all(greaterThanEqual(puv, vec2(0.0))) && all(lessThan(puv, vec2(1.0)))) {
        vec2 hist = texelFetch(history_tx, clamp(ivec2(floor(puv * vec2(half_size))), ivec2(0), half_size - 1), 0).rg;
        if (abs(hist.g - pd) <= 0.02 * (1.0 - pd) + 1e-6) {
          ao = mix(hist.r, ao, alpha);
        }
      }
    }
  }
  out_color = vec4(ao, d0, p.z, 1.0);
}
