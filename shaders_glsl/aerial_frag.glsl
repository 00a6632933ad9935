/* The aerial-perspective pass: every drawn pixel composited with the talk's Beer's-law
 * transmittance and LUT in-scatter (sky_lut_lib.glsl aerial_perspective, the twin of
 * core.aerial.aerial_perspective_slice) of its distance from the camera, the frame's two haziness
 * slices mixed like the sky's, mixed towards the overcast deck's in-scatter by the overcast amount
 * (core.aerial.weather_inscatter), times the exposure; the sky pixels are copied. */
#include "sky_lut_lib.glsl"
#include "frame_lib.glsl"

void main()
{
  ivec2 px = ivec2(gl_FragCoord.xy);
  vec4 c = texelFetch(hdr_tx, px, 0);
  float depth = texelFetch(depth_tx, px, 0).r;
  if (depth >= 1.0) {
    out_color = c;
    return;
  }
  vec3 p = frame_world_point(frame_view_point(uv, depth));
  vec3 to_p = p - frame_data.cam_pos.xyz;
  float dist = length(to_p);
  vec3 dir = dist > 0.0 ? to_p / dist : vec3(0.0, 1.0, 0.0);
  vec3 sun = sky_data.sun_dir.xyz;
  int k0 = int(sky_data.slices.x + 0.5) / SKY_VIEW_COUNT;
  int k1 = int(sky_data.slices.y + 0.5) / SKY_VIEW_COUNT;
  float t = sky_data.slices.z;
  vec3 t0, t1;
  vec3 in0 = aerial_perspective(dist, dir, sun, k0, ap_table, lut_r, lut_m, vec3(1.0), t0);
  vec3 in1 = aerial_perspective(dist, dir, sun, k1, ap_table, lut_r, lut_m, vec3(1.0), t1);
  vec3 transmittance = mix(t0, t1, t);
  /* under the overcast deck the air is lit from everywhere: core.aerial.weather_inscatter */
  vec3 deck = (1.0 - transmittance) * (0.5 * ((2.0 / 3.0) * sky_data.overcast_zenith.rgb + sky_data.overcast_ground.rgb));
  vec3 inscatter = mix(mix(in0, in1, t), deck, sky_data.moon_lit.w) * sky_data.moon_shine.w;  /* exposed */
  out_color = vec4(c.rgb * transmittance + inscatter, c.a);
}
