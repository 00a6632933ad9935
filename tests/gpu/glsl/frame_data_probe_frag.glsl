/* Reads the FrameData block back: texel x is one field (tests/gpu/test_frame_graph.py). */
void main()
{
  int x = int(gl_FragCoord.x);
  vec4 r = vec4(0.0);
  if (x == 0) r = frame_data.view[1];
  else if (x == 1) r = frame_data.inv_view[3];
  else if (x == 2) r = frame_data.inv_proj[2];
  else if (x == 3) r = frame_data.cluster;
  else if (x == 4) r = frame_data.depth_params;
  else if (x == 5) r = frame_data.cascade_texel;
  else if (x == 6) r = vec4(frame_data.flags);
  else if (x == 7) r = vec4(frame_data.flags2);
  out_color = r;
}
