/* Firmament's sky for one frame, per view direction: the GLSL twin of core.sky.sky_radiance (and so
 * of the world node group), term for term: the LUT clear sky of the frame's two haziness slices
 * at the sun's column (clear_sky), the CIE overcast sky (overcast_sky) mixed by the overcast
 * amount, times the exposure; the night sky's glow (night_glow); for camera rays the
 * limb-darkened sun disk, the moon lit from the sun and the star map turned by sidereal time
 * (celestial). Resources: the sky_data uniform block (SkyData, engine_blocks_lib.glsl: the
 * SkyFrame's constants), samplers lut_r, lut_m, lut_t (core.sky_lut's tables) and star_map
 * (core.stars.star_map x STAR_MAP_SCALE). */
#ifndef SKY_LIB_GLSL
#define SKY_LIB_GLSL

#include "sky_lut_lib.glsl"
#include "celestial_lib.glsl"

#define SKY_DISK_EDGE_WIDTH_RAD 4.0e-4   /* core.sky.DISK_EDGE_WIDTH_RAD */
#define SKY_STAR_HORIZON_FADE 10.0       /* core.sky.STAR_HORIZON_FADE */
#define SKY_STAR_MAP_SCALE 1.0e4         /* core.sky.STAR_MAP_SCALE */

/* core.sky.clear_sky: two slices at table rows row0 / row1 + the view row, the sun's column */
vec3 sky_clear(vec3 v)
{
  if (v.z < 0.0) {
    return sky_data.ground.rgb;
  }
  float el = degrees(asin(clamp(v.z, -1.0, 1.0)));
  float cos_mu = clamp(dot(v, sky_data.sun_dir.xyz), -1.0, 1.0);
  float t = sqrt(clamp(el, 0.0, 90.0) / 90.0) * float(SKY_VIEW_COUNT - 1);
  float x = sky_data.slices.w;
  vec3 out_rgb = vec3(0.0);
  for (int s = 0; s < 2; s++) {
    float row = s == 0 ? sky_data.slices.x : sky_data.slices.y;
    float w = s == 0 ? 1.0 - sky_data.slices.z : sky_data.slices.z;
    float g = s == 0 ? sky_data.sun_dir.w : sky_data.ground.w;
    vec2 xy = vec2(x, row + t);
    out_rgb += w * (sky_fetch_bilinear(lut_r, xy) * phase_rayleigh(cos_mu) +
                    sky_fetch_bilinear(lut_m, xy) * phase_mie(cos_mu, g) +
                    sky_fetch_bilinear(lut_t, xy) * phase_mie(cos_mu, SKY_TWILIGHT_G));
  }
  return max(out_rgb, vec3(0.0));
}

/* core.sky.overcast_sky: Lzoc (1 + 2 sin(elevation)) / 3, the overcast ground below */
vec3 sky_overcast(vec3 v)
{
  if (v.z < 0.0) {
    return sky_data.overcast_ground.rgb;
  }
  return sky_data.overcast_zenith.rgb * (1.0 + 2.0 * clamp(v.z, 0.0, 1.0)) / 3.0;
}

/* core.sky.celestial: sun and moon disks and the stars, exposed (camera rays) */
vec3 sky_celestial(vec3 v)
{
  vec3 sun = sky_data.sun_dir.xyz;
  float sun_r = sky_data.sun_disk.w;
  float theta = angle_between(v, sun);
  float r = theta / sun_r;
  float mu = sqrt(max(1.0 - r * r, 0.0));
  vec3 c = sky_data.sun_disk.rgb * sun_limb_darkening(mu) * disk_coverage(theta, sun_r, SKY_DISK_EDGE_WIDTH_RAD);
  vec3 m = sky_data.moon_dir.xyz;
  float moon_r = sky_data.moon_dir.w;
  vec3 d = v - m;
  vec3 q = (d - dot(d, m) * m) / sin(moon_r);
  q /= max(length(q) / MOON_RIM_Q, 1.0);
  float mu_m = sqrt(max(1.0 - dot(q, q), 0.0));
  float mu0 = dot(q - mu_m * m, sun);
  float lit = max(mu0, 0.0) / max(mu0 + mu_m, 1e-6);
  c += (sky_data.moon_lit.rgb * lit + sky_data.moon_shine.rgb) *
       disk_coverage(angle_between(v, m), moon_r, SKY_DISK_EDGE_WIDTH_RAD);
  float star_scale = sky_data.overcast_zenith.w;
  if (star_scale > 0.0) {
    vec3 eq = mat3(sky_data.star_matrix) * v;
    c += star_scale * clamp(v.z * SKY_STAR_HORIZON_FADE, 0.0, 1.0) * star_map_sample(star_map, eq);
  }
  return c;
}

/* core.sky.night_glow: airglow and zodiacal light, every ray (zero without stars) */
vec3 sky_night_glow(vec3 v)
{
  float star_scale = sky_data.overcast_zenith.w;
  if (star_scale <= 0.0) {
    return vec3(0.0);
  }
  vec3 eq = mat3(sky_data.star_matrix) * v;
  return (star_scale * SKY_STAR_MAP_SCALE) * night_sky_glow(v, sky_data.sun_dir.xyz, eq);
}

/* core.sky.sky_radiance */
vec3 firmament_sky(vec3 v, bool camera)
{
  float a = sky_data.moon_lit.w;
  vec3 c = sky_data.moon_shine.w * (sky_clear(v) * (1.0 - a) + sky_overcast(v) * a) + sky_night_glow(v);
  if (camera) {
    c += sky_celestial(v);
  }
  return c;
}

#endif /* SKY_LIB_GLSL */
