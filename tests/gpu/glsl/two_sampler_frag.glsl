/* Two-sampler probe for the sampler-binding order (Blender 5.3 bug, docs/blender-5.3-notes.md):
 * each texture lands in its own channel, fetched exactly at the pixel's texel.
 *   r = u_tex_a.r   (slot 0, FLOAT_2D)
 *   g = u_tex_b.g   (slot 1, FLOAT_2D; or FLOAT_3D at layer TEX_B_LAYER when TEX_B_IS_3D)
 *   b = u_level / 8 with USE_LEVEL (INT push constant), else 0
 * Variants are chosen by defines (Filament style), resources by the Python desc. */
#include "common_lib.glsl"

void main()
{
  ivec2 texel = ivec2(gl_FragCoord.xy);
  float a = texelFetch(u_tex_a, texel, 0).r;
#ifdef TEX_B_IS_3D
  float b = texelFetch(u_tex_b, ivec3(texel, TEX_B_LAYER), 0).g;
#else
  float b = texelFetch(u_tex_b, texel, 0).g;
#endif
#ifdef USE_LEVEL
  float level = float(u_level) / 8.0;
#else
  float level = 0.0;
#endif
  out_color = vec4(a, b, level, 1.0);
}
