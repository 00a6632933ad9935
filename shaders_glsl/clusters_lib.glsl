/* Clustered light lists: screen tiles x CLUSTER slices logarithmic in view depth.
 * Numpy twin: core/clusters.py (cluster_index, slice_of_depth, cull_lights, pack_clusters).
 *   u_cluster = (tile_px, tiles_x, tiles_y, slices); u_depth_params = (near, far, log(far / near), _)
 *   cluster_grid_buf (vec4[]): (first index, count, _, _) of cluster (tile_y * tiles_x + tile_x, slice)
 *   at slice * tiles_x * tiles_y + tile; cluster_items_buf (float[]): the light indices */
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

int cluster_item(int i)
{
  return int(cluster_items_buf[i] + 0.5);
}

/* (first, count) of the cluster at `texel` (cluster_texel's result) */
ivec2 cluster_range(ivec2 texel, vec4 cluster)
{
  vec2 oc = cluster_grid_buf[texel.y * int(cluster.y) * int(cluster.z) + texel.x].xy;
  return ivec2(int(oc.x + 0.5), int(oc.y + 0.5));
}

#endif /* CLUSTERS_LIB_GLSL */
