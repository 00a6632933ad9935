/* The clouds' sky dome as the sky passes read it (core.cloud_dome.lookup, its numpy twin): the
 * hemispherical octahedral map, bilinear between texel centres (clamped to the edge); clear below
 * the horizon (T = 1, as core.cloud_dome.to_equirect makes the world's image). Two domes cross-
 * faded (addon/engine/cloud_dome.py: display = mix(current, next, weight)). A shader including this
 * declares the samplers cloud_dome_a, cloud_dome_b (FLOAT_2D) and the push constants u_cloud_fade and
 * u_cloud_weight (1 - the weather's overcast: core.cloud_dome.under_deck). */
#ifndef CLOUD_DOME_LIB_GLSL
#define CLOUD_DOME_LIB_GLSL

vec4 cloud_dome_fetch(sampler2D dome, vec3 d)
{
  float norm = abs(d.x) + abs(d.y) + d.z;
  vec2 p = d.xy / max(norm, 1e-30);
  vec2 e = vec2(p.x + p.y, p.x - p.y);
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

#endif /* CLOUD_DOME_LIB_GLSL */
