/* The deferred lighting pass: G-buffer + depth -> lit HDR radiance (and the debug views). */
#include "gbuffer_lib.glsl"
/* the screen-space reflections at the pixel (passes/ssr.py: rgb radiance, a its weight) */
#define SHADING_SSR texelFetch(ssr_tx, ivec2(frag_xy), 0)
#include "shading_lib.glsl"
#include "frame_lib.glsl"

vec3 debug_heat(float x)
{
  /* 0 lights: dark blue, then blue -> green -> yellow -> red at DEBUG_MAX_LIGHTS */
  x = saturate(x);
  return clamp(vec3(4.0 * x - 2.0, 2.0 - abs(4.0 * x - 2.0), 2.0 - 4.0 * x), 0.0, 1.0);
}

void main()
{
  ivec2 px = ivec2(gl_FragCoord.xy);
  float depth = texelFetch(depth_tx, px, 0).r;
  vec4 gb2 = texelFetch(gb2_tx, px, 0);
  vec3 view_p = frame_view_point(uv, depth);
  if (depth >= 1.0 || gb2.a < 0.5) {
    vec3 dir = frame_ray(view_p);
    vec3 c[9];
    sky_sh_coeffs(c);
    out_color = frame_data.flags2.x != 0 ? vec4(0.0) : vec4(max(sh9_radiance_of(c, dir), vec3(0.0)), 1.0);
    if (frame_data.flags.w == 1) {
      out_color = vec4(0.0, 0.0, 0.1, 1.0);
    }
    return;
  }
  vec4 gb0 = texelFetch(gb0_tx, px, 0);
  vec4 gb1 = texelFetch(gb1_tx, px, 0);
  vec3 p = frame_world_point(view_p);
  vec3 n = gbuf_decode_normal(gb1.xy);
  vec3 v = frame_to_viewer(p);
  float view_depth = -view_p.z;
  BrdfMaterial m;
  m.base_color = gb0.rgb;
  m.metallic = gb0.a;
  m.roughness = gb1.z;
  m.f0_dielectric = vec3(gb1.w);
  m.transmission = 0.0;
  m.multiscatter = gb2.a > 1.5 ? 1.0 : 0.0;     /* GBUF_FLAG_LIT_MULTISCATTER */
  vec3 c = shade_surface(p, n, v, view_depth, gl_FragCoord.xy, m) + gb2.rgb;
  if (frame_data.flags.w == 1) {
    float count = float(shading_cluster_count(view_depth, gl_FragCoord.xy));
    c = mix(debug_heat(count / float(DEBUG_MAX_LIGHTS)), vec3(luminance(c)), 0.25);
    if (count == 0.0) {
      c = vec3(0.0, 0.0, 0.1) + 0.25 * vec3(luminance(c));
    }
  }
  else if (frame_data.flags.w == 4) {
    c = vec3(texelFetch(ao_tx, px, 0).r);      /* the AO pass's visibility (SSAO x AO spheres) */
  }
  else if (frame_data.flags.w == 5) {
    /* a white diffuse surface lit by the world alone: the probe grids over the sky, with the AO */
    c = world_irradiance(p, n) * texelFetch(ao_tx, px, 0).r * M_1_PI;
  }
  else if (frame_data.flags.w == 2) {
    int cascade = shadow_cascade(view_depth, frame_data.splits);
    vec3 tint = cascade == 0 ? vec3(1, 0.3, 0.3) : cascade == 1 ? vec3(0.3, 1, 0.3) :
                cascade == 2 ? vec3(0.3, 0.3, 1) : cascade == 3 ? vec3(1, 1, 0.3) : vec3(0.5);
    c = tint * (0.2 + luminance(c));
  }
  else if (frame_data.flags.w == 3) {
    /* SSR hit mask: green by the reflection's weight, red where a smooth surface's ray missed */
    float w = texelFetch(ssr_tx, px, 0).a;
    c = 0.15 * vec3(luminance(c)) + (w > 0.0 ? vec3(0.0, w, 0.0) : (m.roughness < 0.65 ? vec3(0.6, 0.0, 0.0) : vec3(0.0)));
  }
  /* a non-finite result (an overflowing lamp or material) is dropped, as Cycles drops it */
  out_color = vec4((any(isnan(c)) || any(isinf(c))) ? vec3(0.0) : c, 1.0);
}
