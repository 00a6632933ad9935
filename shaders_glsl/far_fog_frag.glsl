/* The far-fog pass (passes/far_fog.py): every pixel, the sky through the fog up to its end distance,
 * as colour T + L_c (1 - T) with T = exp(-tau) (far_fog_lib.glsl, core.far_fog.apply).
 * Push constants: u_ff0, u_ff1 (far_fog_lib; u_ff1.w 1: the clip end cuts the fog, the sky is left
 * without it), u_ff_colour (L_c rgb, exposed). */
#include "frame_lib.glsl"
#include "far_fog_lib.glsl"

void main()
{
  ivec2 px = ivec2(gl_FragCoord.xy);
  vec4 c = texelFetch(hdr_tx, px, 0);
  float depth = texelFetch(depth_tx, px, 0).r;
  bool sky = depth >= 1.0;
  if (sky && u_ff1.w > 0.5) {      /* the clip end is nearer than the fog's end: Cycles' sky, unfogged */
    out_color = c;
    return;
  }
  vec3 p = frame_world_point(frame_view_point(uv, sky ? 1.0 : depth));
  vec3 eye = frame_data.flags.z != 0 ? frame_world_point(frame_view_point(uv, 0.0)) : frame_data.cam_pos.xyz;
  vec3 to_p = p - eye;
  float dist = length(to_p);
  vec3 dir = dist > 0.0 ? to_p / dist : vec3(1.0, 0.0, 0.0);
  float tau = far_fog_optical_depth(eye.z, dir, sky ? 1e30 : dist, u_ff0, u_ff1);
  float t = exp(-tau);
  out_color = vec4(c.rgb * t + u_ff_colour.rgb * (1.0 - t), c.a);
}
