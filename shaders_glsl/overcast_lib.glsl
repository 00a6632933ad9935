/* The talk's overcast sky: the CIE standard overcast sky (ISO 15469:2004 sky type 1),
 * L = Lzoc (1 + 2 sin gamma) / 3 with gamma the view ELEVATION, Lzoc = 9 / (7 pi) E_h from Krochmann's
 * E_h = 300 + 21000 sin h lux (Krochmann & Seidl 1974), a twilight tail below the horizon, the Moon's
 * share and a 1e-4 lux night floor; and the mix with the clear sky. Twins of core/overcast.py (same
 * names, arguments, units: degrees; radiance W m^-2 sr^-1 scene-linear Rec.709, Y = luminance / 683). */
#ifndef OVERCAST_LIB_GLSL
#define OVERCAST_LIB_GLSL

#include "common_lib.glsl"
#include "celestial_lib.glsl"

/* core.overcast.OVERCAST_TINT: CIE D75 chromaticity (0.29902, 0.31485) as luminance-1 Rec.709. */
const vec3 OVERCAST_TINT = vec3(0.9289883, 1.006432317, 1.145383576);
#define OVERCAST_NIGHT_FLOOR_LUX 1e-4
#define FULL_MOON_TO_SUN 2.5e-6 /* core.sunlight.FULL_MOON_TO_SUN = 1 / 400000 */

/* Relative twilight illuminance 10^(a h + b h^2), h = min(elevation, 0) deg, a = 0.3233, b = -0.00639. */
float twilight_decline(float elevation_deg)
{
  float h = min(elevation_deg, 0.0);
  return exp2(3.321928094887362 * (0.3233 * h - 0.00639 * h * h));
}

/* Krochmann's overcast deck lit by a body at elevation h: 300 twilight_decline(h) + 21000 max(sin h, 0) lux. */
float overcast_deck_lux(float elevation_deg)
{
  return 300.0 * twilight_decline(elevation_deg) + 21000.0 * max(sin(radians(elevation_deg)), 0.0);
}

/* Diffuse horizontal illuminance (lux) of the full overcast: Sun + Moon (scaled by its illuminance
 * ratio to the Sun, Allen's phase law) + night floor. */
float overcast_horizontal_illuminance_lux(float sun_elevation_deg, float moon_elevation_deg,
                                          float moon_illuminated_fraction)
{
  float k = clamp(moon_illuminated_fraction, 0.0, 1.0);
  float moon_ratio = FULL_MOON_TO_SUN * moon_phase_law(acos(2.0 * k - 1.0));
  return overcast_deck_lux(sun_elevation_deg) + moon_ratio * overcast_deck_lux(moon_elevation_deg) +
         OVERCAST_NIGHT_FLOOR_LUX;
}

/* Zenith luminance Lzoc in Y units: 9 / (7 pi) E_h / 683 (E_h = 7 pi / 9 Lzoc for the CIE overcast sky). */
float overcast_zenith_luminance_y(float sun_elevation_deg, float moon_elevation_deg, float moon_illuminated_fraction)
{
  return overcast_horizontal_illuminance_lux(sun_elevation_deg, moon_elevation_deg, moon_illuminated_fraction) *
         (9.0 / (7.0 * M_PI)) / 683.0;
}

/* Overcast sky radiance: Lzoc (1 + 2 max(sin gamma, 0)) / 3 * OVERCAST_TINT, sin gamma = view_dir.z. */
vec3 overcast_radiance(vec3 view_dir, float sun_elevation_deg, float moon_elevation_deg,
                       float moon_illuminated_fraction)
{
  float lz = overcast_zenith_luminance_y(sun_elevation_deg, moon_elevation_deg, moon_illuminated_fraction);
  return (lz * (1.0 + 2.0 * max(view_dir.z, 0.0)) / 3.0) * OVERCAST_TINT;
}

/* The talk's mix of the two sky models: clear + (overcast - clear) * saturate(amount). */
vec3 overcast_mix(vec3 clear_rgb, vec3 overcast_rgb, float amount)
{
  return mix(clear_rgb, overcast_rgb, clamp(amount, 0.0, 1.0));
}

#endif /* OVERCAST_LIB_GLSL */
