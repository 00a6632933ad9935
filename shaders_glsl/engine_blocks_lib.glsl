/* The engine's std140 uniform blocks (the shader's typedef source; declared by the create-info
 * groups of addon/engine/resources.py, packed by resources.pack_frame_data / pack_material_data):
 *   frame_data     FrameData, per frame: camera, clusters, cascades, flags (LIGHTING group; aux)
 *   material_data  MaterialData, per material: Principled values and texture masks (MATERIAL)
 *   sky_data       SkyData, per frame: core.sky.SkyFrame's constants (SKY; sky_lib.glsl) */
#ifndef ENGINE_BLOCKS_LIB_GLSL
#define ENGINE_BLOCKS_LIB_GLSL

struct FrameData {
  mat4 view;            /* world -> view */
  mat4 inv_view;        /* view -> world (camera position in column 3) */
  mat4 inv_proj;        /* clip -> view of the jittered projection */
  vec4 cam_pos;         /* xyz: camera position (world); w: the sky environment's intensity scale */
  vec4 cluster;         /* tile_px, tiles_x, tiles_y, slices */
  vec4 depth_params;    /* near, far, log(far / near), depth offset */
  vec4 splits;          /* far view depth of each sun cascade */
  vec4 cascade_texel;   /* world size of a shadow texel per cascade */
  ivec4 flags;          /* suns, first sun shadowed, orthographic, debug view */
  ivec4 flags2;         /* film transparent, sky environment atlas valid, 0, 0 */
};

struct MaterialData {
  vec4 base;            /* base colour rgb, alpha */
  vec4 params;          /* metallic, roughness, transmission, normal map strength */
  vec4 f0;              /* dielectric F0 rgb, 0 */
  vec4 emission;        /* emission rgb, the emission texture's strength */
  ivec4 masks;          /* MAT_TEX_* bits: textured, Alpha output used, premultiplied colour; 0 */
  vec4 clip;            /* alpha threshold (or -1), 0, 0, 0 */
};

struct SkyData {
  vec4 sun_dir;         /* unit sun direction (world), phaseM g of the lower haziness slice */
  vec4 ground;          /* ground radiance below the horizon (clear sky), g of the upper slice */
  vec4 slices;          /* first table row of the lower / upper slice, slice mix, sun column (texels) */
  vec4 sun_disk;        /* disk centre radiance (exposed), angular radius (rad) */
  vec4 moon_dir;        /* unit moon direction, angular radius (rad) */
  vec4 moon_lit;        /* moon E (2p/pi) c(g) (exposed), overcast amount */
  vec4 moon_shine;      /* earthshine term (exposed), exposure */
  vec4 overcast_zenith; /* CIE overcast zenith radiance Lzoc, star scale */
  vec4 overcast_ground; /* ground under an overcast sky, 0 */
  mat4 star_matrix;     /* world -> equatorial (upper 3 x 3) */
};

#endif /* ENGINE_BLOCKS_LIB_GLSL */
