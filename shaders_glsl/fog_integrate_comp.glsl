/* Fog pass, stage 2 (passes/fog.py): each froxel column integrated front to back with the
 * energy-conserving step (fog_lib.glsl fog_step, core.fog.integrate). Texel z of fog_volume_img
 * holds (in-scatter rgb, transmittance) from the eye to slice boundary z + 1 (boundary 0, at the
 * eye, is (0, 1)). */
#include "fog_lib.glsl"

void main()
{
  ivec2 id = ivec2(gl_GlobalInvocationID.xy);
  ivec3 size = imageSize(froxel_img);
  if (any(greaterThanEqual(id, size.xy))) {
    return;
  }
  vec3 scatter = vec3(0.0);
  float trans = 1.0;
  float d0 = 0.0;
  for (int z = 0; z < size.z; z++) {
    float d1 = fog_depth_of_slice(float(z + 1), u_grid.x, u_grid.y, u_grid.z, u_grid.w);
    vec4 v = imageLoad(froxel_img, ivec3(id, z));
    fog_step(v.a, v.rgb, d1 - d0, scatter, trans);
    imageStore(fog_volume_img, ivec3(id, z), vec4(scatter, trans));
    d0 = d1;
  }
}
