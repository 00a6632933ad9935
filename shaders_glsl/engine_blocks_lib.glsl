/* The engine's std140 uniform blocks (the shader's typedef source; declared by the create-info
 * groups of addon/engine/resources.py, packed by resources.pack_frame_data / pack_material_data):
 *   frame_data     FrameData, per frame: camera, clusters, cascades, flags (LIGHTING group; aux)
 *   material_data  MaterialData, per material: the alpha clip and the node values (MATERIAL)
 *   sky_data       SkyData, per frame: core.sky.SkyFrame's constants (SKY; sky_lib.glsl)
 *   cloud_data     CloudData, per cloud state: the layer, octaves, lights, ETM maps, march
 *                  (addon/engine/cloud_dome.py CLOUDS, pack_cloud_data; clouds_lib.glsl)
 *   ssr_data       SsrData, per frame: the screen-space reflections' camera and march
 *                  (addon/engine/passes/ssr.py SSR, pack_ssr_data; ssr_lib.glsl)
 *   fog_history    FogHistory, per frame: the froxels' jitter and their history's reprojection
 *                  (addon/engine/passes/fog.py pack_fog_history; fog_froxel_comp.glsl) */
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

#define MAT_VALUES 128     /* addon/engine/node_compiler.py MAX_VALUES */
struct MaterialData {
  vec4 clip;            /* alpha threshold (or -1), 0, 0, 0 */
  vec4 v[MAT_VALUES];   /* the node tree's values (node_compiler.Program.values) */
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

/* core.clouds / core.cloud_etm constants of one cloud state (clouds_lib.glsl). Lights: at most
 * CLOUD_MAX_LIGHTS (the sun, the moon), each with its ETM (etm_coeffs<l>, etm_range<l>). */
struct CloudData {
  vec4 layer;           /* base, top (metres above sea level), radius (m), sigma_max (1/m) */
  vec4 shape;           /* theta(coverage), sum of the octaves' amplitudes, albedo, 1 if empty */
  vec4 octave[7];       /* uvw offset (seed + wind, mod 1), scale (1 / tile metres) */
  vec4 octave_amp[2];   /* the 7 amplitudes */
  ivec4 octave_channel[2]; /* the 7 noise channels */
  vec4 phase;           /* HG lobes: g0, w0, g1, w1 (w1 = 0: one lobe) */
  vec4 ms;              /* Wrenninge octaves: a, b, c, 0 */
  vec4 sky_above;       /* rgb sky radiance for the ambient, 0 */
  vec4 ground_below;    /* rgb ground radiance, 0 */
  vec4 origin;          /* the march origin (dome: 0, 0, camera altitude), 0 */
  vec4 light_dir[2];    /* unit, towards the light */
  vec4 light_colour[2]; /* irradiance rgb */
  vec4 etm_u[2];        /* core.cloud_etm.ETM.world_to_light() rows: u, v, depth */
  vec4 etm_v[2];
  vec4 etm_s[2];
  ivec4 counts;         /* lights, march steps, multiple-scattering octaves, dome size */
};

struct SsrData {
  mat4 proj;            /* view -> clip of this frame (jittered): the march projects with it */
  mat4 prev_from_view;  /* this frame's view space -> the previous frame's clip (unjittered) */
  vec4 params;          /* max ray distance (m), thickness (x view distance), pixels per metre at 1 m, 0 */
  ivec4 flags;          /* frame index (noise), history valid, orthographic, 0 */
};

struct FogHistory {
  mat4 prev_from_view;  /* this frame's view space -> the previous frame's clip (unjittered) */
  vec4 jitter;          /* the froxels' offset (x, y, slice; froxels: core.fog.froxel_jitter), w: this frame's weight (1: no history) */
  vec4 depth;           /* orthographic (1) or not, the projection's [2][2] and [3][2] (an ortho depth from ndc z), 0 */
  vec4 prev_jitter;     /* the previous frame's grid offset (x, y; froxels), 0, 0 */
};

#endif /* ENGINE_BLOCKS_LIB_GLSL */
