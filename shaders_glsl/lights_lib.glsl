/* Lights as the deferred and forward passes read them: the storage buffer `lights_buf` (vec4[],
 * LIGHT_TEXELS vec4 per light, light i at LIGHT_TEXELS * i; core/shadow_plan.py writes it) and the
 * IES tables in `ies_buf` (float[]), both declared by the shader's create-info (the LIGHTING
 * group of addon/engine/resources.py); Cycles' units (core/lights.py is the numpy twin of the
 * falloffs).
 *   texel 0: position.xyz (world), kind (0 point, 1 spot, 2 area, 3 sun)
 *   texel 1: colour.rgb (intensity W/sr, or a sun's irradiance W/m^2), cull radius
 *   texel 2: direction.xyz (the light's local -Z: where it points), spot cos(half angle)
 *   texel 3: spot smooth width, IES row (-1 none), first shadow tile (-1 none), shadow bias
 *   texel 4: light local X axis (for IES azimuth), soft-falloff radius^2 (0: none)
 *   texel 5: light local Y axis, unused */
#ifndef LIGHTS_LIB_GLSL
#define LIGHTS_LIB_GLSL

#include "common_lib.glsl"

#define LIGHT_TEXELS 6
#define LIGHT_POINT 0
#define LIGHT_SPOT 1
#define LIGHT_AREA 2
#define LIGHT_SUN 3

struct Light {
  vec3 position;
  int kind;
  vec3 color;
  float radius;
  vec3 direction;
  float spot_cos_half;
  float spot_smooth;
  int ies_row;
  int shadow_tile;
  float shadow_bias;
  vec3 axis_x;
  vec3 axis_y;
  float soft_r2;
};

Light light_fetch(int i)
{
  int b = LIGHT_TEXELS * i;
  vec4 t0 = lights_buf[b];
  vec4 t1 = lights_buf[b + 1];
  vec4 t2 = lights_buf[b + 2];
  vec4 t3 = lights_buf[b + 3];
  vec4 t4 = lights_buf[b + 4];
  vec4 t5 = lights_buf[b + 5];
  Light l;
  l.position = t0.xyz;
  l.kind = int(t0.w + 0.5);
  l.color = t1.rgb;
  l.radius = t1.w;
  l.direction = t2.xyz;
  l.spot_cos_half = t2.w;
  l.spot_smooth = t3.x;
  l.ies_row = int(floor(t3.y + 0.5));
  l.shadow_tile = int(floor(t3.z + 0.5));
  l.shadow_bias = t3.w;
  l.axis_x = t4.xyz;
  l.soft_r2 = t4.w;
  l.axis_y = t5.xyz;
  return l;
}

/* Cycles' spot cone: 0 outside the cone, smoothstep over the blend band inside its edge
 * (intern/cycles/kernel/light/spot.h). cos_angle = cos of the angle between the spot's axis and
 * the direction from the light to the point. */
float light_spot_attenuation(float cos_angle, float cos_half, float smooth_width)
{
  if (cos_angle <= cos_half) {
    return 0.0;
  }
  float t = cos_angle - cos_half;
  if (smooth_width > 0.0 && t < smooth_width) {
    return smoothstep(0.0, smooth_width, t);
  }
  return 1.0;
}

/* The IES table: rows of IES_THETA values (polar angle from the light's -Z axis), IES_PHI rows
 * (azimuth) per profile, row r at IES_THETA * r of ies_buf; bilinear, azimuth wraps.
 * Numpy twin: core/ies.py to_table / sample_table. */
float ies_value(int u, int r)
{
  return ies_buf[IES_THETA * r + u];
}

float light_ies(int row, vec3 d_local)
{
  if (row < 0) {
    return 1.0;
  }
  float n_theta = float(IES_THETA);
  float theta = acos(clamp(-d_local.z, -1.0, 1.0));
  float phi = atan(d_local.x, d_local.y) + M_PI;  /* Cycles: atan2f(x, y) + pi, H = 0 along -Y */
  float u = theta / M_PI * (n_theta - 1.0);
  float v = phi / (2.0 * M_PI) * float(IES_PHI);
  int u0 = int(floor(u));
  int u1 = min(u0 + 1, IES_THETA - 1);
  float fu = u - float(u0);
  int v0 = int(floor(v));
  float fv = v - float(v0);
  int r0 = row + (v0 % IES_PHI);
  int r1 = row + ((v0 + 1) % IES_PHI);
  float a = mix(ies_value(u0, r0), ies_value(u1, r0), fu);
  float b = mix(ies_value(u0, r1), ies_value(u1, r1), fu);
  return mix(a, b, fv);
}

/* Irradiance at normal incidence (RGB) from light `l` at point p, and the unit vector to the light.
 * Point/spot: I / (d^2 + r^2) (Cycles' lamp with soft falloff; r = 0: a point); area: a Lambertian emitter's I cos / d^2;
 * all three times the cull-radius window (1 - (d / R)^4)^2;
 * sun: its irradiance. */
vec3 light_irradiance(Light l, vec3 p, out vec3 to_light, out float dist)
{
  if (l.kind == LIGHT_SUN) {
    to_light = -l.direction;
    dist = 1e30;
    return l.color;
  }
  vec3 d = p - l.position;
  float d2 = max(dot(d, d), 1e-12);
  dist = sqrt(d2);
  vec3 dir = d / dist;
  to_light = -dir;
  /* Cycles' soft falloff: a radius-r lamp is a disk facing the point, E = I / (d^2 + r^2) */
  float att = 1.0 / (d2 + l.soft_r2);
  float cos_axis = dot(dir, l.direction);
  if (l.kind == LIGHT_SPOT) {
    att *= light_spot_attenuation(cos_axis, l.spot_cos_half, l.spot_smooth);
  }
  else if (l.kind == LIGHT_AREA) {
    att *= max(cos_axis, 0.0);
  }
  /* the cull radius ends the light smoothly (Karis 2013's window), so a light listed in one cluster
   * and not the next leaves no seam; a light without a custom distance has its radius where its
   * irradiance is already below 1e-3 W/m^2 */
  float q = dist / l.radius;
  float window = saturate(1.0 - q * q * q * q);
  att *= window * window;
  if (l.ies_row >= 0) {
    vec3 d_local = vec3(dot(dir, l.axis_x), dot(dir, l.axis_y), -cos_axis);
    att *= light_ies(l.ies_row, d_local);
  }
  return l.color * att;
}

#endif /* LIGHTS_LIB_GLSL */
