/* Camera geometry from the FrameData block (engine_blocks_lib.glsl), shared by the fullscreen
 * passes and the forward pass: a pixel's view-space point, the camera ray's world direction, the
 * direction to the viewer (orthographic views: the view axis). */
#ifndef FRAME_LIB_GLSL
#define FRAME_LIB_GLSL

/* view-space point of the pixel at `uv` (0..1 over the viewport) and window depth `depth` */
vec3 frame_view_point(vec2 uv, float depth)
{
  vec4 view_h = frame_data.inv_proj * vec4(uv * 2.0 - 1.0, depth * 2.0 - 1.0, 1.0);
  return view_h.xyz / view_h.w;
}

/* world direction of the camera ray through a view-space point */
vec3 frame_ray(vec3 view_p)
{
  mat4 inv_view = frame_data.inv_view;
  return frame_data.flags.z != 0 ? -normalize(inv_view[2].xyz) : normalize(mat3(inv_view) * view_p);
}

/* world point of a view-space point */
vec3 frame_world_point(vec3 view_p)
{
  return (frame_data.inv_view * vec4(view_p, 1.0)).xyz;
}

/* unit vector from world point p to the viewer */
vec3 frame_to_viewer(vec3 p)
{
  return frame_data.flags.z != 0 ? normalize(frame_data.inv_view[2].xyz) : normalize(frame_data.cam_pos.xyz - p);
}

#endif /* FRAME_LIB_GLSL */
