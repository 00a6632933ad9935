/* TAA colour helpers. Numpy twin: core/taa.py (rgb_to_ycocg, ycocg_to_rgb, clip_to_aabb). */
#ifndef TAA_LIB_GLSL
#define TAA_LIB_GLSL

vec3 taa_rgb_to_ycocg(vec3 c)
{
  return vec3(0.25 * c.r + 0.5 * c.g + 0.25 * c.b, 0.5 * c.r - 0.5 * c.b, -0.25 * c.r + 0.5 * c.g - 0.25 * c.b);
}

vec3 taa_ycocg_to_rgb(vec3 c)
{
  return vec3(c.x + c.y - c.z, c.x + c.z, c.x - c.y - c.z);
}

vec3 taa_clip_to_aabb(vec3 h, vec3 lo, vec3 hi)
{
  vec3 c = 0.5 * (lo + hi);
  vec3 e = 0.5 * (hi - lo);
  vec3 v = h - c;
  vec3 av = abs(v);
  vec3 ratio = vec3(e.x > 0.0 ? av.x / e.x : (av.x > 0.0 ? 1e30 : 0.0),
                    e.y > 0.0 ? av.y / e.y : (av.y > 0.0 ? 1e30 : 0.0),
                    e.z > 0.0 ? av.z / e.z : (av.z > 0.0 ? 1e30 : 0.0));
  float m = max(ratio.x, max(ratio.y, ratio.z));
  return m > 1.0 ? c + v / m : h;
}

#endif /* TAA_LIB_GLSL */
