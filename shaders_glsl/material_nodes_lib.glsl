/* The stand-in for a generated material body: addon/engine/node_compiler.py writes the real one,
 * under this same name, into each material's own include folder, which the loader searches before
 * this folder for this file (shaders.OVERRIDABLE_INCLUDES). This one is the default grey surface,
 * for descs compiled without a program (e.g. a check that the template compiles). */
#ifndef MATERIAL_NODES_LIB_GLSL
#define MATERIAL_NODES_LIB_GLSL

Surface material_eval(vec3 P, vec3 N, bool front)
{
  Surface s;
  s.base_color = vec3(0.8);
  s.alpha = 1.0;
  s.metallic = 0.0;
  s.roughness = 0.5;
  s.transmission = 0.0;
  s.f0_dielectric = vec3(0.04);
  s.emission = vec3(0.0);
  s.normal = N;
  s.multiscatter = 1.0;
  return s;
}

#endif /* MATERIAL_NODES_LIB_GLSL */
