/* SSR, step 1 of 2: one reflected ray per pixel and frame (core.ssr.ray_direction: the mirror
 * direction, or a GGX visible normal's reflection on a rough surface), marched through the depth
 * buffer (ssr_march), its hit reprojected into the previous frame (ssr_data.prev_from_view: this
 * frame's view space -> the previous frame's clip space, unjittered) and the previous frame's
 * resolved colour fetched there (history_tx, bilinear). Writes
 *   out_color: rgb radiance at the hit, a = weight (hit x roughness fade x screen-edge fades; 0:
 *              the world's reflection: a miss, a ray that leaves the screen, a back face, no
 *              history, a non-finite history texel)
 *   out_hit:   x = metres the ray went (to the hit, or as far as it was marched), y = the pixel's
 *              view distance (1e30: no surface)
 * Resources (addon/engine/passes/ssr.py SSR_TRACE_DESC): gb1_tx, gb2_tx, depth_tx, history_tx,
 * frame_data (the camera), ssr_data (engine_blocks_lib.glsl SsrData). */
#include "gbuffer_lib.glsl"
#include "frame_lib.glsl"
#include "ssr_lib.glsl"

void main()
{
  ivec2 px = ivec2(gl_FragCoord.xy);
  out_color = vec4(0.0);
  out_hit = vec4(0.0, 1e30, 0.0, 0.0);
  float depth = texelFetch(depth_tx, px, 0).r;
  vec4 gb2 = texelFetch(gb2_tx, px, 0);
  if (depth >= 1.0 || gb2.a < 0.5) {
    return;
  }
  vec3 view_p = frame_view_point(uv, depth);
  out_hit.y = -view_p.z;
  vec4 gb1 = texelFetch(gb1_tx, px, 0);
  float rough = gb1.z;
  float fade = ssr_roughness_fade(rough);
  if (fade <= 0.0) {
    return;
  }
  vec3 p = frame_world_point(view_p);
  vec3 n = gbuf_decode_normal(gb1.xy);
  vec3 v = frame_to_viewer(p);
  int fi = ssr_data.flags.x;
  vec3 r = ssr_ray_direction(n, v, rough, ssr_noise(gl_FragCoord.xy, fi, 0), ssr_noise(gl_FragCoord.xy, fi, 1));
  vec3 d = normalize(mat3(frame_data.view) * r);
  vec2 huv;
  float dist;
  bool hit = ssr_march(view_p, d, ssr_data.proj, frame_data.inv_proj, ssr_data.params.x,
                       ssr_noise(gl_FragCoord.xy, fi, 2), ssr_data.params.y, huv, dist);
  out_hit.x = dist;
  if (!hit || ssr_data.flags.y == 0) {
    return;
  }
  ivec2 size = textureSize(depth_tx, 0);
  ivec2 hp = clamp(ivec2(floor(huv * vec2(size))), ivec2(0), size - 1);
  vec3 nh = gbuf_decode_normal(texelFetch(gb1_tx, hp, 0).xy);
  if (dot(nh, r) > 0.0) {
    return;                        /* the back of a surface: what it hides is not on screen */
  }
  vec3 hv = frame_view_point(huv, texelFetch(depth_tx, hp, 0).r);
  vec4 pc = ssr_data.prev_from_view * vec4(hv, 1.0);
  if (pc.w <= 0.0) {
    return;
  }
  vec2 puv = pc.xy / pc.w * 0.5 + 0.5;
  if (any(lessThan(puv, vec2(0.0))) || any(greaterThan(puv, vec2(1.0)))) {
    return;
  }
  vec3 radiance = texture(history_tx, puv).rgb;
  if (any(isnan(radiance)) || any(isinf(radiance))) {
    return;
  }
  out_color = vec4(radiance, fade * ssr_edge_fade(huv) * ssr_edge_fade(puv));
}
