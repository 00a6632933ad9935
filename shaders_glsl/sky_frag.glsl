/* The sky pass: the Firmament sky (sky_lib.glsl, the twin of core.sky.sky_radiance) on every
 * pixel where nothing was drawn, over the deferred pass's background, seen through the clouds'
 * dome (cloud_dome_lib.glsl: sky x T + in-scatter; a clear dome without clouds). */
#include "sky_lib.glsl"
#include "frame_lib.glsl"
#include "cloud_dome_lib.glsl"

void main()
{
  ivec2 px = ivec2(gl_FragCoord.xy);
  if (texelFetch(depth_tx, px, 0).r < 1.0) {
    discard;
  }
  vec3 ray = frame_ray(frame_view_point(uv, 1.0));
  out_color = vec4(cloud_composite(ray, firmament_sky(ray, true)), 1.0);
}
