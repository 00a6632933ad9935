/* Fullscreen triangle: one triangle with clip-space corners (-1,-1), (3,-1), (-1,3) covers the
 * viewport (no diagonal seam, one fewer vertex than a quad). Emits `uv` in [0,1] over the
 * viewport, so a pixel centre (i + 0.5) / size gets exactly that uv.
 * Resources (addon/engine/shaders.py fullscreen_desc): in `pos` (VEC2), out `uv` (VEC2). */

void main()
{
  uv = pos * 0.5 + 0.5;
  gl_Position = vec4(pos, 0.0, 1.0);
}
