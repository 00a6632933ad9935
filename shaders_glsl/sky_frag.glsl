/* The sky pass: the Firmament sky (sky_lib.glsl, the twin of core.sky.sky_radiance) on every
 * pixel where nothing was drawn, over the deferred pass's background. */
#include "sky_lib.glsl"
#include "frame_lib.glsl"

void main()
{
  ivec2 px = ivec2(gl_FragCoord.xy);
  if (texelFetch(depth_tx, px, 0).r < 1.0) {
    discard;
  }
  out_color = vec4(firmament_sky(frame_ray(frame_view_point(uv, 1.0)), true), 1.0);
}
