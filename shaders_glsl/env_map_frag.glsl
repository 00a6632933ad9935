/* The sky environment atlas, every level (core/env_map.py build_atlas): level 0 the sky as glossy
 * rays see it (no disks; through the far fog: core.far_fog.apply_environment), the others GGX-prefiltered with N = V = R from Hammersley samples of the
 * sky itself (env_prefilter, the twin of core.env_map.prefilter). */
#include "sky_lib.glsl"
#include "env_map_lib.glsl"
#include "cloud_dome_lib.glsl"
#include "far_fog_lib.glsl"

/* the sky as glossy rays see it (no disks), through the clouds and the far fog (u_ff0.x 0: none;
 * u_ff_colour.w the camera's height: core.far_fog.apply_environment, the ground plane z = 0 below
 * the horizon) */
vec3 env_sky(vec3 d)
{
  vec3 c = cloud_composite(d, firmament_sky(d, false));
  if (u_ff0.x > 0.0) {
    float h = max(u_ff_colour.w, 0.0);
    float dist = d.z < 0.0 ? h / max(-d.z, 1e-6) : 1e30;
    float t = exp(-far_fog_optical_depth(u_ff_colour.w, d, dist, u_ff0, u_ff1));
    c = c * t + u_ff_colour.rgb * (1.0 - t);
  }
  return c;
}

#define ENV_SAMPLES 96

vec2 env_hammersley(int i)
{
  return vec2(float(i) / float(ENV_SAMPLES), float(bitfieldReverse(uint(i))) * 2.3283064365386963e-10);
}

vec3 env_prefilter(vec3 n, float roughness)
{
  if (roughness <= 0.0) {
    return env_sky(n);
  }
  float a = roughness * roughness;
  vec3 up = abs(n.z) < 0.999 ? vec3(0.0, 0.0, 1.0) : vec3(1.0, 0.0, 0.0);
  vec3 t = normalize(cross(up, n));
  vec3 b = cross(n, t);
  vec3 acc = vec3(0.0);
  float wsum = 0.0;
  for (int k = 0; k < ENV_SAMPLES; k++) {
    vec2 u = env_hammersley(k);
    float phi = 2.0 * M_PI * u.x;
    float cos_t = sqrt((1.0 - u.y) / (1.0 + (a * a - 1.0) * u.y));
    float sin_t = sqrt(1.0 - cos_t * cos_t);
    vec3 h = t * (sin_t * cos(phi)) + b * (sin_t * sin(phi)) + n * cos_t;
    vec3 l = 2.0 * dot(n, h) * h - n;
    float n_l = dot(n, l);
    if (n_l > 0.0) {
      acc += env_sky(normalize(l)) * n_l;
      wsum += n_l;
    }
  }
  return acc / max(wsum, 1e-12);
}

void main()
{
  ivec2 px = ivec2(gl_FragCoord.xy);
  int level = -1;
  for (int k = 0; k < ENV_LEVELS; k++) {
    ivec2 lo = ENV_RECTS[k];
    if (all(greaterThanEqual(px, lo)) && all(lessThan(px, lo + ivec2(ENV_SIZES[k])))) {
      level = k;
    }
  }
  if (level < 0) {
    out_color = vec4(0.0);
    return;
  }
  vec2 e = (vec2(px - ENV_RECTS[level]) + 0.5) / float(ENV_SIZES[level]) * 2.0 - 1.0;
  vec3 radiance;
  if (ENV_ROUGHNESS[level] <= 0.0) {
    /* level 0: the texel's mean over four rotated-grid points (core.env_map.LEVEL0_SUBSAMPLES), so
     * a texel the horizon crosses is half sky, half ground */
    const vec2 sub[4] = vec2[](vec2(0.125, 0.375), vec2(0.375, -0.125), vec2(-0.125, -0.375), vec2(-0.375, 0.125));
    float texel = 2.0 / float(ENV_SIZES[level]);
    radiance = vec3(0.0);
    for (int i = 0; i < 4; i++) {
      radiance += env_sky(gbuf_decode_normal(e + sub[i] * texel));
    }
    radiance *= 0.25;
  }
  else {
    radiance = env_prefilter(gbuf_decode_normal(e), ENV_ROUGHNESS[level]);
  }
  /* stored relative to the sky's intensity when drawn (the lit passes scale by today's): levels
   * drawn on different frames of an amortised cycle then agree while a sunset dims the sky */
  out_color = vec4(radiance * u_inv_intensity, 1.0);
}
