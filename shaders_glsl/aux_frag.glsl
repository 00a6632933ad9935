/* Render passes beside Combined, Cycles' conventions: Depth = distance along the view axis (1e10
 * where nothing is hit), Normal = world-space normal, DiffCol = diffuse colour
 * base_color x (1 - metallic) x (1 - the dielectric layer's reflectance at n.v): the weight of the
 * diffuse lobe in brdf_lib.glsl, as Cycles folds its specular layer's albedo into this pass. */
#include "gbuffer_lib.glsl"
#include "brdf_lib.glsl"
#include "frame_lib.glsl"

void main()
{
  ivec2 px = ivec2(gl_FragCoord.xy);
  float depth = texelFetch(depth_tx, px, 0).r;
  vec4 gb2 = texelFetch(gb2_tx, px, 0);
  if (depth >= 1.0 || gb2.a < 0.5) {
    out_depth = vec4(1e10, 0.0, 0.0, 1.0);
    out_normal = vec4(0.0);
    out_albedo = vec4(0.0);
    return;
  }
  vec3 view_p = frame_view_point(uv, depth);
  out_depth = vec4(-view_p.z, 0.0, 0.0, 1.0);
  vec4 gb0 = texelFetch(gb0_tx, px, 0);
  vec4 gb1 = texelFetch(gb1_tx, px, 0);
  vec3 n = gbuf_decode_normal(gb1.xy);
  out_normal = vec4(n, 1.0);
  vec3 v_view = frame_data.flags.z != 0 ? vec3(0.0, 0.0, 1.0) : normalize(-view_p);
  float n_v = saturate(dot(mat3(frame_data.view) * n, v_view));
  vec3 coat = brdf_layer_albedo(vec3(gb1.w), gb1.z, n_v);
  out_albedo = vec4(gb0.rgb * (1.0 - gb0.a) * (1.0 - coat), 1.0);
}
