/* The sky pass: the Firmament sky (sky_lib.glsl, the twin of core.sky.sky_radiance) on every
 * pixel where nothing was drawn, over the deferred pass's background. */
#include "sky_lib.glsl"

void main()
{
  ivec2 px = ivec2(gl_FragCoord.xy);
  if (texelFetch(depth_tx, px, 0).r < 1.0) {
    discard;
  }
  vec4 view_h = frame_data.inv_proj * vec4(uv * 2.0 - 1.0, 1.0, 1.0);
  vec3 view_p = view_h.xyz / view_h.w;
  mat4 inv_view = frame_data.inv_view;
  vec3 dir = frame_data.flags.z != 0 ? -normalize(inv_view[2].xyz) : normalize(mat3(inv_view) * view_p);
  out_color = vec4(firmament_sky(dir, true), 1.0);
}
