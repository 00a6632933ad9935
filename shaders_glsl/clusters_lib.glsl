/* Clustered light lists: screen tiles x CLUSTER slices logarithmic in view depth.
 * Numpy twin: core/clusters.py (cluster_index, slice_of_depth, cull_lights, pack_clusters).
 *   u_cluster = (tile_px, tiles_x, tiles_y, slices); u_depth_params = (near, far, log(far / near), _)
 *   grid texture: texel (tile_y * tiles_x + tile_x, slice) = (first index, count)
 *   items texture: light index i at texel (i % width, i / width) */
#ifndef CLUSTERS_LIB_GLSL
#define CLUSTERS_LIB_GLSL

int cluster_slice(float view_depth, vec4 depth_params, float slices)
{
  float s = floor(log(max(view_depth, 1e-9) / depth_params.x) / depth_params.z * slices);
  return int(clamp(s, 0.0, slices - 1.0));
}

ivec2 cluster_texel(vec2 frag_xy, float view_depth, vec4 cluster, vec4 depth_params)
{
  ivec2 tile = ivec2(floor(frag_xy / cluster.x));
  tile = clamp(tile, ivec2(0), ivec2(int(cluster.y) - 1, int(cluster.z) - 1));
  return ivec2(tile.y * int(cluster.y) + tile.x, cluster_slice(view_depth, depth_params, cluster.w));
}

int cluster_item(sampler2D items, int i)
{
  int w = textureSize(items, 0).x;
  return int(texelFetch(items, ivec2(i % w, i / w), 0).r + 0.5);
}

#endif /* CLUSTERS_LIB_GLSL */
