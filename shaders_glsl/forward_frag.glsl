/* The forward pass: alpha-blended and transmissive Principled materials, lit by the same code as
 * the deferred pass, premultiplied alpha over the HDR target (depth tested, not written). */
#include "material_lib.glsl"
#include "shading_lib.glsl"
#include "frame_lib.glsl"

void main()
{
  Surface s = material_surface(v_pos, v_nor, gl_FrontFacing);
  if (material_data.clip.x >= 0.0 && s.alpha < material_data.clip.x) {
    discard;
  }
  BrdfMaterial m;
  m.base_color = s.base_color;
  m.metallic = s.metallic;
  m.roughness = s.roughness;
  m.f0_dielectric = s.f0_dielectric;
  m.transmission = s.transmission;
  m.multiscatter = s.multiscatter;
  vec3 v = frame_to_viewer(v_pos);
  vec4 view_p = frame_data.view * vec4(v_pos, 1.0);
  vec3 c = shade_surface(v_pos, s.normal, v, -view_p.z, gl_FragCoord.xy, m) + s.emission;
  /* a transmissive surface lets (1 - transmission) of the background through its diffuse part;
   * its specular reflection stays (premultiplied, so it adds) */
  float coverage = s.alpha * (1.0 - s.transmission * (1.0 - s.metallic));
  c = (any(isnan(c)) || any(isinf(c))) ? vec3(0.0) : c;     /* dropped, as Cycles drops it */
  out_color = vec4(c * s.alpha, coverage);
}
