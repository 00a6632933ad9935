/* Mesh vertices for the G-buffer and forward passes: object -> world -> (jittered) clip. */
void main()
{
  vec4 world = u_model * vec4(pos, 1.0);
  v_pos = world.xyz;
  v_nor = normalize((u_normal_matrix * vec4(nor, 0.0)).xyz);
  v_uv = uv;
  gl_Position = u_view_proj * world;
}
