/* Shadow maps: 4 sun cascades in one depth atlas (2 x 2 quadrants) and local lights' tiles in a
 * second atlas (a spot = 1 tile, a point = 6 cube-face tiles). Depth textures hold window depth
 * in [0, 1]; there is no compare sampler in Blender's gpu module, so the shader compares.
 * The storage buffer shadow_buf (vec4[]) holds SHADOW_TEXELS vec4 per tile: the 4 columns of the
 * tile's world -> clip matrix, then the tile's atlas rectangle (u0, v0, du, dv).
 * Rows 0..3 are the sun's cascades, the rest local tiles. */
#ifndef SHADOWS_LIB_GLSL
#define SHADOWS_LIB_GLSL

#define SHADOW_TEXELS 5

mat4 shadow_matrix(int row)
{
  int b = SHADOW_TEXELS * row;
  return mat4(shadow_buf[b], shadow_buf[b + 1], shadow_buf[b + 2], shadow_buf[b + 3]);
}

/* Where p falls in tile `row`: false outside it (lit); else `tex` its texel coordinate (texel
 * centres at integers), `z` its window depth less `bias`, [lo, hi] the tile's texels. */
bool shadow_tile_lookup(sampler2D atlas, int row, vec3 p, float bias, out vec2 tex, out float z,
                        out ivec2 lo, out ivec2 hi)
{
  vec4 clip = shadow_matrix(row) * vec4(p, 1.0);
  vec3 ndc = clip.xyz / clip.w;
  tex = vec2(0.0);
  z = 0.0;
  lo = hi = ivec2(0);
  if (any(greaterThan(abs(ndc.xy), vec2(1.0))) || ndc.z > 1.0) {
    return false;
  }
  vec4 rect = shadow_buf[SHADOW_TEXELS * row + 4];
  vec2 size = vec2(textureSize(atlas, 0));
  tex = (rect.xy + (ndc.xy * 0.5 + 0.5) * rect.zw) * size - 0.5;
  z = ndc.z * 0.5 + 0.5 - bias;
  lo = ivec2(rect.xy * size);
  hi = ivec2((rect.xy + rect.zw) * size) - 1;
  return true;
}

/* Fraction of light reaching p (1 lit, 0 shadowed): 4 x 4 texels, a 1-2-1 tent of bilinear PCF
 * taps inside the tile, comparing window depths with `bias`. */
float shadow_tile_visibility(sampler2D atlas, int row, vec3 p, float bias)
{
  vec2 tex;
  float z;
  ivec2 lo, hi;
  if (!shadow_tile_lookup(atlas, row, p, bias, tex, z, lo, hi)) {
    return 1.0;
  }
  vec2 base = floor(tex);
  vec2 f = tex - base;
  /* weights of the 4 texel columns: bilinear taps at -1, 0, +1 texels weighted 1, 2, 1 (sum 4) */
  vec4 wx = vec4(1.0 - f.x, 2.0 - f.x, 1.0 + f.x, f.x);
  vec4 wy = vec4(1.0 - f.y, 2.0 - f.y, 1.0 + f.y, f.y);
  float sum = 0.0;
  for (int j = 0; j < 4; j++) {
    for (int i = 0; i < 4; i++) {
      ivec2 t = clamp(ivec2(base) + ivec2(i - 1, j - 1), lo, hi);
      float d = texelFetch(atlas, t, 0).r;
      sum += (z <= d ? 1.0 : 0.0) * wx[i] * wy[j];
    }
  }
  return sum / 16.0;
}

/* shadow_tile_visibility with one bilinear PCF tap (2 x 2 texels): the fog's froxels, which average
 * 8 such taps over the froxel anyway (a quarter of the texel fetches of the tent). */
float shadow_tile_visibility_bilinear(sampler2D atlas, int row, vec3 p, float bias)
{
  vec2 tex;
  float z;
  ivec2 lo, hi;
  if (!shadow_tile_lookup(atlas, row, p, bias, tex, z, lo, hi)) {
    return 1.0;
  }
  vec2 base = floor(tex);
  vec2 f = tex - base;
  float s00 = z <= texelFetch(atlas, clamp(ivec2(base), lo, hi), 0).r ? 1.0 : 0.0;
  float s10 = z <= texelFetch(atlas, clamp(ivec2(base) + ivec2(1, 0), lo, hi), 0).r ? 1.0 : 0.0;
  float s01 = z <= texelFetch(atlas, clamp(ivec2(base) + ivec2(0, 1), lo, hi), 0).r ? 1.0 : 0.0;
  float s11 = z <= texelFetch(atlas, clamp(ivec2(base) + ivec2(1, 1), lo, hi), 0).r ? 1.0 : 0.0;
  return mix(mix(s00, s10, f.x), mix(s01, s11, f.x), f.y);
}

/* The sun cascade for a view depth (-1 beyond the last). */
int shadow_cascade(float view_depth, vec4 split_far)
{
  for (int c = 0; c < 4; c++) {
    if (view_depth <= split_far[c]) {
      return c;
    }
  }
  return -1;
}

/* Cube face (tile offset 0..5: +X -X +Y -Y +Z -Z) for a point light's direction to p. */
int shadow_cube_face(vec3 d)
{
  vec3 a = abs(d);
  if (a.x >= a.y && a.x >= a.z) {
    return d.x > 0.0 ? 0 : 1;
  }
  if (a.y >= a.z) {
    return d.y > 0.0 ? 2 : 3;
  }
  return d.z > 0.0 ? 4 : 5;
}

#endif /* SHADOWS_LIB_GLSL */
