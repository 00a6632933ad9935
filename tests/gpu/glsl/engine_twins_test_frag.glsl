/* Test harness for the engine's GLSL twins: output texel x evaluates case x, whose inputs are the
 * vec4 texels (x, 0..7) of `inputs`. u_mode picks the function under test. */
#include "brdf_lib.glsl"
#include "lights_lib.glsl"
#include "gbuffer_lib.glsl"
#include "clusters_lib.glsl"
#include "taa_lib.glsl"

vec4 in_(int row)
{
  return texelFetch(inputs, ivec2(int(gl_FragCoord.x), row), 0);
}

void main()
{
  vec4 r = vec4(0.0);
  if (u_mode == 0) {            /* brdf_eval(n, v, l, material) */
    BrdfMaterial m;
    m.base_color = in_(3).rgb;
    m.metallic = in_(3).a;
    m.roughness = in_(4).x;
    m.f0_dielectric = in_(5).rgb;
    m.transmission = in_(4).y;
    m.multiscatter = in_(4).z;
    r = vec4(brdf_eval(in_(0).xyz, in_(1).xyz, in_(2).xyz, m), 0.0);
  }
  else if (u_mode == 1) {       /* light_irradiance for light row in_(0).w at point in_(0).xyz */
    Light l = light_fetch(int(in_(0).w + 0.5));
    vec3 to_light;
    float dist;
    vec3 e = light_irradiance(l, in_(0).xyz, to_light, dist);
    r = vec4(e, dot(to_light, in_(1).xyz));
  }
  else if (u_mode == 2) {       /* octahedral normal round trip */
    vec3 n = in_(0).xyz;
    vec2 e = gbuf_encode_normal(n);
    r = vec4(e, gbuf_decode_normal(e).xy);
  }
  else if (u_mode == 3) {       /* cluster_texel(frag_xy, depth) */
    ivec2 t = cluster_texel(in_(0).xy, in_(0).z, u_cluster, u_depth_params);
    r = vec4(float(t.x), float(t.y), 0.0, 0.0);
  }
  else if (u_mode == 4) {       /* light_ies lookup of the table at row 0 */
    r = vec4(light_ies(0, normalize(in_(0).xyz)), 0.0, 0.0, 0.0);
  }
  else if (u_mode == 5) {       /* TAA: clip history in_(0) to the box [in_(1), in_(2)] in YCoCg */
    r = vec4(taa_clip_to_aabb(in_(0).rgb, in_(1).rgb, in_(2).rgb), 0.0);
  }
  else if (u_mode == 6) {
    r = vec4(taa_rgb_to_ycocg(in_(0).rgb), 0.0);
  }
  out_color = r;
}
