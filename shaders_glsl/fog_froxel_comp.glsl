/* Fog pass, stage 1 (passes/fog.py): every froxel of the view-aligned grid (core.fog.FroxelGrid:
 * x, y over the screen, slice z over view depth) gets its extinction and the light it scatters
 * towards the eye per metre: FOG_ALBEDO sigma_t (sum over the suns of E vis phase + the world's mean
 * radiance), at the froxel's centre, per metre of view depth (the ray's stretch folded in). vis: the first sun through the cascaded shadow maps (the
 * light shafts), every sun through the clouds' ground shadow. Out: froxel_img (rgb in-scatter,
 * a sigma_t). The local lights of the froxel centre's cluster (shading_lib's lists) add theirs, each
 * dimmed by the fog between the lamp and the froxel (fog_height_optical_depth) and shadowed by its
 * shadow-atlas tile. Push constants: u_fog (density, falloff, base height, anisotropy), u_grid (near,
 * far, distribution, slices), u_albedo, u_view (target width, height in pixels: the cluster tiles),
 * u_noise (core.fog.FogParams.noise_uniform: the density's noise, blown by the ground wind; sampler
 * fog_noise, the clouds' noise texture). The user's fog volumes (sampler fog_boxes: core.fog.pack_volumes'
 * rows, u_view.z of them) add their extinction and their colour's scattering with their own phase,
 * and shade the light that reaches the froxel through them (their full density along the way).
 * Temporal: the grid (x, y) and the sample within the slice are jittered per frame (block
 * fog_history: FogHistory); while the camera moves the value is blended over the history (sampler
 * fog_history_tx, the previous frame's froxels) where this sample's point lay in that frame. */
#include "shading_lib.glsl"
#include "frame_lib.glsl"
#include "fog_lib.glsl"

/* the world point at view depth d on the camera ray through uv (perspective or orthographic) */
vec3 fog_froxel_point(vec2 uv, float d)
{
  vec3 a = frame_view_point(uv, 0.0);
  vec3 b = frame_view_point(uv, 1.0);
  float t = (d + a.z) / (a.z - b.z);
  return frame_world_point(mix(a, b, t));
}

/* sub-point q (0..7) of froxel id: the 2 x 2 x 2 points a quarter of the froxel from its centre
 * (in screen x, y and slice), with the grid's offset of this frame in x, y and half the slice's
 * jitter (so over the frames they sweep the slice), its view depth dq */
vec3 fog_sub_point(ivec3 id, ivec3 size, int q, out float dq)
{
  vec3 o = vec3(float(q & 1), float((q >> 1) & 1), float((q >> 2) & 1)) * 0.5 - 0.25 + vec3(1.0, 1.0, 0.5) * fog_history.jitter.xyz;
  vec2 uq = (vec2(id.xy) + 0.5 + o.xy) / vec2(size.xy);
  dq = fog_depth_of_slice(float(id.z) + 0.5 + o.z, u_grid.x, u_grid.y, u_grid.z, u_grid.w);
  return fog_froxel_point(uq, dq);
}

void main()
{
  ivec3 id = ivec3(gl_GlobalInvocationID);
  ivec3 size = imageSize(froxel_img);
  if (any(greaterThanEqual(id, size))) {
    return;
  }
  /* this frame's sample: the froxel's centre moved by the jitter (core.fog.froxel_jitter: the grid
   * in x, y, where the apply stage looks it up; the sample point within the slice) */
  vec3 jit = fog_history.jitter.xyz;
  vec2 uv = (vec2(id.xy) + 0.5 + jit.xy) / vec2(size.xy);
  float d = fog_depth_of_slice(float(id.z) + 0.5 + jit.z, u_grid.x, u_grid.y, u_grid.z, u_grid.w);
  vec3 p = fog_froxel_point(uv, d);
  vec3 ray = normalize(p - frame_data.cam_pos.xyz);
  if (frame_data.flags.z != 0) {
    ray = -normalize(frame_data.inv_view[2].xyz);
  }
  /* the weather's height fog (albedo u_albedo, anisotropy u_fog.w) and the fog volumes' boxes
   * (their own colour and anisotropy): each scatters the same light with its own phase */
  float fog_t = fog_height_extinction(p.z, u_fog.x, u_fog.y, u_fog.z) *
                fog_noise_factor(fog_noise, FOG_NOISE_N, p, u_noise);
  int n_vol = int(u_view.z);
  float vol_t = 0.0;
  vec3 vol_s = vec3(0.0);
  float vol_g = 0.0;
  if (n_vol > 0) {
    fog_volume_media(fog_boxes, n_vol, p, vol_t, vol_s, vol_g);
  }
  float sigma_t = fog_t + vol_t;
  bool in_box = vol_t > 0.0;   /* the boxes' phase only where a box has fog (vol_s is 0 elsewhere) */
  vec3 light = vec3(0.0);      /* E vis phase, the height fog's phase */
  vec3 light_v = vec3(0.0);    /* the same with the boxes' phase */
  for (int i = 0; i < frame_data.flags.x; i++) {
    Light l = light_fetch(i);
    vec3 to_light;
    float dist;
    vec3 e = light_irradiance(l, p, to_light, dist);
    float vis = 1.0;
    if (i == 0 && frame_data.flags.y != 0) {
      /* the talk's "blurred shadow that makes light shafts": the lit share of the froxel, from the
       * cascades at its 2 x 2 x 2 sub-points (the centre alone draws a shaft's edge in steps) */
      vis = 0.0;
      for (int q = 0; q < 8; q++) {
        float dq;
        vec3 pq = fog_sub_point(id, size, q, dq);
        vis += sun_shadow_visibility_air(pq, dq);
      }
      vis *= 0.125;
    }
    vis *= cloud_ground_shadow(p, to_light);
    if (n_vol > 0) {
      vis *= exp(-fog_volume_optical_depth(fog_boxes, n_vol, p, to_light, 1e30));   /* the boxes' own shade */
    }
    float c = dot(to_light, ray);
    light += e * vis * fog_phase_hg(c, u_fog.w);
    if (in_box) {
      light_v += e * vis * fog_phase_hg(c, vol_g);
    }
  }
  /* the local lights listed in the cluster of the froxel's centre, averaged over 2 x 2 x 2 points
   * spread through the froxel: a lamp's light is concentrated (1 / d^2 near it, a spot's cone edge),
   * and the centre alone misses a cone that crosses part of a froxel */
  ivec2 ct = cluster_texel(uv * u_view.xy, d + frame_data.depth_params.w, frame_data.cluster, frame_data.depth_params);
  ivec2 range = cluster_range(ct, frame_data.cluster);
  if (range.y > 0) {
    vec3 local = vec3(0.0);
    vec3 local_v = vec3(0.0);
    for (int q = 0; q < 8; q++) {
      float dq;
      vec3 pq = fog_sub_point(id, size, q, dq);
      vec3 rq = frame_data.flags.z != 0 ? ray : normalize(pq - frame_data.cam_pos.xyz);
      for (int k = 0; k < range.y; k++) {
        Light l = light_fetch(cluster_item(range.x + k));
        vec3 to_light;
        float dist;
        vec3 e = light_irradiance(l, pq, to_light, dist);
        if (all(equal(e, vec3(0.0)))) {
          continue;
        }
        float vis = exp(-fog_height_optical_depth(pq, l.position, u_fog.x, u_fog.y, u_fog.z));
        if (n_vol > 0) {
          vis *= exp(-fog_volume_optical_depth(fog_boxes, n_vol, pq, to_light, dist));
        }
        if (l.shadow_tile >= 0) {
          int row = l.shadow_tile + (l.kind == LIGHT_POINT ? shadow_cube_face(-to_light) : 0);
          vis *= shadow_tile_visibility_bilinear(local_atlas, row, pq + to_light * (dist * l.shadow_bias), 0.0);
        }
        float c = dot(to_light, rq);
        local += e * vis * fog_phase_hg(c, u_fog.w);
        if (in_box) {
          local_v += e * vis * fog_phase_hg(c, vol_g);
        }
      }
    }
    light += local * 0.125;
    light_v += local_v * 0.125;
  }
  /* the world's mean radiance around p (probe grids over the sky): (E(up) + E(down)) / (2 pi) */
  vec3 ambient = (world_irradiance(p, vec3(0.0, 0.0, 1.0)) + world_irradiance(p, vec3(0.0, 0.0, -1.0))) / (2.0 * FOG_PI);
  vec3 scatter = u_albedo * fog_t * (light + ambient) + vol_s * (light_v + ambient);
  /* per metre of VIEW DEPTH (the slices' unit): a perspective ray runs |p - eye| / d metres per
   * metre of depth, so the column integrates along the ray itself */
  float stretch = frame_data.flags.z != 0 ? 1.0 : length(p - frame_data.cam_pos.xyz) / max(d, 1e-6);
  vec4 value = vec4(scatter * stretch, sigma_t * stretch);
  /* while the camera moves, blended over the history (Wronski 2014): this sample's point found in
   * the previous frame's grid (moved by that frame's offset) */
  float alpha = fog_history.jitter.w;
  if (alpha < 1.0) {
    vec4 clip = fog_history.prev_from_view * (frame_data.view * vec4(p, 1.0));
    if (clip.w > 0.0) {
      vec3 ndc = clip.xyz / clip.w;
      float prev_d = fog_history.depth.x != 0.0 ? -(ndc.z - fog_history.depth.z) / fog_history.depth.y : clip.w;
      vec2 hxy = ndc.xy * 0.5 + 0.5 - fog_history.prev_jitter.xy / vec2(size.xy);
      vec3 h = vec3(hxy, fog_slice_of_depth(prev_d, u_grid.x, u_grid.y, u_grid.z, u_grid.w) / u_grid.w);
      if (all(greaterThanEqual(h, vec3(0.0))) && all(lessThanEqual(h, vec3(1.0))) && prev_d <= u_grid.y) {
        value = mix(texture(fog_history_tx, h), value, alpha);
      }
    }
  }
  imageStore(froxel_img, id, value);
}
