/* SSR, step 2 of 2: the roughness-aware bilateral filter (the talk's "roughness-based bilateral
 * blur"; core.ssr.resolve, its twin): each pixel averages the traced samples on a 5 x 5 grid of
 * taps whose spacing follows the GGX lobe's footprint at the hit (ssr_footprint_px: 0 for a
 * mirror), weighted by a Gaussian, depth and normal similarity. rgb is the mean radiance of the
 * hits, a the mean hit weight. Resources (passes/ssr.py SSR_RESOLVE_DESC): trace_tx, hit_tx,
 * gb1_tx, depth_tx (ssr_lib), ssr_data. */
#include "gbuffer_lib.glsl"
#include "ssr_lib.glsl"

void main()
{
  ivec2 px = ivec2(gl_FragCoord.xy);
  vec4 own_hit = texelFetch(hit_tx, px, 0);
  float vd = own_hit.y;
  out_color = vec4(0.0);
  if (vd >= 1e29) {
    return;
  }
  vec4 gb1 = texelFetch(gb1_tx, px, 0);
  vec3 n = gbuf_decode_normal(gb1.xy);
  float radius = ssr_footprint_px(gb1.z, own_hit.x, vd, ssr_data.params.z, ssr_data.flags.z != 0);
  ivec2 last = textureSize(trace_tx, 0) - 1;
  vec3 acc = vec3(0.0);
  float acc_a = 0.0, acc_w = 0.0;
  for (int j = -2; j <= 2; j++) {
    for (int i = -2; i <= 2; i++) {
      ivec2 q = clamp(ivec2(floor(gl_FragCoord.xy + vec2(float(i), float(j)) * (0.5 * radius))), ivec2(0), last);
      vec4 s = texelFetch(trace_tx, q, 0);
      float qvd = texelFetch(hit_tx, q, 0).y;
      float dz = abs(qvd - vd) / max(0.05 * vd, 1e-3);
      float nn = max(dot(gbuf_decode_normal(texelFetch(gb1_tx, q, 0).xy), n), 0.0);
      float nn2 = nn * nn;
      float nn4 = nn2 * nn2;
      float wt = exp(-0.5 * float(i * i + j * j) / 2.0) * exp(-dz) * (nn4 * nn4);
      wt = (isnan(wt) || isinf(wt)) ? 0.0 : wt;
      acc += (wt * s.a) * s.rgb;
      acc_a += wt * s.a;
      acc_w += wt;
    }
  }
  vec3 rgb = acc_a > 0.0 ? acc / acc_a : vec3(0.0);
  float a = acc_w > 0.0 ? acc_a / acc_w : 0.0;
  out_color = vec4(rgb, a);
}
