/* The clouds' sky dome (addon/engine/cloud_dome.py, numpy twin core/cloud_dome.py march_dome): one
 * texel = the clouds marched from cloud_data.origin along the texel centre's direction of the
 * hemispherical octahedral map; rgb in-scatter, a transmittance. Drawn a band of rows at a time
 * (the viewport): gl_FragCoord is the texel whatever the band. */
#include "clouds_lib.glsl"

void main()
{
  ivec2 px = ivec2(gl_FragCoord.xy);
  float size = float(cloud_data.counts.w);
  vec2 e = (vec2(px) + 0.5) / size * 2.0 - 1.0;
  vec3 d = cloud_dome_decode(e);
  vec4 r = cloud_march(cloud_data.origin.xyz, d);
  /* never NaN or negative into the sky pass */
  bool bad = any(isnan(r)) || any(isinf(r));
  out_color = bad ? vec4(0.0, 0.0, 0.0, 1.0) : vec4(max(r.rgb, vec3(0.0)), clamp(r.a, 0.0, 1.0));
}
