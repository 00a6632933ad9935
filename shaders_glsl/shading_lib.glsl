/* Shading of one surface point by every light that reaches it: the suns (light rows
 * 0 .. suns - 1, the first one shadowed by the cascades when frame_data.flags.y != 0), the
 * clustered local lights (with their shadow-atlas tiles), and the world: diffuse irradiance from the
 * baked probe grids over the sky's order-3 SH (probe_lib.glsl), a split-sum specular from the
 * sky environment in the reflection direction, occluded inside the grids (world_reflection).
 * Shared by the deferred and the forward pass; the resources are declared once in Python (the
 * LIGHTING group of addon/engine/resources.py):
 *   storage  lights_buf, ies_buf (lights_lib), cluster_grid_buf, cluster_items_buf (clusters_lib),
 *            shadow_buf (shadows_lib), sky_sh_buf (9 vec4: the world's radiance SH, core/sh.py
 *            conventions), cloud_shadow_buf (1 vec4: the clouds' ground shadow map's centre xy,
 *            1 / its width, 1 when there are clouds)
 *   samplers sun_atlas, local_atlas, dfg_lut (brdf_lib), env_atlas (the prefiltered sky,
 *            env_map_lib: the specular world when frame_data.flags2.y != 0, else the SH),
 *            cloud_shadow_tx (the clouds' ground shadow map, T; passes/clouds.py)
 * Every sun is dimmed by the clouds' shadow (cloud_ground_shadow).
 *   uniform  frame_data (frame_data_lib.glsl) */
#ifndef SHADING_LIB_GLSL
#define SHADING_LIB_GLSL

#include "brdf_lib.glsl"
#include "lights_lib.glsl"
#include "clusters_lib.glsl"
#include "shadows_lib.glsl"
#include "sh_lib.glsl"
#include "probe_lib.glsl"
#include "env_map_lib.glsl"
#include "reflection_probe_lib.glsl"

/* the world's radiance SH */
void sky_sh_coeffs(out vec3 c[9])
{
  for (int k = 0; k < 9; k++) {
    c[k] = sky_sh_buf[k].rgb;
  }
}

/* The clouds' shadow at p for a sun along l (core.cloud_etm.shadow_map_lookup, its twin): the
 * ground shadow map where the light ray through p meets the ground, bilinear, clamped. */
float cloud_ground_shadow(vec3 p, vec3 l)
{
  vec4 m = cloud_shadow_buf[0];
  if (m.w <= 0.0 || l.z <= 1e-3) {
    return 1.0;
  }
  int s = textureSize(cloud_shadow_tx, 0).x;
  vec2 q = p.xy - l.xy * (max(p.z, 0.0) / l.z);
  vec2 f = ((q - m.xy) * m.z + 0.5) * float(s) - 0.5;
  vec2 i0f = floor(f);
  vec2 w = f - i0f;
  ivec2 a = clamp(ivec2(i0f), ivec2(0), ivec2(s - 1));
  ivec2 b = clamp(ivec2(i0f) + 1, ivec2(0), ivec2(s - 1));
  float c00 = texelFetch(cloud_shadow_tx, ivec2(a.x, a.y), 0).r;
  float c10 = texelFetch(cloud_shadow_tx, ivec2(b.x, a.y), 0).r;
  float c01 = texelFetch(cloud_shadow_tx, ivec2(a.x, b.y), 0).r;
  float c11 = texelFetch(cloud_shadow_tx, ivec2(b.x, b.y), 0).r;
  return mix(mix(c00, c10, w.x), mix(c01, c11, w.x), w.y);
}

/* The world's diffuse irradiance at p for the normal n: the baked probe grids covering p blended
 * over the sky's SH (probe_lib.glsl, the talk's w_1 C_1 + ... + (1 - sum w) K); the sky alone
 * outside every grid. */
vec3 world_irradiance(vec3 p, vec3 n)
{
  vec3 c[9];
  sky_sh_coeffs(c);
  float covered;
  return max(probe_irradiance(c, p, n, covered), vec3(0.0));
}

/* The world's radiance reflected along r at p (normal n) for a GGX roughness: inside the
 * reflection probes' boxes their relit, box-projected reflection (reflection_probe_lib.glsl, the
 * live sky where their mask sees it); elsewhere the prefiltered sky environment (or the sky's SH
 * without it), occluded inside the probe grids by the ratio of the probes' irradiance around r to
 * the open sky's (what of the sky a probe sees in that direction). */
vec3 world_reflection(vec3 p, vec3 n, vec3 r, float roughness)
{
  vec3 c[9];
  sky_sh_coeffs(c);
  vec3 sky = frame_data.flags2.y != 0 ? env_radiance(env_atlas, r, roughness) * frame_data.cam_pos.w :
                                       max(sh9_radiance_of(c, r), vec3(0.0));
  vec3 fallback = sky;
  if (probe_grid_count() > 0) {
    float covered;
    vec3 e_probe = probe_irradiance(c, p, r, covered);
    if (covered > 0.0) {
      float open = luminance(max(sh9_irradiance_of(c, r), vec3(0.0)));
      fallback *= open > 0.0 ? saturate(luminance(max(e_probe, vec3(0.0))) / open) : 1.0;
    }
  }
  if (refl_probe_count() == 0) {
    return fallback;
  }
  float refl_covered;
  return reflection_probes(p, r, roughness, sky, fallback, refl_covered);
}

/* The first sun's visibility through its cascades at p, normal n (zero for a point in a volume,
 * the fog's froxels), view depth `view_depth`; 1 beyond the last cascade. Thin walls (issue 13): the
 * biases in metres of the cascade's texel, not a fixed window depth (the cascade's depth range is
 * its sphere plus a 200 m caster margin, so 0.0005 of it was ~0.1 m: an occluder closer than that
 * in front of a surface let light through). Normal offset by the slope (a surface facing the sun
 * needs little), depth bias half a texel, converted by the cascade's depth scale (the z row of its
 * orthographic matrix). */
float sun_shadow_visibility(vec3 p, vec3 n, vec3 to_light, float view_depth)
{
  int c = shadow_cascade(view_depth, frame_data.splits);
  if (c < 0) {
    return 1.0;
  }
  float texel = frame_data.cascade_texel[c];
  float ndl = saturate(dot(n, to_light));
  float off = texel * (0.25 + 1.5 * sqrt(1.0 - ndl * ndl));
  mat4 sm = shadow_matrix(c);
  float window_per_m = 0.5 * length(vec3(sm[0][2], sm[1][2], sm[2][2]));
  return shadow_tile_visibility(sun_atlas, c, p + n * off, 0.5 * texel * window_per_m);
}

/* The first sun's visibility at a point in the air (the fog's froxels): no normal offset, one
 * bilinear tap (shadow_tile_visibility_bilinear) with half a texel of depth bias. */
float sun_shadow_visibility_air(vec3 p, float view_depth)
{
  int c = shadow_cascade(view_depth, frame_data.splits);
  if (c < 0) {
    return 1.0;
  }
  mat4 sm = shadow_matrix(c);
  float window_per_m = 0.5 * length(vec3(sm[0][2], sm[1][2], sm[2][2]));
  return shadow_tile_visibility_bilinear(sun_atlas, c, p, 0.5 * frame_data.cascade_texel[c] * window_per_m);
}

/* Lit radiance at p (world) with normal n, to the viewer along v, at view depth `view_depth`
 * and window position `frag_xy` (which cluster). */
vec3 shade_surface(vec3 p, vec3 n, vec3 v, float view_depth, vec2 frag_xy, BrdfMaterial m)
{
  vec3 color = vec3(0.0);
  for (int i = 0; i < frame_data.flags.x; i++) {
    Light l = light_fetch(i);
    vec3 to_light;
    float dist;
    vec3 e = light_irradiance(l, p, to_light, dist);
    float vis = (i == 0 && frame_data.flags.y != 0) ? sun_shadow_visibility(p, n, to_light, view_depth) : 1.0;
    vis *= cloud_ground_shadow(p, to_light);
    color += brdf_shade(n, v, to_light, e, m) * vis;
  }
  ivec2 ct = cluster_texel(frag_xy, view_depth + frame_data.depth_params.w, frame_data.cluster,
                           frame_data.depth_params);
  ivec2 range = cluster_range(ct, frame_data.cluster);
  for (int k = 0; k < range.y; k++) {
    Light l = light_fetch(cluster_item(range.x + k));
    vec3 to_light;
    float dist;
    vec3 e = light_irradiance(l, p, to_light, dist);
    if (all(equal(e, vec3(0.0))) || dot(n, to_light) <= 0.0) {   /* a negative lamp subtracts */
      continue;
    }
    float vis = 1.0;
    if (l.shadow_tile >= 0) {
      int row = l.shadow_tile + (l.kind == LIGHT_POINT ? shadow_cube_face(-to_light) : 0);
      vis = shadow_tile_visibility(local_atlas, row, p + n * (dist * l.shadow_bias), 0.0);
    }
    color += brdf_shade(n, v, to_light, e, m) * vis;
  }
  /* the world (no occlusion yet: later issues add probes and AO) */
  float n_v = saturate(dot(n, v));
  vec3 f0 = mix(m.f0_dielectric, m.base_color, m.metallic);
  vec2 ab = brdf_env(m.roughness, n_v);
  vec3 coat = brdf_layer_albedo(m.f0_dielectric, m.roughness, n_v) *
              brdf_ms_compensation(m.f0_dielectric, m.roughness, n_v, m.multiscatter);
  vec3 diffuse = m.base_color * (1.0 - m.metallic) * (1.0 - m.transmission) * (1.0 - coat);
  vec3 r = reflect(-v, n);
  vec3 irradiance = world_irradiance(p, n);
  vec3 reflected = world_reflection(p, n, r, m.roughness);
  /* screen-space terms of the deferred pass (1 / none in the forward pass) */
#ifdef SHADING_AO_TX         /* HOOK(ao): SSAO x AO spheres, the indirect light's occlusion (passes/ao.py) */
  float ao = texelFetch(SHADING_AO_TX, ivec2(frag_xy), 0).r;
#else
  float ao = 1.0;
#endif
#ifdef SHADING_SSR
  vec4 ssr = SHADING_SSR;    /* HOOK(ssr): screen-space reflection, rgb radiance, a its weight */
#else
  vec4 ssr = vec4(0.0);
#endif
  irradiance *= ao;
  reflected = mix(reflected, ssr.rgb, ssr.a);
  color += diffuse * irradiance * M_1_PI +
           (f0 * ab.x + brdf_f90(f0) * ab.y) * brdf_ms_compensation(f0, m.roughness, n_v, m.multiscatter) * reflected;
  return color;
}

/* Number of local lights listed in the cluster of a pixel (the debug view). */
int shading_cluster_count(float view_depth, vec2 frag_xy)
{
  ivec2 ct = cluster_texel(frag_xy, view_depth + frame_data.depth_params.w, frame_data.cluster,
                           frame_data.depth_params);
  return cluster_range(ct, frame_data.cluster).y;
}

#endif /* SHADING_LIB_GLSL */
