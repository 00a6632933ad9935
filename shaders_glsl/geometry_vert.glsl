/* Mesh vertices for the G-buffer, forward and shadow-clip passes: object -> world -> (jittered)
 * clip, and what the generated material code reads (material_lib.glsl lists the varyings). */
void main()
{
  /* u_model's bottom row carries Object Info's (Random, Color rgb) (gpu_scene.model_uniform): w is 1 */
  vec4 world = vec4((u_model * vec4(pos, 1.0)).xyz, 1.0);
  v_objinfo = vec4(u_model[0][3], u_model[1][3], u_model[2][3], u_model[3][3]);
  mat3 m = mat3(u_model);
  v_pos = world.xyz;
  v_nor = normalize(transpose(inverse(m)) * nor);   /* mirrored objects too */
  v_uv01 = vec4(uv0, uv1);
  v_uv23 = vec4(uv2, uv3);
  v_col0 = col0;
  v_col1 = col1;
  v_tan = tan;                                       /* object space: material_lib.glsl */
  v_gen4 = vec4(gen, determinant(m) < 0.0 ? -1.0 : 1.0);
  v_obj = pos;
  v_m0 = vec4(m[0], u_model[3].x);
  v_m1 = vec4(m[1], u_model[3].y);
  v_m2 = vec4(m[2], u_model[3].z);
  /* the eye: the clip-space point at infinity along z maps back to it (perspective: a point, w != 0;
   * orthographic: the viewing direction, w = 0); the jitter's shear leaves it where it is */
  vec4 h = inverse(u_view_proj) * vec4(0.0, 0.0, 1.0, 0.0);
  v_eye = abs(h.w) > 1e-12 * max(max(abs(h.x), abs(h.y)), abs(h.z)) ? vec4(h.xyz / h.w, 1.0)
                                                                   : vec4(-normalize(h.xyz), 0.0);
  gl_Position = u_view_proj * world;
}
