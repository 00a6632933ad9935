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

/* core.clouds.sample_noise: a tileable n^3 3D texture (tex[z, y, x]) sampled trilinearly by hand
 * from 8 texelFetch (hardware filtering quantises the weights to 8 bits), REPEAT by index mod n,
 * texel centres at (i + 0.5) / n. The clouds' density and the fog's noise use it. */
vec4 noise3d_trilinear(sampler3D tex, int n, vec3 uvw)
{
  vec3 s = (uvw - floor(uvw)) * float(n) - 0.5;
  vec3 i0f = floor(s);
  vec3 f = s - i0f;
  ivec3 i0 = (ivec3(i0f) + n) % n;
  ivec3 i1 = (i0 + 1) % n;
  vec4 c000 = texelFetch(tex, ivec3(i0.x, i0.y, i0.z), 0);
  vec4 c100 = texelFetch(tex, ivec3(i1.x, i0.y, i0.z), 0);
  vec4 c010 = texelFetch(tex, ivec3(i0.x, i1.y, i0.z), 0);
  vec4 c110 = texelFetch(tex, ivec3(i1.x, i1.y, i0.z), 0);
  vec4 c001 = texelFetch(tex, ivec3(i0.x, i0.y, i1.z), 0);
  vec4 c101 = texelFetch(tex, ivec3(i1.x, i0.y, i1.z), 0);
  vec4 c011 = texelFetch(tex, ivec3(i0.x, i1.y, i1.z), 0);
  vec4 c111 = texelFetch(tex, ivec3(i1.x, i1.y, i1.z), 0);
  vec4 c00 = c000 * (1.0 - f.x) + c100 * f.x;
  vec4 c10 = c010 * (1.0 - f.x) + c110 * f.x;
  vec4 c01 = c001 * (1.0 - f.x) + c101 * f.x;
  vec4 c11 = c011 * (1.0 - f.x) + c111 * f.x;
  vec4 c0 = c00 * (1.0 - f.y) + c10 * f.y;
  vec4 c1 = c01 * (1.0 - f.y) + c11 * f.y;
  return c0 * (1.0 - f.z) + c1 * f.z;
}

#endif /* COMMON_LIB_GLSL */
