/* Depth-only vertices for the shadow atlases. */
void main()
{
  /* u_model's bottom row carries Object Info's values (gpu_scene.model_uniform): w is 1 */
  gl_Position = u_view_proj * vec4((u_model * vec4(pos, 1.0)).xyz, 1.0);
}
