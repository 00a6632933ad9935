"""cull: clustered light culling on the CPU (core.clusters: screen tiles x 32 log depth slices)
and the lights' buffers; writes `lights` (the lighting inputs every lit shader binds, except the
shadow maps: storage buffers of the lights, IES tables and cluster lists; the BRDF table; the sky's SH
is sky_env's), `light_params` (what the frame's FrameData block needs from the lights and the
clusters) and `clusters` (the grid and the per-cluster light counts, for tests and the debug
view)."""
import dataclasses

import numpy as np

from ..frame_graph import Bindings, RenderPass
from ..resources import storage_buffer
from ....core import clusters, shadow_plan


@dataclasses.dataclass
class ClusterLists:
    grid: object            # core.clusters grid
    counts: np.ndarray      # lights per cluster


class LightCullPass(RenderPass):
    name = "cull"
    reads = ("scene", "settings", "targets", "gpu_scene", "camera", "scene_plan", "cascade_plan")
    writes = ("lights", "light_params", "clusters")

    def sync_target(self, frame):
        return None

    def __init__(self):
        self.scene_key = self.cluster_key = None
        self.scene_textures = self.scene_buffers = self.cluster_buffers = None
        self.cluster_params = None
        self.lists = None

    def run(self, frame):
        plan = frame.read("scene_plan")
        settings = frame.read("settings")
        if frame.scene_key != self.scene_key:          # lights, IES tables, the world: the scene only
            self.scene_key = frame.scene_key
            self.scene_buffers = {"lights_buf": storage_buffer(plan.light_rows),
                                  "ies_buf": storage_buffer(plan.ies_rows)}
            self.scene_textures = {"dfg_lut": frame.read("gpu_scene").dfg_lut()}
        key = (frame.view_key, frame.read("targets").size, settings.clustered, settings.tile_px)
        if key != self.cluster_key:                    # the clusters: the camera too
            self.cluster_key = key
            self._build_clusters(frame, plan, settings)
        cascades = frame.read("cascade_plan")
        frame.write("lights", Bindings(samplers=dict(self.scene_textures),
                                       buffers=dict(self.scene_buffers, **self.cluster_buffers)))
        frame.write("light_params", dict(self.cluster_params, n_suns=len(plan.suns), sun_shadow=int(plan.sun_shadow),
                                         splits=cascades.split_far, cascade_texel=cascades.cascade_texel))
        frame.write("clusters", self.lists)

    def _build_clusters(self, frame, plan, settings):
        cam = frame.read("camera")
        w, h = frame.read("targets").size
        near, far, offset = shadow_plan.cluster_depth_range(cam.near, cam.far)
        grid = clusters.make_grid(w, h, near, far, tile_px=settings.tile_px, slices=settings.slices)
        local = plan.local_lights
        if local:
            pos = np.array([l.position for l in local])
            view_pos = (frame.view[:3, :3] @ pos.T).T + frame.view[:3, 3]
            view_pos[:, 2] -= offset          # cluster depth = view depth + offset
            # without clustering every cluster lists every light (the reference the tests compare with)
            radii = np.array(plan.radii) if settings.clustered else np.full(len(local), np.inf)
            offsets, counts, indices = clusters.cull_lights(grid, shadow_plan.offset_projection(frame.proj, offset),
                                                            view_pos, radii)
            indices = indices + len(plan.suns)
        else:
            n = grid.tiles_x * grid.tiles_y * grid.slices
            offsets = counts = np.zeros(n, np.int32)
            indices = np.zeros(0, np.int32)
        grid_tex, items = clusters.pack_clusters(offsets, counts, indices)
        tiles = grid.tiles_x * grid.tiles_y
        g = np.zeros((grid.slices, tiles, 4), np.float32)
        g[..., :2] = grid_tex.reshape(grid.slices, tiles, 2)
        self.cluster_buffers = {"cluster_grid_buf": storage_buffer(g), "cluster_items_buf": storage_buffer(items)}
        self.cluster_params = {"cluster": (grid.tile_px, grid.tiles_x, grid.tiles_y, grid.slices),
                               "depth_params": (near, far, float(np.log(far / near)), offset)}
        self.lists = ClusterLists(grid=grid, counts=counts)
