/* Test-only compute stage: out_img = texelFetch(u_src) * u_gain + u_bias, per texel. */

void main()
{
  ivec2 texel = ivec2(gl_GlobalInvocationID.xy);
  if (any(greaterThanEqual(texel, imageSize(out_img)))) {
    return;
  }
  imageStore(out_img, texel, texelFetch(u_src, texel, 0) * u_gain + float(u_bias));
}
