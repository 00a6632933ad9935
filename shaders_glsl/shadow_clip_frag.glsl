/* Depth only, for materials with an opacity: it cuts the caster at 0.5 like the G-buffer pass's
 * clip (a leaf card casts a leaf's shadow; a blended pane of alpha < 0.5 casts none). */
#include "material_lib.glsl"

void main()
{
  Surface s = material_surface(v_pos, v_nor, gl_FrontFacing);
  if (s.alpha < 0.5) {
    discard;
  }
}
