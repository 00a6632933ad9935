/* Test-only: one output channel per push-constant kind, to check how bind() sets each type.
 *   r = u_vecs[1].y + u_scale        (VEC4 array of 2, FLOAT)
 *   g = u_matrix[1][2]                (MAT4: column 1, row 2)
 *   b = float(u_ivec.x * 10 + u_ivec.y)
 *   a = u_flag ? 1.0 : -2.0           (BOOL) */

void main()
{
  out_color = vec4(u_vecs[1].y + u_scale, u_matrix[1][2], float(u_ivec.x * 10 + u_ivec.y),
                   u_flag ? 1.0 : -2.0);
}
