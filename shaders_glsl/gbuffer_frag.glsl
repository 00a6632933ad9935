/* The G-buffer pass: opaque (and alpha-clipped) Principled materials (layout: gbuffer_lib.glsl). */
#include "material_lib.glsl"
#include "gbuffer_lib.glsl"

void main()
{
  Surface s = material_surface(v_pos, v_nor, gl_FrontFacing);
  if (material_data.clip.x >= 0.0 && s.alpha < material_data.clip.x) {
    discard;
  }
  float f0 = luminance(s.f0_dielectric);
  out_gb0 = vec4(s.base_color, s.metallic);
  out_gb1 = vec4(gbuf_encode_normal(s.normal), s.roughness, f0);
  out_gb2 = vec4(s.emission, s.multiscatter > 0.5 ? GBUF_FLAG_LIT_MULTISCATTER : GBUF_FLAG_LIT);
}
