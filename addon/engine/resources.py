"""Shader resources as reusable groups (the spirit of EEVEE's create-info `additional_info`).

A `ResourceGroup` lists samplers (type, name), push constants, defines and the vertex stage's
inputs and interface, without slots; `compose` builds a shaders.ShaderDesc from groups, giving
samplers consecutive slots in group order and merging the rest, and `features` become
compile-time defines (`FEATURE_<NAME> 1`). A group is declared once and every shader that needs
it names it, so adding an input to the lighting adds it to the deferred and the forward shaders
alike, and the sampler budget (`sampler_count`) is checked where the shaders are declared.
"""
import dataclasses

from . import shaders
from ...core import shadow_plan

__all__ = ("ResourceGroup", "compose", "sampler_count", "MAX_SAMPLERS", "GEOMETRY", "MATERIAL", "VIEW",
           "LIGHTING", "MATERIAL_SAMPLER_NAMES")

MAX_SAMPLERS = 16        # what OpenGL guarantees per fragment stage (GL_MAX_TEXTURE_IMAGE_UNITS >= 16)


@dataclasses.dataclass(frozen=True)
class ResourceGroup:
    name: str
    samplers: tuple = ()         # ((type, name), ...)
    push_constants: tuple = ()   # ((type, name) | (type, name, size), ...)
    defines: tuple = ()          # ((name, value), ...)
    vertex_in: tuple = ()
    interface: tuple = ()


def compose(name, vertex, fragment, groups, features=(), **resources):
    """A ShaderDesc from `groups` (samplers numbered from 0 in group order), `features` as
    FEATURE_* defines and any further ShaderDesc fields in `resources` (fragment_out, ...)."""
    samplers, push, defines, vertex_in, interface = [], [], [], [], []
    seen = set()
    for g in groups:
        for typ, sname in g.samplers:
            if sname in seen:
                raise ValueError(f"{name}: sampler {sname!r} comes from two groups")
            seen.add(sname)
            samplers.append((len(samplers), typ, sname))
        push.extend(row for row in g.push_constants if row not in push)
        defines.extend(row for row in g.defines if row not in defines)
        vertex_in.extend(row for row in g.vertex_in if row not in vertex_in)
        interface.extend(row for row in g.interface if row not in interface)
    defines.extend((f"FEATURE_{f.upper()}", 1) for f in features)
    if vertex is None:
        vertex, vertex_in, interface = ("fullscreen_vert.glsl", list(shaders.FULLSCREEN_VERTEX_IN),
                                        list(shaders.FULLSCREEN_INTERFACE))
        resources.setdefault("fragment_out", ((0, "VEC4", "out_color"),))
    return shaders.ShaderDesc(name=name, vertex=vertex, fragment=fragment, samplers=tuple(samplers),
                              push_constants=tuple(push), defines=tuple(defines), vertex_in=tuple(vertex_in),
                              interface=tuple(interface), **resources)


def sampler_count(desc):
    return len(desc.samplers)


GEOMETRY = ResourceGroup(
    "geometry",
    vertex_in=((0, "VEC3", "pos"), (1, "VEC3", "nor"), (2, "VEC2", "uv")),
    interface=(("VEC3", "v_pos"), ("VEC3", "v_nor"), ("VEC2", "v_uv")),
    push_constants=(("MAT4", "u_model"), ("MAT4", "u_normal_matrix"), ("MAT4", "u_view_proj")))

MATERIAL_SAMPLER_NAMES = ("t_base", "t_metallic", "t_roughness", "t_normal", "t_emission", "t_alpha")
MATERIAL = ResourceGroup(
    "material",
    samplers=tuple(("FLOAT_2D", n) for n in MATERIAL_SAMPLER_NAMES),
    push_constants=(("VEC4", "u_base"), ("VEC4", "u_params"), ("VEC3", "u_f0"), ("VEC4", "u_emission"),
                    ("INT", "u_tex_mask"), ("INT", "u_alpha_mask"), ("INT", "u_premul_mask"), ("FLOAT", "u_alpha_clip")))

VIEW = ResourceGroup("view", push_constants=(("MAT4", "u_inv_view"), ("VEC3", "u_cam_pos"), ("INT", "u_ortho")))

LIGHTING = ResourceGroup(
    "lighting",
    samplers=(("FLOAT_2D", "lights"), ("FLOAT_2D", "cluster_grid"), ("FLOAT_2D", "cluster_items"),
              ("FLOAT_2D", "ies_tables"), ("DEPTH_2D", "sun_atlas"), ("DEPTH_2D", "local_atlas"),
              ("FLOAT_2D", "shadow_mats"), ("FLOAT_2D", "sky_sh"), ("FLOAT_2D", "dfg_lut")),
    push_constants=(("VEC4", "u_cluster"), ("VEC4", "u_depth_params"), ("INT", "u_n_suns"), ("INT", "u_sun_shadow"),
                    ("VEC4", "u_splits"), ("VEC4", "u_cascade_texel")),
    defines=(("IES_PHI", shadow_plan.IES_PHI), ("DEBUG_MAX_LIGHTS", 16)))
