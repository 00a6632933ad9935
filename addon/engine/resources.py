"""Shader resources as reusable groups (the spirit of EEVEE's create-info `additional_info`).

A `ResourceGroup` lists samplers (type, name), storage buffers (type, name), uniform blocks
(struct, name) with the typedef file of their structs, push constants, defines and the vertex
stage's inputs and interface, without slots; `compose` builds a shaders.ShaderDesc from groups,
giving samplers, storage buffers and uniform blocks consecutive slots in group order and merging
the rest, and `features` become compile-time defines (`FEATURE_<NAME> 1`).

Per-frame constants of the lit passes go in the `frame_data` uniform block (`frame_block`), the
per-light data (lights, IES tables, cluster lists, shadow tiles) in storage buffers, so the
samplers are left for textures: the lighting group takes 4 of the 16 OpenGL guarantees. A group is declared once and every shader that needs
it names it, so adding an input to the lighting adds it to the deferred and the forward shaders
alike, and the sampler budget (`sampler_count`) is checked where the shaders are declared.
"""
import dataclasses

import numpy as np

from . import shaders
from ...core import shadow_plan

__all__ = ("ResourceGroup", "compose", "sampler_count", "MAX_SAMPLERS", "GEOMETRY", "MATERIAL", "LIGHTING",
           "MATERIAL_SAMPLER_NAMES", "FRAME", "pack_frame_data", "frame_block", "pack_material_data", "uniform_buffer",
           "storage_buffer", "FRAME_DATA_FLOATS", "MATERIAL_DATA_FLOATS", "SKY", "SKY_DATA_FLOATS", "pack_sky_data")

MAX_SAMPLERS = 16        # what OpenGL guarantees per fragment stage (GL_MAX_TEXTURE_IMAGE_UNITS >= 16)


@dataclasses.dataclass(frozen=True)
class ResourceGroup:
    name: str
    samplers: tuple = ()         # ((type, name), ...)
    storage_bufs: tuple = ()     # ((GLSL type, "name[]"), ...), read-only
    uniform_bufs: tuple = ()     # ((struct type, name), ...)
    typedef: str = None          # the .glsl file declaring the uniform blocks' structs
    push_constants: tuple = ()   # ((type, name) | (type, name, size), ...)
    defines: tuple = ()          # ((name, value), ...)
    vertex_in: tuple = ()
    interface: tuple = ()


def compose(name, vertex, fragment, groups, features=(), **resources):
    """A ShaderDesc from `groups` (samplers numbered from 0 in group order), `features` as
    FEATURE_* defines and any further ShaderDesc fields in `resources` (fragment_out, ...)."""
    samplers, push, defines, vertex_in, interface, ssbos, ubos, typedefs = [], [], [], [], [], [], [], []
    seen = set()
    for g in groups:
        for typ, sname in g.samplers:
            if sname in seen:
                raise ValueError(f"{name}: sampler {sname!r} comes from two groups")
            seen.add(sname)
            samplers.append((len(samplers), typ, sname))
        ssbos.extend((len(ssbos) + i, typ, bname, ("READ",)) for i, (typ, bname) in enumerate(g.storage_bufs))
        ubos.extend((len(ubos) + i, typ, bname) for i, (typ, bname) in enumerate(g.uniform_bufs))
        if g.typedef and g.typedef not in typedefs:
            typedefs.append(g.typedef)
        push.extend(row for row in g.push_constants if row not in push)
        defines.extend(row for row in g.defines if row not in defines)
        vertex_in.extend(row for row in g.vertex_in if row not in vertex_in)
        interface.extend(row for row in g.interface if row not in interface)
    if len(typedefs) > 1:
        raise ValueError(f"{name}: one typedef file per shader, got {typedefs}")
    defines.extend((f"FEATURE_{f.upper()}", 1) for f in features)
    if vertex is None:
        vertex, vertex_in, interface = ("fullscreen_vert.glsl", list(shaders.FULLSCREEN_VERTEX_IN),
                                        list(shaders.FULLSCREEN_INTERFACE))
        resources.setdefault("fragment_out", ((0, "VEC4", "out_color"),))
    return shaders.ShaderDesc(name=name, vertex=vertex, fragment=fragment, samplers=tuple(samplers),
                              storage_bufs=tuple(ssbos), uniform_bufs=tuple(ubos),
                              typedef_source=typedefs[0] if typedefs else None,
                              push_constants=tuple(push), defines=tuple(defines), vertex_in=tuple(vertex_in),
                              interface=tuple(interface), **resources)


def sampler_count(desc):
    return len(desc.samplers)


BLOCKS = "engine_blocks_lib.glsl"       # the structs of every uniform block

# per draw: 128 bytes of push constants, the minimum every backend supports (the normal matrix
# is the vertex shader's: transpose(inverse(mat3(u_model))))
GEOMETRY = ResourceGroup(
    "geometry",
    vertex_in=((0, "VEC3", "pos"), (1, "VEC3", "nor"), (2, "VEC2", "uv0"), (3, "VEC2", "uv1"), (4, "VEC2", "uv2"),
               (5, "VEC2", "uv3"), (6, "VEC4", "col0"), (7, "VEC4", "col1"), (8, "VEC4", "tan"), (9, "VEC3", "gen")),
    # 14 varying vectors (15 is what OpenGL guarantees): UVs in pairs, the object's location in the
    # w of its matrix columns, the mirror sign in v_gen.w (material_lib.glsl unpacks them)
    interface=(("VEC3", "v_pos"), ("VEC3", "v_nor"), ("VEC4", "v_uv01"), ("VEC4", "v_uv23"), ("VEC4", "v_col0"),
               ("VEC4", "v_col1"), ("VEC4", "v_tan"), ("VEC4", "v_gen4"), ("VEC3", "v_obj"), ("flat", "VEC4", "v_m0"),
               ("flat", "VEC4", "v_m1"), ("flat", "VEC4", "v_m2"), ("flat", "VEC4", "v_eye"),
               ("flat", "VEC4", "v_objinfo")),
    push_constants=(("MAT4", "u_model"), ("MAT4", "u_view_proj")))

# the generated material code's images and lookup tables (node_compiler.IMAGE_SAMPLER_NAMES)
MATERIAL_SAMPLER_NAMES = tuple(f"t_img{i}" for i in range(4)) + ("t_lut",)
MATERIAL = ResourceGroup(
    "material",
    samplers=tuple(("FLOAT_2D", n) for n in MATERIAL_SAMPLER_NAMES),
    uniform_bufs=(("MaterialData", "material_data"),), typedef=BLOCKS)

# the FrameData block alone (passes that need the camera but not the lights)
FRAME = ResourceGroup("frame", uniform_bufs=(("FrameData", "frame_data"),), typedef=BLOCKS)

LIGHTING = ResourceGroup(
    "lighting",
    samplers=(("DEPTH_2D", "sun_atlas"), ("DEPTH_2D", "local_atlas"), ("FLOAT_2D", "dfg_lut"), ("FLOAT_2D", "env_atlas"),
              ("FLOAT_2D", "cloud_shadow_tx"), ("FLOAT_2D", "refl_atlas")),
    storage_bufs=(("vec4", "lights_buf[]"), ("float", "ies_buf[]"), ("vec4", "cluster_grid_buf[]"),
                  ("float", "cluster_items_buf[]"), ("vec4", "shadow_buf[]"), ("vec4", "sky_sh_buf[]"),
                  ("vec4", "cloud_shadow_buf[]"), ("vec4", "probe_buf[]")),
    uniform_bufs=(("FrameData", "frame_data"),), typedef=BLOCKS,
    defines=(("IES_PHI", shadow_plan.IES_PHI), ("IES_THETA", shadow_plan.IES_THETA), ("DEBUG_MAX_LIGHTS", 16)))

SKY = ResourceGroup(
    "sky", samplers=(("FLOAT_2D", "lut_r"), ("FLOAT_2D", "lut_m"), ("FLOAT_2D", "lut_t"), ("FLOAT_2D", "star_map")),
    uniform_bufs=(("SkyData", "sky_data"),), typedef=BLOCKS)

# std140 SkyData (engine_blocks_lib.glsl): 9 vec4, 1 mat4
SKY_DATA_FLOATS = 9 * 4 + 16


def pack_sky_data(frame, sun_count):
    """The SkyData block of a core.sky.SkyFrame (its texel column from sun_u)."""
    out = np.zeros(SKY_DATA_FLOATS, np.float32)
    vecs = ((*frame.sun_dir, frame.g0), (*frame.ground_rgb, frame.g1),
            (frame.row0, frame.row1, frame.slice_mix, frame.sun_u * sun_count - 0.5),
            (*frame.sun_disk_rgb, frame.sun_radius), (*frame.moon_dir, frame.moon_radius),
            (*frame.moon_lit_rgb, frame.overcast_amount), (*frame.moon_shine_rgb, frame.exposure),
            (*frame.overcast_zenith_rgb, frame.star_scale), (*frame.overcast_ground_rgb, 0.0))
    for k, v in enumerate(vecs):
        out[4 * k:4 * k + 4] = v
    m = np.eye(4)
    m[:3, :3] = np.asarray(frame.star_matrix, np.float64)
    out[36:52] = m.T.ravel()
    return out


# std140 FrameData (shaders_glsl/engine_blocks_lib.glsl): 3 mat4, 5 vec4, 2 ivec4
FRAME_DATA_FLOATS = 3 * 16 + 5 * 4 + 2 * 4


def pack_frame_data(view, inv_proj, cluster, depth_params, splits, cascade_texel, n_suns, sun_shadow, ortho,
                    debug=0, transparent=0, env=0, env_scale=1.0):
    """The FrameData block as float32 words (matrices column by column, ints bit-cast)."""
    out = np.zeros(FRAME_DATA_FLOATS, np.float32)
    view = np.asarray(view, np.float64)
    inv_view = np.linalg.inv(view)
    for k, m in enumerate((view, inv_view, np.asarray(inv_proj, np.float64))):
        out[16 * k:16 * (k + 1)] = m.T.ravel()
    vecs = (tuple(inv_view[:3, 3]) + (float(env_scale),), cluster, depth_params, splits, cascade_texel)
    for k, v in enumerate(vecs):
        out[48 + 4 * k:52 + 4 * k] = v
    out[68:76] = np.array([n_suns, sun_shadow, ortho, debug, transparent, env, 0, 0], np.int32).view(np.float32)
    return out


NO_LIGHTS = {"cluster": (1.0, 1.0, 1.0, 1.0), "depth_params": (1.0, 2.0, 1.0, 0.0), "splits": (0.0,) * 4,
             "cascade_texel": (0.0,) * 4, "n_suns": 0, "sun_shadow": 0}


def frame_block(frame, light_params=None, debug=0, transparent=0, env=None):
    """A GPUUniformBuf with this frame's FrameData: its camera, the cull pass's `light_params`
    (none: the camera only) and the sky environment (`env`, passes/sky_env.SkyEnv)."""
    light_params = light_params or NO_LIGHTS
    data = pack_frame_data(frame.view, np.linalg.inv(frame.proj_jittered), light_params["cluster"],
                           light_params["depth_params"], light_params["splits"], light_params["cascade_texel"],
                           light_params["n_suns"], light_params["sun_shadow"], int(frame.camera.ortho), debug,
                           transparent, int(bool(env is not None and env.valid)),
                           env.intensity if env is not None else 1.0)
    return uniform_buffer(data)


MATERIAL_DATA_FLOATS = (1 + 128) * 4


def pack_material_data(clip, values):
    """The MaterialData block (engine_blocks_lib.glsl): the alpha threshold (or -1) and the node
    values ((N, 4), N <= 128, node_compiler.Program.values)."""
    out = np.zeros(MATERIAL_DATA_FLOATS, np.float32)
    out[0] = clip
    v = np.asarray(values, np.float32).reshape(-1)
    out[4:4 + len(v)] = v[:MATERIAL_DATA_FLOATS - 4]
    return out


def uniform_buffer(words):
    import gpu
    a = np.ascontiguousarray(words, np.float32)
    return gpu.types.GPUUniformBuf(gpu.types.Buffer("FLOAT", a.size, a))


def storage_buffer(array):
    """A read-only GPUStorageBuf of float32 words (at least one)."""
    import gpu
    a = np.ascontiguousarray(np.asarray(array, np.float32).ravel())
    if a.size == 0:
        a = np.zeros(1, np.float32)
    return gpu.types.GPUStorageBuf(gpu.types.Buffer("FLOAT", a.size, a))
