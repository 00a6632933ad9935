/* The clouds' sky dome (core.cloud_dome, its numpy twin): the hemispherical octahedral map of
 * z >= 0, and its lookup as the sky passes read it: bilinear between texel centres (clamped to the
 * edge), clear below the horizon (T = 1, as core.cloud_dome.to_equirect makes the world's image),
 * two domes cross-faded (addon/engine/cloud_dome.py: display = mix(current, next, weight)) and
 * faded under the overcast deck (core.cloud_dome.under_deck). The map is shared with the march
 * (clouds_lib.glsl); the lookup needs CLOUD_DOME_SKY defined (passes/clouds.py CLOUD_DOME: the
 * samplers cloud_dome_a, cloud_dome_b and the push constants u_cloud_fade, u_cloud_weight). */
#ifndef CLOUD_DOME_LIB_GLSL
#define CLOUD_DOME_LIB_GLSL

vec2 cloud_dome_encode(vec3 d)
{
  float z = max(d.z, 0.0);
  float norm = abs(d.x) + abs(d.y) + z;
  norm = norm > 0.0 ? norm : 1.0;
  vec2 p = d.xy / norm;
  return vec2(p.x + p.y, p.x - p.y);
}

vec3 cloud_dome_decode(vec2 e)
{
  float px = 0.5 * (e.x + e.y), py = 0.5 * (e.x - e.y);
  return normalize(vec3(px, py, max(1.0 - abs(px) - abs(py), 0.0)));
}

vec4 cloud_dome_fetch(sampler2D dome, vec3 d)
{
  vec2 e = cloud_dome_encode(d);
  int s = textureSize(dome, 0).x;
  vec2 f = (e + 1.0) * 0.5 * float(s) - 0.5;
  vec2 i0f = floor(f);
  vec2 w = f - i0f;
  ivec2 i0 = ivec2(i0f);
  ivec2 a = clamp(i0, ivec2(0), ivec2(s - 1));
  ivec2 b = clamp(i0 + 1, ivec2(0), ivec2(s - 1));
  vec4 c00 = texelFetch(dome, ivec2(a.x, a.y), 0);
  vec4 c10 = texelFetch(dome, ivec2(b.x, a.y), 0);
  vec4 c01 = texelFetch(dome, ivec2(a.x, b.y), 0);
  vec4 c11 = texelFetch(dome, ivec2(b.x, b.y), 0);
  return mix(mix(c00, c10, w.x), mix(c01, c11, w.x), w.y);
}

#ifdef CLOUD_DOME_SKY
/* (in-scatter, transmittance) of the clouds along unit direction d */
vec4 cloud_dome_lookup(vec3 d)
{
  if (d.z <= 0.0) {
    return vec4(0.0, 0.0, 0.0, 1.0);
  }
  vec4 c = cloud_dome_fetch(cloud_dome_a, d);
  if (u_cloud_fade > 0.0) {
    c = mix(c, cloud_dome_fetch(cloud_dome_b, d), u_cloud_fade);
  }
  /* under the overcast deck the CIE overcast sky takes over (core.cloud_dome.under_deck) */
  return vec4(c.rgb * u_cloud_weight, 1.0 - (1.0 - c.a) * u_cloud_weight);
}

/* the sky seen through the clouds: sky x T + in-scatter */
vec3 cloud_composite(vec3 d, vec3 sky)
{
  vec4 c = cloud_dome_lookup(d);
  return sky * c.a + c.rgb;
}

#endif /* CLOUD_DOME_SKY */

#endif /* CLOUD_DOME_LIB_GLSL */
