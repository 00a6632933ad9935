/* Mesh vertices for the G-buffer and forward passes: object -> world -> (jittered) clip. */
void main()
{
  vec4 world = u_model * vec4(pos, 1.0);
  v_pos = world.xyz;
  v_nor = normalize(transpose(inverse(mat3(u_model))) * nor);   /* mirrored objects too */
  v_uv = uv;
  gl_Position = u_view_proj * world;
}
