/* Depth-only vertices for the shadow atlases. */
void main()
{
  gl_Position = u_view_proj * (u_model * vec4(pos, 1.0));
}
