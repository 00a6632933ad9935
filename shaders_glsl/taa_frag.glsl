/* Temporal antialiasing resolve. Numpy twin: core/taa.py (rgb_to_ycocg, clip_to_aabb, resolve,
 * reproject). While nothing moves (u_clip == 0, u_reproject = identity) the history is the exact
 * running average of the jittered frames (u_alpha = 1 / (n + 1)); while the camera moves the
 * history is fetched where the pixel was (u_reproject: current clip -> previous clip, both
 * unjittered) and clipped to the current 3 x 3 neighbourhood's YCoCg box. */
#include "taa_lib.glsl"

void main()
{
  ivec2 px = ivec2(gl_FragCoord.xy);
  vec4 cur = texelFetch(current_tx, px, 0);
  if (u_alpha >= 1.0) {
    out_color = cur;
    return;
  }
  if (u_clip == 0) {
    out_color = mix(texelFetch(history_tx, px, 0), cur, u_alpha);
    return;
  }
  float depth = texelFetch(depth_tx, px, 0).r;
  vec4 prev = u_reproject * vec4(uv * 2.0 - 1.0, depth * 2.0 - 1.0, 1.0);
  vec2 prev_uv = prev.xy / prev.w * 0.5 + 0.5;
  if (prev.w <= 0.0 || any(lessThan(prev_uv, vec2(0.0))) || any(greaterThan(prev_uv, vec2(1.0)))) {
    out_color = cur;
    return;
  }
  vec3 lo = vec3(1e30);
  vec3 hi = vec3(-1e30);
  ivec2 size = textureSize(current_tx, 0);
  for (int j = -1; j <= 1; j++) {
    for (int i = -1; i <= 1; i++) {
      vec3 y = taa_rgb_to_ycocg(texelFetch(current_tx, clamp(px + ivec2(i, j), ivec2(0), size - 1), 0).rgb);
      lo = min(lo, y);
      hi = max(hi, y);
    }
  }
  vec4 hist = texture(history_tx, prev_uv);
  vec3 h = taa_clip_to_aabb(taa_rgb_to_ycocg(hist.rgb), lo, hi);
  vec3 y = mix(h, taa_rgb_to_ycocg(cur.rgb), u_alpha);
  out_color = vec4(taa_ycocg_to_rgb(y), mix(hist.a, cur.a, u_alpha));
}
