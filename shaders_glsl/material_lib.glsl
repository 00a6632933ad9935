/* Principled-BSDF inputs as the G-buffer and forward passes read them: a value per socket, or an
 * Image Texture linked into it (addon/engine/sync.py decides which). Resources (the MATERIAL
 * group of addon/engine/resources.py): samplers t_base, t_metallic, t_roughness, t_normal,
 * t_emission, t_alpha; the uniform block material_data (MaterialData, engine_blocks_lib.glsl):
 * base (rgb, alpha), params (metallic, roughness, transmission, normal map strength), f0
 * (dielectric F0 rgb), emission (rgb, the emission texture's strength), masks.x (MAT_TEX_* bits),
 * masks.y (bits: the texture's Alpha output), masks.z (bits: Color times alpha, as Cycles outputs
 * it when the node's Alpha is unused), clip.x (alpha threshold, or -1). */
#ifndef MATERIAL_LIB_GLSL
#define MATERIAL_LIB_GLSL

#include "common_lib.glsl"

#define MAT_TEX_BASE 1
#define MAT_TEX_METALLIC 2
#define MAT_TEX_ROUGHNESS 4
#define MAT_TEX_NORMAL 8
#define MAT_TEX_EMISSION 16
#define MAT_TEX_ALPHA 32

struct Surface {
  vec3 base_color;
  float alpha;
  float metallic;
  float roughness;
  float transmission;
  vec3 f0_dielectric;
  vec3 emission;
  vec3 normal;
};

/* A float socket fed by a texture: its Alpha output, or the Color output's luminance (Blender's
 * implicit colour -> float conversion). */
vec3 material_color(sampler2D t, vec2 uv, int bit)
{
  vec4 c = texture(t, uv);
  return (material_data.masks.z & bit) != 0 ? c.rgb * c.a : c.rgb;
}

float material_scalar(sampler2D t, vec2 uv, int bit)
{
  vec4 c = texture(t, uv);
  return (material_data.masks.y & bit) != 0 ? c.a : luminance((material_data.masks.z & bit) != 0 ? c.rgb * c.a : c.rgb);
}

/* Tangent-space normal map without stored tangents: the cotangent frame from screen-space
 * derivatives (Schueler 2006), Blender's Normal Map strength as a mix towards the geometric normal. */
vec3 material_normal_map(vec3 n, vec3 p, vec2 uv, vec3 map_rgb, float strength)
{
  vec3 dp1 = dFdx(p);
  vec3 dp2 = dFdy(p);
  vec2 duv1 = dFdx(uv);
  vec2 duv2 = dFdy(uv);
  vec3 dp2perp = cross(dp2, n);
  vec3 dp1perp = cross(n, dp1);
  vec3 t = dp2perp * duv1.x + dp1perp * duv2.x;
  vec3 b = dp2perp * duv1.y + dp1perp * duv2.y;
  float m = max(dot(t, t), dot(b, b));
  if (m <= 1e-30) {
    return n;
  }
  float inv = inversesqrt(m);
  vec3 mapped = normalize(mat3(t * inv, b * inv, n) * (map_rgb * 2.0 - 1.0));
  return normalize(mix(n, mapped, strength));
}

Surface material_surface(vec3 p, vec3 n_geom, vec2 uv, bool front)
{
  Surface s;
  vec3 n = normalize(n_geom);
  if (!front) {
    n = -n;
  }
  s.base_color = material_data.base.rgb;
  s.alpha = material_data.base.a;
  s.metallic = material_data.params.x;
  s.roughness = material_data.params.y;
  s.transmission = material_data.params.z;
  s.f0_dielectric = material_data.f0.rgb;
  s.emission = material_data.emission.rgb;
  if ((material_data.masks.x & MAT_TEX_BASE) != 0) {
    s.base_color = material_color(t_base, uv, MAT_TEX_BASE);
  }
  if ((material_data.masks.x & MAT_TEX_METALLIC) != 0) {
    s.metallic = material_scalar(t_metallic, uv, MAT_TEX_METALLIC);
  }
  if ((material_data.masks.x & MAT_TEX_ROUGHNESS) != 0) {
    s.roughness = material_scalar(t_roughness, uv, MAT_TEX_ROUGHNESS);
  }
  if ((material_data.masks.x & MAT_TEX_EMISSION) != 0) {
    s.emission = material_color(t_emission, uv, MAT_TEX_EMISSION) * material_data.emission.a;
  }
  if ((material_data.masks.x & MAT_TEX_ALPHA) != 0) {
    s.alpha = material_scalar(t_alpha, uv, MAT_TEX_ALPHA);
  }
  if ((material_data.masks.x & MAT_TEX_NORMAL) != 0) {
    n = material_normal_map(n, p, uv, texture(t_normal, uv).rgb, material_data.params.w);
  }
  s.normal = n;
  return s;
}

#endif /* MATERIAL_LIB_GLSL */
