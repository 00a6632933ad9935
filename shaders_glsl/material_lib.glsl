/* The surface a material gives at a fragment: the G-buffer, forward and shadow-clip passes call
 * material_surface(). Its body, material_eval(), is GENERATED per material by
 * addon/engine/node_compiler.py from the node tree (material_nodes_lib.glsl in the program's
 * own include folder; the one in shaders_glsl/ is the template's stand-in). Resources (the MATERIAL
 * group of addon/engine/resources.py): samplers t_img0..3 (the material's images) and t_lut (its
 * Color Ramp / curve tables); the uniform block material_data (MaterialData, engine_blocks_lib.glsl:
 * clip.x the alpha threshold or -1, v[] the node values). The vertex stage's varyings
 * (geometry_vert.glsl, packed to 13 vectors; unpacked below): v_pos world position, v_nor world
 * normal, v_uv0..3 the material's UV references, v_col0..1 its attributes, v_tan the tangent (xyz
 * object space, w the bitangent sign), v_gen generated coordinates, v_obj object-space position; flat: v_m0..2 the
 * columns of the object's 3x3 matrix, v_m3 its location, v_eye the eye (w = 1) or the direction
 * towards the viewer (w = 0, orthographic), v_mirror the object's mirror sign, v_objinfo Object
 * Info's (Random, Color rgb). */
#ifndef MATERIAL_LIB_GLSL
#define MATERIAL_LIB_GLSL

#include "common_lib.glsl"
#include "nodes_lib.glsl"

#define v_uv0 v_uv01.xy
#define v_uv1 v_uv01.zw
#define v_uv2 v_uv23.xy
#define v_uv3 v_uv23.zw
#define v_gen v_gen4.xyz
#define v_mirror v_gen4.w
#define v_m3 vec3(v_m0.w, v_m1.w, v_m2.w)

struct Surface {
  vec3 base_color;
  float alpha;
  float metallic;
  float roughness;
  float transmission;
  vec3 f0_dielectric;
  vec3 emission;
  vec3 normal;
  float multiscatter;   /* the specular lobe is Blender's Multiscatter GGX */
};

/* unit vector from P towards the viewer */
vec3 node_view(vec3 p)
{
  return v_eye.w > 0.5 ? normalize(v_eye.xyz - p) : v_eye.xyz;
}

/* Geometry > True Normal: the triangle's own normal (from the screen-space derivatives of the
 * position, flat across the triangle) on the side of the shading normal, which material_surface
 * turned to the viewer's side for a back face, as Cycles turns Ng. No numpy twin: the derivative
 * is the rasteriser's; tests/gpu/test_node_object_values.py checks it against Cycles. */
vec3 node_true_normal(vec3 p, vec3 n)
{
  vec3 ng = cross(dFdx(p), dFdy(p));
  if (dot(ng, ng) < 1e-30) {
    return n;
  }
  ng = normalize(ng);
  return dot(ng, n) < 0.0 ? -ng : ng;
}

vec3 node_world_to_object_normal(vec3 n)
{
  return node_safe_normalize(transpose(mat3(v_m0.xyz, v_m1.xyz, v_m2.xyz)) * n);
}

vec3 node_object_to_world_normal(vec3 n)
{
  return node_safe_normalize(transpose(inverse(mat3(v_m0.xyz, v_m1.xyz, v_m2.xyz))) * n);
}

/* Tangent-space normal map without stored tangents (no UV map, or a mesh MikkTSpace could not
 * handle): the cotangent frame from screen-space derivatives of the first UV reference
 * (Schueler 2006), the strength as a mix towards the shading normal. */
vec3 material_normal_map_cotangent(vec3 n, vec3 p, vec2 uv, vec3 map_rgb, float strength)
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
  return normalize(n + (mapped - n) * max(strength, 0.0));
}

/* Cycles' tangent-space normal map: computed in object space with the mesh's MikkTSpace tangents
 * (v_tan, object space) and the object-space normal, then transformed as a normal (so non-uniform
 * scale and mirroring come out as in Cycles); flipped with the surface on a back face; the strength
 * mixes from the shading normal n. */
vec3 node_normal_map(vec3 color, float strength, vec3 n, vec3 p, bool front)
{
  if (dot(v_tan.xyz, v_tan.xyz) < 1e-16) {
    return material_normal_map_cotangent(n, p, v_uv0, color, strength);
  }
  mat3 m = mat3(v_m0.xyz, v_m1.xyz, v_m2.xyz);
  vec3 n_obj = transpose(m) * (front ? n : -n);
  vec3 r = node_safe_normalize(transpose(inverse(m)) * node_normal_map_tangent(v_tan, n_obj, color));
  if (!front) {
    r = -r;
  }
  return node_safe_normalize(n + (r - n) * max(strength, 0.0));
}

#include "material_nodes_lib.glsl"

/* Cycles drops a non-finite contribution (film_clamp_light); a node graph can make one (an
 * exponent of a large value, a division by a tiny one): each field falls back to a neutral value */
float material_finite(float x, float fallback)
{
  return (isnan(x) || isinf(x)) ? fallback : x;
}

vec3 material_finite3(vec3 x, vec3 fallback)
{
  return (any(isnan(x)) || any(isinf(x))) ? fallback : x;
}

Surface material_surface(vec3 p, vec3 n_geom, bool front)
{
  vec3 n = normalize(n_geom);
  if (!front) {
    n = -n;
  }
  Surface s = material_eval(p, n, front);
  s.base_color = material_finite3(s.base_color, vec3(0.0));
  s.alpha = clamp(material_finite(s.alpha, 1.0), 0.0, 1.0);
  s.metallic = material_finite(s.metallic, 0.0);
  s.roughness = material_finite(s.roughness, 0.5);
  s.transmission = material_finite(s.transmission, 0.0);
  s.f0_dielectric = material_finite3(s.f0_dielectric, vec3(0.04));
  s.emission = material_finite3(s.emission, vec3(0.0));
  s.normal = material_finite3(s.normal, n);
  s.multiscatter = material_finite(s.multiscatter, 0.0);
  return s;
}

#endif /* MATERIAL_LIB_GLSL */
