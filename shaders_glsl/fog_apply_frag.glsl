/* Fog pass, stage 3 (passes/fog.py): every pixel seen through the fog to its view depth (the sky
 * through the whole froxel range): colour T + S (fog_lib.glsl fog_apply, core.fog.apply), the
 * integrated volume read trilinearly by hand (texel z: slice boundary z + 1; boundary 0 is (0, 1);
 * x, y clamped to the froxel centres, which this frame's grid offset u_jitter.xy moves). */
#include "frame_lib.glsl"
#include "fog_lib.glsl"

vec4 fog_volume_at(ivec2 xy, float b)
{
  /* the integrated value at continuous slice boundary b in [0, slices] of column xy */
  if (b < 1.0) {
    return mix(vec4(0.0, 0.0, 0.0, 1.0), texelFetch(fog_volume, ivec3(xy, 0), 0), b);
  }
  int slices = textureSize(fog_volume, 0).z;
  int k = min(int(floor(b)), slices) - 1;
  int k1 = min(k + 1, slices - 1);
  return mix(texelFetch(fog_volume, ivec3(xy, k), 0), texelFetch(fog_volume, ivec3(xy, k1), 0), b - float(k + 1));
}

void main()
{
  ivec2 px = ivec2(gl_FragCoord.xy);
  vec4 c = texelFetch(hdr_tx, px, 0);
  float depth = texelFetch(depth_tx, px, 0).r;
  float view_depth = depth >= 1.0 ? u_grid.y : -frame_view_point(uv, depth).z;
  float b = fog_slice_of_depth(view_depth, u_grid.x, u_grid.y, u_grid.z, u_grid.w);
  ivec3 size = textureSize(fog_volume, 0);
  vec2 f = clamp(uv * vec2(size.xy) - 0.5 - u_jitter.xy, vec2(0.0), vec2(size.xy - 1));
  ivec2 i0 = min(ivec2(floor(f)), max(size.xy - 2, ivec2(0)));
  ivec2 i1 = min(i0 + 1, size.xy - 1);
  vec2 t = f - vec2(i0);
  vec4 v = mix(mix(fog_volume_at(i0, b), fog_volume_at(ivec2(i1.x, i0.y), b), t.x),
               mix(fog_volume_at(ivec2(i0.x, i1.y), b), fog_volume_at(i1, b), t.x), t.y);
  out_color = vec4(fog_apply(c.rgb, v.rgb, v.a), c.a);
}
