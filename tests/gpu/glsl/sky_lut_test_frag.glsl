/* Test-only: an equirectangular panorama of lut_sky (u_mode 0), or of aerial_perspective's
 * in-scatter (1) / transmittance (2) at u_distance. u -> azimuth 0..2pi clockwise from +Y,
 * v -> elevation -90..90 degrees. */
#include "sky_lut_lib.glsl"

void main()
{
  float az = uv.x * 2.0 * M_PI;
  float el = (uv.y - 0.5) * M_PI;
  vec3 dir = vec3(sin(az) * cos(el), cos(az) * cos(el), sin(el));
  if (u_mode == 0) {
    out_color = vec4(lut_sky(dir, u_sun_dir, u_haziness, lut_r, lut_m, lut_t, lut_aux), 1.0);
  }
  else {
    vec3 transmittance;
    vec3 ins = aerial_perspective(u_distance, dir, u_sun_dir, u_slice, ap_table, lut_r, lut_m, u_tint,
                                  transmittance);
    out_color = vec4(u_mode == 1 ? ins : transmittance, 1.0);
  }
}
