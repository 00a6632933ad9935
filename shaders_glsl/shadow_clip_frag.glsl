/* Depth only, for alpha-clipped materials: the texture's alpha cuts the caster like in the
 * G-buffer pass (a leaf card casts a leaf's shadow). */
#include "material_lib.glsl"

void main()
{
  Surface s = material_surface(v_pos, v_nor, v_uv, gl_FrontFacing);
  if (s.alpha < material_data.clip.x) {
    discard;
  }
}
