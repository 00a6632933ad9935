/* Small constants and helpers shared by every Firmament shader.
 * Resources are declared in Python (addon/engine/shaders.py ShaderDesc), never here. */
#ifndef COMMON_LIB_GLSL
#define COMMON_LIB_GLSL

/* Pi and its inverse, to float precision. Blender's generated header may already define them. */
#ifndef M_PI
#  define M_PI 3.14159265358979323846
#endif
#ifndef M_1_PI
#  define M_1_PI 0.318309886183790671538
#endif

/* Clamp to [0, 1], for any float genType (HLSL's saturate). Blender's generated header already
 * defines this very macro; the fallback keeps the library usable on any other host. */
#ifndef saturate
#  define saturate(a) clamp(a, 0.0, 1.0)
#endif

/* Relative luminance Y of a linear Rec.709 / sRGB-primaries colour.
 * Weights: ITU-R BT.709-6, Item 3.3 (0.2126 R + 0.7152 G + 0.0722 B). */
float luminance(vec3 linear_rgb)
{
  return dot(linear_rgb, vec3(0.2126, 0.7152, 0.0722));
}

/* t, b completing unit n to a right-handed orthonormal frame (Duff et al. 2017, branchless); twin
 * core.brdf.tangent_frame */
void tangent_frame(vec3 n, out vec3 t, out vec3 b)
{
  float s = n.z >= 0.0 ? 1.0 : -1.0;
  float a = -1.0 / (s + n.z);
  float c = n.x * n.y * a;
  t = vec3(1.0 + s * n.x * n.x * a, s * c, -s * n.x);
  b = vec3(c, s + n.y * n.y * a, -n.y);
}

#endif /* COMMON_LIB_GLSL */
