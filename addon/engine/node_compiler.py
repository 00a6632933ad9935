"""A material's node tree compiled into the engine's GLSL, the way EEVEE does it: a code generator
over the node graph.

`compile_material(mat)` walks the tree from the active Material Output's Surface (node groups
flattened, reroutes and muted nodes followed through, muted links cut) and writes a GLSL function
`Surface material_eval(vec3 P, vec3 N, bool front)` that calls shaders_glsl/nodes_lib.glsl (twin:
core/shader_nodes.py) for every node it meets. What the generated code depends on:

- the graph's STRUCTURE (node kinds, operations, blend modes, links, which image slot, which UV
  map reference) is in the source, and the source's hash keys the compiled shader: materials that
  differ only in values share one shader;
- every unlinked input's VALUE is a slot of the material's uniform block (MaterialData.v[],
  engine_blocks_lib.glsl), filled per material (`Program.values`);
- images are the samplers t_img0..t_img{MAX_IMAGES-1}, sampled by hand (nodes_lib.glsl
  node_image_sample: Closest / Linear / Cubic, REPEAT / EXTEND / CLIP / MIRROR, as Cycles does);
- Color Ramp, RGB Curves and Float Curve become rows of one lookup texture, t_lut (RAMP_SIZE
  entries per row, Cycles' table size, read with Cycles' rgb_ramp_lookup);
- mesh data by reference: UV maps (v_uv0..3, by name; "" is the mesh's render-active map), colour
  and generic attributes (v_col0..1), one tangent set (v_tan, MikkTSpace from the mesh, for a
  Normal Map's UV map), generated coordinates (v_gen), object-space position (v_obj). The mesh's
  vertex buffers are built per `Program.layout`, so reference k of the shader is whatever map the
  material named, whatever order the mesh keeps its maps in.

What the engine cannot compile but Cycles can evaluate on a surface (procedural textures such as
Noise or Voronoi, Blackbody, Ambient Occlusion, Geometry's Pointiness...) is BAKED: the node's
output becomes a `BakeSlot`, an image slot sampled at the mesh's `BAKE_UV` (its render-active UV
map, or core.uv_atlas's polygon atlas for a mesh without one), filled per (material, mesh) from the
Cycles bake addon/node_bake.py made (`bpy.ops.firmament.bake_node_textures`); sync says, per
object, what was baked, what is still to bake and what was approximated.

Shaders are closures with weights: every BSDF the engine draws (Principled, Diffuse, Glossy,
Glass, Refraction) contributes a lobe with a weight, Emission adds light, Transparent adds
see-through weight; Mix Shader and Add Shader combine the weighted sums linearly, so the result is
exact for emission and transparency and a weighted average of parameters for two BSDFs (the engine
shades one lobe per pixel). Anything the engine cannot represent is compiled to a neutral value
and named in `Program.warnings` (never dropped silently); nothing here raises for a tree a user
can build.
"""
import hashlib
import math
import os
import tempfile

import numpy as np

MAX_VALUES = 128          # vec4 slots of MaterialData.v (engine_blocks_lib.glsl MAT_VALUES)
MAX_IMAGES = 4            # t_img0..3 (with t_lut and the lighting, the forward pass keeps 6 of 16 samplers free)
MAX_UVS = 4               # v_uv0..3
MAX_ATTRS = 2             # v_col0..1
RAMP_SIZE = 256           # Cycles' RAMP_TABLE_SIZE
MAX_DEPTH = 64            # node-group nesting and link chains deeper than this are cut (a cycle)

BAKE_UV = "\x00firmament_bake"   # the UV map bakes lie over (sync.extract_mesh): render-active or the atlas
# nodes whose outputs depend on the ray, the light or data a surface bake does not have: never baked
NOT_BAKEABLE = frozenset({"ShaderNodeLightPath", "ShaderNodeCameraData", "ShaderNodeLightFalloff",
                          "ShaderNodeParticleInfo", "ShaderNodeHairInfo", "ShaderNodePointInfo",
                          "ShaderNodeVolumeInfo", "ShaderNodeScript", "ShaderNodeUVAlongStroke",
                          "ShaderNodeOutputAOV", "ShaderNodeOutputLineStyle"})

IMAGE_SAMPLER_NAMES = tuple(f"t_img{i}" for i in range(MAX_IMAGES))
LUT_SAMPLER_NAME = "t_lut"

INTERP = {"Closest": 0, "Linear": 1, "Cubic": 2, "Smart": 2}
EXTENSION = {"REPEAT": 0, "EXTEND": 1, "CLIP": 2, "MIRROR": 3}
MAP_RANGE_INTERP = {"LINEAR": 0, "STEPPED": 1, "SMOOTHSTEP": 2, "SMOOTHERSTEP": 3}

# socket types -> our value kinds
_SOCKET_KIND = {"VALUE": "float", "INT": "float", "BOOLEAN": "float", "VECTOR": "vector", "RGBA": "color",
                "SHADER": "shader", "ROTATION": "vector"}


class BakeSlot:
    """A node output that Cycles bakes for the engine: where it is in the tree (the group nodes'
    names from the top, the node's name, the output's identifier) and what it is."""

    def __init__(self, path, node_name, node_type, output, socket_type, into=""):
        self.into = into                      # what it feeds, for messages ("Roughness of 'Principled BSDF'")
        self.path = tuple(path)
        self.node_name = node_name
        self.node_type = node_type
        self.output = output
        self.socket_type = socket_type        # VALUE / RGBA / VECTOR

    @property
    def name(self):
        return "/".join(self.path + (self.node_name, self.output))

    def __repr__(self):
        return f"BakeSlot({self.name!r})"


class Program:
    """The compiled material: GLSL source, uniform values, images, LUTs, mesh references."""

    def __init__(self):
        self.source = ""
        self.values = np.zeros((0, 4), np.float32)
        self.images = []            # [bpy image or BakeSlot] per t_img slot
        self.bakes = ()             # the BakeSlots among the images (addon/node_bake.py fills them per mesh)
        self.object_values = ()     # (value slot, what) filled per instance (sync.instance_values)
        self.luts = None            # (rows, RAMP_SIZE, 4) float32 or None
        self.uv_names = ()          # v_uv{k} -> UV map name ("" = render-active)
        self.attr_names = ()        # v_col{k} -> attribute name ("" = render colour attribute)
        self.tangent_uv = None      # UV map name of v_tan ("" = render-active), None = unused
        self.warnings = []
        self.uses_alpha = False     # the opacity is not the constant 1
        self.blended = False        # a transmission weight: the forward pass
        self._key = None
        self._dir = None

    @property
    def layout(self):
        """What the mesh's vertex buffers must hold for this program (gpu_scene.mesh_batches)."""
        return (self.uv_names, self.attr_names, self.tangent_uv)

    @property
    def key(self):
        if self._key is None:
            self._key = hashlib.sha1(self.source.encode()).hexdigest()[:16]
        return self._key

    def directory(self):
        """A folder holding the generated material_nodes_lib.glsl (the shader loader's include dir)."""
        if self._dir is None:
            d = os.path.join(_program_root(), self.key)
            path = os.path.join(d, "material_nodes_lib.glsl")
            if not os.path.exists(path):
                os.makedirs(d, exist_ok=True)
                tmp = path + f".tmp-{os.getpid()}"
                with open(tmp, "w", encoding="utf-8") as f:
                    f.write(self.source)
                os.replace(tmp, path)
            self._dir = d
        return self._dir


_ROOT = None


def _program_root():
    """This process's folder of generated material bodies (removed when Blender exits)."""
    global _ROOT
    if _ROOT is None:
        import atexit
        import shutil
        _ROOT = tempfile.mkdtemp(prefix="firmament_materials_")
        atexit.register(shutil.rmtree, _ROOT, True)
    return _ROOT


# ------------------------------------------------------------------------------------------------
# Values and expressions
# ------------------------------------------------------------------------------------------------

def _lit(x):
    x = float(x)
    if not math.isfinite(x):
        x = 0.0
    return repr(x) if "e" not in repr(x) else f"{x:.9e}"


class Expr:
    __slots__ = ("code", "kind")

    def __init__(self, code, kind):
        self.code = code
        self.kind = kind      # "float" | "vector" | "color"


def convert(e, kind):
    """Blender's implicit conversions: float -> vector/colour by splatting, colour -> float by
    luminance, vector -> float by the average, vector <-> colour as is."""
    if e.kind == kind or (e.kind in ("vector", "color") and kind in ("vector", "color")):
        return Expr(e.code, kind)
    if e.kind == "float":
        return Expr(f"vec3({e.code})", kind)
    if kind == "float":
        return Expr(f"node_to_float({e.code})" if e.kind == "color" else f"node_vec_to_float({e.code})", "float")
    raise ValueError(f"cannot convert {e.kind} to {kind}")


class Closure:
    """Weighted sums of the lobes' parameters (GLSL expressions)."""
    FIELDS = (("w", "float"), ("base", "vec3"), ("metal", "float"), ("rough", "float"), ("f0", "vec3"),
              ("trans", "float"), ("nrm", "vec3"), ("emit", "vec3"), ("clear", "float"), ("ms", "float"))

    def __init__(self, **fields):
        for name, typ in self.FIELDS:
            setattr(self, name, fields.get(name, "0.0" if typ == "float" else "vec3(0.0)"))


class _Frame:
    """One level of node-group nesting: the tree and the Group node that instanced it."""

    def __init__(self, tree, group_node=None, parent=None):
        self.tree = tree
        self.group_node = group_node
        self.parent = parent
        self.path = (parent.path + (group_node.name,)) if parent is not None else ()


class Compiler:
    def __init__(self, mat):
        self.mat = mat
        self.lines = []
        self.memo = {}
        self.values = []
        self.images = []
        self.image_index = {}
        self.luts = []
        self.uvs = []
        self.attrs = []
        self.tangent_uv = None
        self.warnings = []
        self.ntmp = 0
        self.warned = set()
        self.uses_alpha = False
        self.blended = False
        self.object_values = []

    # -- bookkeeping ---------------------------------------------------------------------------

    def warn(self, text):
        if text not in self.warned:
            self.warned.add(text)
            self.warnings.append(f"material '{self.mat.name}': {text}")

    def tmp(self, typ, code):
        name = f"t{self.ntmp}"
        self.ntmp += 1
        self.lines.append(f"  {typ} {name} = {code};")
        return name

    def value(self, v, kind):
        """A uniform slot for a constant (float or 3-vector)."""
        if kind == "float":
            vec = (float(v), 0.0, 0.0, 0.0)
        else:
            comps = list(v)[:3] + [0.0] * max(0, 3 - len(list(v)[:3]))
            vec = (float(comps[0]), float(comps[1]), float(comps[2]), 0.0)
        vec = tuple(x if math.isfinite(x) else 0.0 for x in vec)
        if len(self.values) >= MAX_VALUES:
            # the block is full: inline (the shader is then specific to these values)
            return _lit(vec[0]) if kind == "float" else f"vec3({_lit(vec[0])}, {_lit(vec[1])}, {_lit(vec[2])})"
        i = len(self.values)
        self.values.append(vec)
        return f"material_data.v[{i}].x" if kind == "float" else f"material_data.v[{i}].xyz"

    def object_value(self, what):
        """A vec4 uniform slot that sync fills per instance (`what`: ("object_index",),
        ("object_alpha",), ("attribute", type, name)); instances with equal values share a binding."""
        if len(self.values) >= MAX_VALUES:
            self.warn(f"the material's value block is full; {what[-1]} reads as 0")
            return "vec4(0.0)"
        i = len(self.values)
        self.values.append((0.0, 0.0, 0.0, 0.0))
        self.object_values.append((i, what))
        return f"material_data.v[{i}]"

    def uv_ref(self, name):
        name = name or ""
        if name not in self.uvs:
            if len(self.uvs) >= MAX_UVS:
                self.warn(f"more than {MAX_UVS} UV maps are used; '{name}' reads the first")
                return "v_uv0"
            self.uvs.append(name)
        return f"v_uv{self.uvs.index(name)}"

    def attr_ref(self, name):
        name = name or ""
        if name not in self.attrs:
            if len(self.attrs) >= MAX_ATTRS:
                self.warn(f"more than {MAX_ATTRS} attributes are used; '{name}' reads as 0")
                return "vec4(0.0)"
            self.attrs.append(name)
        return f"v_col{self.attrs.index(name)}"

    def image_slot(self, image):
        key = ("bake", image.name) if isinstance(image, BakeSlot) else image.name
        if key not in self.image_index:
            if len(self.images) >= MAX_IMAGES:
                return None
            self.image_index[key] = len(self.images)
            self.images.append(image)
        return self.image_index[key]

    def baked(self, out, frame):
        """The expression of a node output Cycles bakes (a BakeSlot sampled at BAKE_UV), or None
        when the node cannot be baked or the image slots are full (then it reads as 0, warned)."""
        node = out.node
        if node.bl_idname in NOT_BAKEABLE or out.type == "SHADER":
            return None
        slot = BakeSlot(frame.path, node.name, node.bl_idname, out.identifier, out.type,
                        getattr(self, "_consumer", ""))
        i = self.image_slot(slot)
        if i is None:
            self.warn(f"more than {MAX_IMAGES} images and bakes in one material; node '{node.name}' "
                      f"({node.bl_idname}) reads as 0")
            flt = out.type in ("VALUE", "INT", "BOOLEAN")
            return Expr("0.0", "float") if flt else Expr("vec3(0.0)", "color")
        uv = self.uv_ref(BAKE_UV)
        s = self.tmp("vec4", f"node_image_sample({IMAGE_SAMPLER_NAMES[i]}, {uv}, 1, 1)")
        if out.type in ("VALUE", "INT", "BOOLEAN"):
            return Expr(f"{s}.r", "float")
        return Expr(f"{s}.rgb", "color" if out.type == "RGBA" else "vector")

    def lut_row(self, table):
        self.luts.append(np.asarray(table, np.float32).reshape(RAMP_SIZE, 4))
        return len(self.luts) - 1

    # -- links -----------------------------------------------------------------------------------

    def resolve(self, sock, frame, depth=0):
        """The output socket (and its frame) feeding input `sock`, through reroutes, muted nodes
        and group boundaries; None when unlinked."""
        if depth > MAX_DEPTH:
            return None
        if not sock.is_linked:
            return None
        links = [lk for lk in sock.links if lk.is_valid and not getattr(lk, "is_muted", False)]
        if not links:
            return None
        out = links[0].from_socket
        return self._follow_output(out, frame, depth + 1)

    def _follow_output(self, out, frame, depth):
        node = out.node
        if depth > MAX_DEPTH:
            return None
        if node.bl_idname == "NodeReroute":
            return self.resolve(node.inputs[0], frame, depth + 1)
        if node.mute:
            for il in node.internal_links:
                if il.to_socket == out:
                    up = self.resolve(il.from_socket, frame, depth + 1)
                    if up is None:
                        return ("default", il.from_socket, frame)
                    return up
            return ("zero", out, frame)
        if node.bl_idname == "NodeGroupInput":
            if frame.group_node is None:
                return ("zero", out, frame)
            gin = frame.group_node.inputs.get(out.identifier) or _by_identifier(frame.group_node.inputs, out.identifier)
            if gin is None:
                return ("zero", out, frame)
            up = self.resolve(gin, frame.parent, depth + 1)
            return up if up is not None else ("default", gin, frame.parent)
        if node.bl_idname == "ShaderNodeGroup":
            tree = node.node_tree
            if tree is None:
                self.warn(f"node group '{node.name}' has no tree; its outputs read as 0")
                return ("zero", out, frame)
            outs = [n for n in tree.nodes if n.bl_idname == "NodeGroupOutput"]
            gout = [n for n in outs if n.is_active_output] or outs
            if not gout:
                return ("zero", out, frame)
            inner = _by_identifier(gout[0].inputs, out.identifier)
            if inner is None:
                return ("zero", out, frame)
            child = _Frame(tree, node, frame)
            if len(child.path) > MAX_DEPTH:
                return ("zero", out, frame)
            up = self.resolve(inner, child, depth + 1)
            return up if up is not None else ("default", inner, child)
        return ("node", out, frame)

    def input(self, node, name, kind, frame):
        """The expression of `node`'s input `name` (or identifier) converted to `kind`."""
        sock = node.inputs.get(name) if isinstance(name, str) else name
        if sock is None:
            sock = _by_identifier(node.inputs, name)
        if sock is None:
            return Expr("0.0" if kind == "float" else "vec3(0.0)", kind)
        src = self.resolve(sock, frame)
        if src is None:
            return self.default(sock, kind)
        what, out, f = src
        if what == "zero":
            return Expr("0.0" if kind == "float" else "vec3(0.0)", kind)
        if what == "default":
            return self.default(out, kind)
        self._consumer = f"{sock.name} of '{node.name}'"
        e = self.output(out, f)
        if e is None:
            return Expr("0.0" if kind == "float" else "vec3(0.0)", kind)
        if kind == "shader":
            return e
        if isinstance(e, Closure):
            self.warn(f"a shader output feeds a {kind} input of '{node.name}'; reads as 0")
            return Expr("0.0" if kind == "float" else "vec3(0.0)", kind)
        return convert(e, kind)

    def default(self, sock, kind):
        skind = _SOCKET_KIND.get(sock.type)
        if skind == "shader" or kind == "shader":
            return None if kind == "shader" else Expr("0.0" if kind == "float" else "vec3(0.0)", kind)
        if not hasattr(sock, "default_value"):
            return Expr("0.0" if kind == "float" else "vec3(0.0)", kind)
        if getattr(sock, "hide_value", False) and sock.type == "VECTOR":
            # an implicit input (e.g. an image's Vector: the default UV; a BSDF's Normal: N)
            return None
        v = sock.default_value
        if skind == "float":
            e = Expr(self.value(float(v), "float"), "float")
        else:
            e = Expr(self.value(tuple(v)[:3], "vector"), skind or "vector")
        return convert(e, kind)

    def implicit(self, node, name, frame, fallback):
        """An input whose unlinked value is implicit (a texture's Vector, a BSDF's Normal)."""
        sock = node.inputs.get(name)
        if sock is None:
            return fallback
        src = self.resolve(sock, frame)
        if src is None or src[0] != "node":
            return fallback
        e = self.output(src[1], src[2])
        if e is None or isinstance(e, Closure):
            return fallback
        return convert(e, "vector")

    # -- node outputs ----------------------------------------------------------------------------

    def output(self, out, frame):
        key = (frame.path, out.node.name, out.identifier)
        if key in self.memo:
            return self.memo[key]
        self.memo[key] = None          # a cycle reads as 0
        node = out.node
        fn = NODE_TABLE.get(node.bl_idname)
        if fn is None:
            res = self.baked(out, frame)
            if res is not None:
                self.memo[key] = res
                return res
            self.warn(f"node '{node.name}' ({node.bl_idname}) into {getattr(self, '_consumer', 'the output')} is "
                      "not supported; " + ("drawn as no shader" if out.type == "SHADER" else "reads as 0"))
            res = None
        else:
            try:
                outs = fn(self, node, frame)
            except _Unsupported as exc:
                self.warn(str(exc))
                outs = {}
            res = outs.get(out.identifier, outs.get(out.name))
            if res is None and out.type != "SHADER":
                self.warn(f"output '{out.name}' of node '{node.name}' is not supported; reads as 0")
            # every output of this node in one go
            for ident, e in outs.items():
                self.memo[(frame.path, node.name, ident)] = e
        self.memo[key] = res
        return res


class _Unsupported(Exception):
    pass


def _by_identifier(sockets, ident):
    for s in sockets:
        if s.identifier == ident:
            return s
    return None


def _enabled_input(node, prefix, kind_suffix):
    """The Mix / Map Range node's input of the active data type: identifier prefix + suffix."""
    return _by_identifier(node.inputs, prefix + kind_suffix)


# ------------------------------------------------------------------------------------------------
# Nodes
# ------------------------------------------------------------------------------------------------

def _n_value(c, node, frame):
    return {"Value": Expr(c.value(float(node.outputs[0].default_value), "float"), "float")}


def _n_rgb(c, node, frame):
    return {"Color": Expr(c.value(tuple(node.outputs[0].default_value)[:3], "vector"), "color")}


def _n_math(c, node, frame):
    op = node.operation
    a = c.input(node, node.inputs[0], "float", frame).code
    b = c.input(node, node.inputs[1], "float", frame).code
    cc = c.input(node, node.inputs[2], "float", frame).code
    code = f"node_math_{op}({a}, {b}, {cc})"
    if node.use_clamp:
        code = f"clamp({code}, 0.0, 1.0)"
    return {"Value": Expr(c.tmp("float", code), "float")}


def _n_vector_math(c, node, frame):
    op = node.operation
    a = c.input(node, node.inputs[0], "vector", frame).code
    b = c.input(node, node.inputs[1], "vector", frame).code
    cc = c.input(node, node.inputs[2], "vector", frame).code
    s = c.input(node, node.inputs[3], "float", frame).code
    out = {}
    if op in ("DOT_PRODUCT", "DISTANCE", "LENGTH"):
        out["Value"] = Expr(c.tmp("float", f"node_vvalue_{op}({a}, {b}, {cc}, {s})"), "float")
        out["Vector"] = Expr("vec3(0.0)", "vector")
    else:
        out["Vector"] = Expr(c.tmp("vec3", f"node_vmath_{op}({a}, {b}, {cc}, {s})"), "vector")
        out["Value"] = Expr("0.0", "float")
    return out


def _n_mix(c, node, frame):
    dt = node.data_type
    if dt == "FLOAT":
        f = c.input(node, _enabled_input(node, "Factor", "_Float"), "float", frame).code
        if node.clamp_factor:
            f = f"clamp({f}, 0.0, 1.0)"
        a = c.input(node, _enabled_input(node, "A", "_Float"), "float", frame).code
        b = c.input(node, _enabled_input(node, "B", "_Float"), "float", frame).code
        return {"Result_Float": Expr(c.tmp("float", f"mix({a}, {b}, {f})"), "float")}
    if dt == "VECTOR":
        if node.factor_mode == "NON_UNIFORM":
            f = c.input(node, _enabled_input(node, "Factor", "_Vector"), "vector", frame).code
        else:
            f = c.input(node, _enabled_input(node, "Factor", "_Float"), "float", frame).code
        if node.clamp_factor:
            f = f"clamp({f}, 0.0, 1.0)"
        a = c.input(node, _enabled_input(node, "A", "_Vector"), "vector", frame).code
        b = c.input(node, _enabled_input(node, "B", "_Vector"), "vector", frame).code
        return {"Result_Vector": Expr(c.tmp("vec3", f"mix({a}, {b}, {f})"), "vector")}
    if dt == "RGBA":
        f = c.input(node, _enabled_input(node, "Factor", "_Float"), "float", frame).code
        if node.clamp_factor:
            f = f"clamp({f}, 0.0, 1.0)"
        a = c.input(node, _enabled_input(node, "A", "_Color"), "color", frame).code
        b = c.input(node, _enabled_input(node, "B", "_Color"), "color", frame).code
        code = f"node_mix_{node.blend_type}({f}, {a}, {b})"
        if node.clamp_result:
            code = f"clamp({code}, 0.0, 1.0)"
        return {"Result_Color": Expr(c.tmp("vec3", code), "color")}
    raise _Unsupported(f"Mix node '{node.name}' of type {dt} is not supported; reads as 0")


def _n_mix_rgb(c, node, frame):
    # the legacy MixRGB node (files from before 3.4)
    f = c.input(node, "Fac", "float", frame).code
    f = f"clamp({f}, 0.0, 1.0)"
    a = c.input(node, node.inputs[1], "color", frame).code
    b = c.input(node, node.inputs[2], "color", frame).code
    code = f"node_mix_{node.blend_type}({f}, {a}, {b})"
    if node.use_clamp:
        code = f"clamp({code}, 0.0, 1.0)"
    return {"Color": Expr(c.tmp("vec3", code), "color")}


def _n_map_range(c, node, frame):
    interp = MAP_RANGE_INTERP[node.interpolation_type]
    clamp_r = "true" if node.clamp else "false"
    if node.data_type == "FLOAT":
        args = [c.input(node, _by_identifier(node.inputs, ident), "float", frame).code
                for ident in ("Value", "From Min", "From Max", "To Min", "To Max", "Steps")]
        code = f"node_map_range({', '.join(args)}, {interp}, {clamp_r})"
        return {"Result": Expr(c.tmp("float", code), "float")}
    args = [c.input(node, _by_identifier(node.inputs, ident), "vector", frame).code
            for ident in ("Vector", "From_Min_FLOAT3", "From_Max_FLOAT3", "To_Min_FLOAT3", "To_Max_FLOAT3",
                          "Steps_FLOAT3")]
    v = c.tmp("vec3", args[0])
    comps = []
    for i, ax in enumerate("xyz"):
        comps.append(f"node_map_range({v}.{ax}, {args[1]}.{ax}, {args[2]}.{ax}, {args[3]}.{ax}, {args[4]}.{ax}, "
                     f"{args[5]}.{ax}, {interp}, {clamp_r})")
    return {"Vector": Expr(c.tmp("vec3", f"vec3({', '.join(comps)})"), "vector")}


def _n_clamp(c, node, frame):
    v = c.input(node, "Value", "float", frame).code
    a = c.input(node, "Min", "float", frame).code
    b = c.input(node, "Max", "float", frame).code
    code = f"node_clamp_range({v}, {a}, {b})" if node.clamp_type == "RANGE" else f"min(max({v}, {a}), {b})"
    return {"Result": Expr(c.tmp("float", code), "float")}


def _n_invert(c, node, frame):
    f = c.input(node, "Fac", "float", frame).code
    col = c.input(node, "Color", "color", frame).code
    return {"Color": Expr(c.tmp("vec3", f"node_invert({f}, {col})"), "color")}


def _n_gamma(c, node, frame):
    col = c.input(node, "Color", "color", frame).code
    g = c.input(node, "Gamma", "float", frame).code
    return {"Color": Expr(c.tmp("vec3", f"node_gamma({col}, {g})"), "color")}


def _n_bright_contrast(c, node, frame):
    col = c.input(node, "Color", "color", frame).code
    b = c.input(node, "Bright", "float", frame).code
    k = c.input(node, "Contrast", "float", frame).code
    return {"Color": Expr(c.tmp("vec3", f"node_bright_contrast({col}, {b}, {k})"), "color")}


def _n_hsv(c, node, frame):
    args = [c.input(node, n, "float", frame).code for n in ("Hue", "Saturation", "Value", "Fac")]
    col = c.input(node, "Color", "color", frame).code
    return {"Color": Expr(c.tmp("vec3", f"node_hue_sat_val({', '.join(args)}, {col})"), "color")}


def _n_separate_color(c, node, frame):
    col = c.input(node, "Color", "color", frame).code
    conv = {"RGB": "", "HSV": "node_rgb_to_hsv", "HSL": "node_rgb_to_hsl"}[node.mode]
    v = c.tmp("vec3", f"{conv}({col})" if conv else col)
    names = [o.identifier for o in node.outputs]
    return {names[i]: Expr(f"{v}.{ax}", "float") for i, ax in enumerate("xyz")}


def _n_combine_color(c, node, frame):
    comps = [c.input(node, s, "float", frame).code for s in list(node.inputs)[:3]]
    conv = {"RGB": "", "HSV": "node_hsv_to_rgb", "HSL": "node_hsl_to_rgb"}[node.mode]
    code = f"vec3({', '.join(comps)})"
    return {"Color": Expr(c.tmp("vec3", f"{conv}({code})" if conv else code), "color")}


def _n_separate_xyz(c, node, frame):
    v = c.tmp("vec3", c.input(node, "Vector", "vector", frame).code)
    return {"X": Expr(f"{v}.x", "float"), "Y": Expr(f"{v}.y", "float"), "Z": Expr(f"{v}.z", "float")}


def _n_combine_xyz(c, node, frame):
    comps = [c.input(node, n, "float", frame).code for n in ("X", "Y", "Z")]
    return {"Vector": Expr(c.tmp("vec3", f"vec3({', '.join(comps)})"), "vector")}


def _n_separate_rgb(c, node, frame):      # legacy
    v = c.tmp("vec3", c.input(node, "Image", "color", frame).code)
    return {"R": Expr(f"{v}.x", "float"), "G": Expr(f"{v}.y", "float"), "B": Expr(f"{v}.z", "float")}


def _n_combine_rgb(c, node, frame):       # legacy
    comps = [c.input(node, n, "float", frame).code for n in ("R", "G", "B")]
    return {"Image": Expr(c.tmp("vec3", f"vec3({', '.join(comps)})"), "color")}


def _ramp_table(ramp):
    return np.array([list(ramp.evaluate(i / (RAMP_SIZE - 1))) for i in range(RAMP_SIZE)], np.float32)


def _n_color_ramp(c, node, frame):
    f = c.input(node, "Fac", "float", frame).code
    ramp = node.color_ramp
    row = c.lut_row(_ramp_table(ramp))
    interp = "false" if ramp.interpolation == "CONSTANT" else "true"
    v = c.tmp("vec4", f"node_ramp_lookup({LUT_SAMPLER_NAME}, {row}, {f}, {interp}, false)")
    return {"Color": Expr(f"{v}.rgb", "color"), "Alpha": Expr(f"{v}.a", "float")}


def _curve_range(mapping, curves):
    xs = [p.location[0] for cv in curves for p in cv.points]
    lo, hi = (min(xs), max(xs)) if xs else (0.0, 1.0)
    if hi - lo < 1e-6:
        lo, hi = 0.0, 1.0
    return lo, hi


def _n_rgb_curve(c, node, frame):
    mapping = node.mapping
    mapping.initialize()
    lo, hi = _curve_range(mapping, mapping.curves)
    ts = lo + np.arange(RAMP_SIZE) / (RAMP_SIZE - 1) * (hi - lo)
    cr, cg, cb, ci = mapping.curves[0], mapping.curves[1], mapping.curves[2], mapping.curves[3]
    table = np.zeros((RAMP_SIZE, 4), np.float32)
    for i, t in enumerate(ts):
        m = mapping.evaluate(ci, float(t))
        table[i] = (mapping.evaluate(cr, m), mapping.evaluate(cg, m), mapping.evaluate(cb, m), 1.0)
    row = c.lut_row(table)
    extrap = "true" if mapping.extend == "EXTRAPOLATED" else "false"
    fac = c.input(node, "Fac", "float", frame).code
    col = c.tmp("vec3", c.input(node, "Color", "color", frame).code)
    rel = c.tmp("vec3", f"({col} - vec3({_lit(lo)})) / {_lit(hi - lo)}")
    look = (f"vec3(node_ramp_lookup({LUT_SAMPLER_NAME}, {row}, {rel}.x, true, {extrap}).x, "
            f"node_ramp_lookup({LUT_SAMPLER_NAME}, {row}, {rel}.y, true, {extrap}).y, "
            f"node_ramp_lookup({LUT_SAMPLER_NAME}, {row}, {rel}.z, true, {extrap}).z)")
    return {"Color": Expr(c.tmp("vec3", f"mix({col}, {look}, {fac})"), "color")}


def _n_float_curve(c, node, frame):
    mapping = node.mapping
    mapping.initialize()
    cv = mapping.curves[0]
    lo, hi = _curve_range(mapping, [cv])
    ts = lo + np.arange(RAMP_SIZE) / (RAMP_SIZE - 1) * (hi - lo)
    table = np.zeros((RAMP_SIZE, 4), np.float32)
    table[:, 0] = [mapping.evaluate(cv, float(t)) for t in ts]
    row = c.lut_row(table)
    extrap = "true" if mapping.extend == "EXTRAPOLATED" else "false"
    fac = c.input(node, "Factor", "float", frame).code
    v = c.tmp("float", c.input(node, "Value", "float", frame).code)
    look = f"node_ramp_lookup({LUT_SAMPLER_NAME}, {row}, ({v} - {_lit(lo)}) / {_lit(hi - lo)}, true, {extrap}).x"
    return {"Value": Expr(c.tmp("float", f"mix({v}, {look}, {fac})"), "float")}


def _n_vector_curve(c, node, frame):
    mapping = node.mapping
    mapping.initialize()
    lo, hi = _curve_range(mapping, list(mapping.curves)[:3])
    ts = lo + np.arange(RAMP_SIZE) / (RAMP_SIZE - 1) * (hi - lo)
    table = np.zeros((RAMP_SIZE, 4), np.float32)
    for k in range(3):
        table[:, k] = [mapping.evaluate(mapping.curves[k], float(t)) for t in ts]
    row = c.lut_row(table)
    fac = c.input(node, "Fac", "float", frame).code
    v = c.tmp("vec3", c.input(node, "Vector", "vector", frame).code)
    rel = c.tmp("vec3", f"({v} - vec3({_lit(lo)})) / {_lit(hi - lo)}")
    look = (f"vec3(node_ramp_lookup({LUT_SAMPLER_NAME}, {row}, {rel}.x, true, true).x, "
            f"node_ramp_lookup({LUT_SAMPLER_NAME}, {row}, {rel}.y, true, true).y, "
            f"node_ramp_lookup({LUT_SAMPLER_NAME}, {row}, {rel}.z, true, true).z)")
    return {"Vector": Expr(c.tmp("vec3", f"mix({v}, {look}, {fac})"), "vector")}


def _n_tex_coord(c, node, frame):
    out = {"UV": Expr(f"vec3({c.uv_ref('')}, 0.0)", "vector"),
           "Generated": Expr("v_gen", "vector"),
           "Normal": Expr("node_world_to_object_normal(N)", "vector"),
           "Object": Expr("v_obj", "vector")}
    if node.object is not None:
        c.warn(f"texture coordinate '{node.name}' relative to object '{node.object.name}' is not supported; "
               "uses its own object's coordinates")
    for name in ("Camera", "Window", "Reflection"):
        if node.outputs[name].is_linked:
            if name == "Reflection":
                out[name] = Expr("reflect(-node_view(P), N)", "vector")
            else:
                c.warn(f"texture coordinate '{node.name}': the {name} output is not supported; reads as Generated")
                out[name] = Expr("v_gen", "vector")
    return out


def _n_uvmap(c, node, frame):
    if getattr(node, "from_instancer", False):
        c.warn(f"UV map '{node.name}' from the instancer is not supported; uses the object's own")
    return {"UV": Expr(f"vec3({c.uv_ref(node.uv_map)}, 0.0)", "vector")}


def _n_attribute(c, node, frame):
    if node.attribute_type in ("OBJECT", "INSTANCER", "VIEW_LAYER"):
        # a value per object / instance / render: a uniform slot sync fills per instance
        ref = c.object_value(("attribute", node.attribute_type, node.attribute_name))
    elif node.attribute_type != "GEOMETRY":
        c.warn(f"attribute '{node.attribute_name}' of type {node.attribute_type} is not supported; reads as 0")
        z = Expr("vec3(0.0)", "color")
        return {"Color": z, "Vector": Expr("vec3(0.0)", "vector"), "Fac": Expr("0.0", "float"),
                "Alpha": Expr("0.0", "float")}
    else:
        ref = c.attr_ref(node.attribute_name)
    return {"Color": Expr(f"{ref}.rgb", "color"), "Vector": Expr(f"{ref}.xyz", "vector"),
            "Fac": Expr(f"node_vec_to_float({ref}.xyz)", "float"), "Alpha": Expr(f"{ref}.w", "float")}


def _n_vertex_color(c, node, frame):
    ref = c.attr_ref(node.layer_name)
    return {"Color": Expr(f"{ref}.rgb", "color"), "Alpha": Expr(f"{ref}.w", "float")}


def _n_mapping(c, node, frame):
    v = c.input(node, "Vector", "vector", frame).code
    kind = node.vector_type
    loc = c.input(node, "Location", "vector", frame).code if kind in ("POINT", "TEXTURE") else "vec3(0.0)"
    rot = c.input(node, "Rotation", "vector", frame).code
    scl = c.input(node, "Scale", "vector", frame).code
    kinds = {"POINT": 0, "TEXTURE": 1, "VECTOR": 2, "NORMAL": 3}
    return {"Vector": Expr(c.tmp("vec3", f"node_mapping({v}, {loc}, {rot}, {scl}, {kinds[kind]})"), "vector")}


def _n_image(c, node, frame):
    from .sync import image_problem
    img = node.image
    problem = image_problem(img)
    alpha_out = node.outputs["Alpha"].is_linked
    if problem:
        # Cycles draws a missing image magenta
        c.warn(f"image texture '{node.name}': {problem}; drawn magenta as Cycles does")
        return {"Color": Expr("vec3(1.0, 0.0, 1.0)", "color"), "Alpha": Expr("1.0", "float")}
    if node.projection != "FLAT":
        c.warn(f"image texture '{node.name}': {node.projection.lower()} projection is not supported; drawn flat")
    slot = c.image_slot(img)
    if slot is None:
        c.warn(f"more than {MAX_IMAGES} images in one material; image texture '{node.name}' reads as white")
        return {"Color": Expr("vec3(1.0)", "color"), "Alpha": Expr("1.0", "float")}
    uv = c.implicit(node, "Vector", frame, Expr(f"vec3({c.uv_ref('')}, 0.0)", "vector")).code
    s = c.tmp("vec4", f"node_image_sample({IMAGE_SAMPLER_NAMES[slot]}, ({uv}).xy, {INTERP.get(node.interpolation, 1)}, "
                      f"{EXTENSION.get(node.extension, 0)})")
    stored_premul = img.alpha_mode == "PREMUL" or (img.is_float and img.alpha_mode != "STRAIGHT")
    if img.alpha_mode == "NONE":
        alpha = "1.0"
        colour = f"{s}.rgb"
    elif img.alpha_mode == "CHANNEL_PACKED" or img.colorspace_settings.is_data:
        alpha, colour = f"{s}.a", f"{s}.rgb"
    elif alpha_out:
        # Cycles un-premultiplies where the Alpha output is used
        alpha = f"{s}.a"
        colour = f"({s}.a > 0.0 ? {s}.rgb / {s}.a : {s}.rgb)" if stored_premul else f"{s}.rgb"
    else:
        alpha = f"{s}.a"
        colour = f"{s}.rgb" if stored_premul else f"{s}.rgb * {s}.a"
    return {"Color": Expr(c.tmp("vec3", colour), "color"), "Alpha": Expr(alpha, "float")}


def _n_normal_map(c, node, frame):
    strength = c.input(node, "Strength", "float", frame).code
    col = c.input(node, "Color", "color", frame).code
    if node.space == "TANGENT":
        name = node.uv_map or ""
        if c.tangent_uv is None:
            c.tangent_uv = name
        elif c.tangent_uv != name:
            c.warn(f"normal map '{node.name}' uses UV map '{name}' but the material's tangents are for "
                   f"'{c.tangent_uv}'; uses those")
        code = f"node_normal_map({col}, {strength}, N, P, front)"
    elif node.space in ("OBJECT", "BLENDER_OBJECT"):
        code = f"normalize(mix(N, node_object_to_world_normal({col} * 2.0 - 1.0), max({strength}, 0.0)))"
    else:
        code = f"normalize(mix(N, normalize({col} * 2.0 - 1.0), max({strength}, 0.0)))"
    return {"Normal": Expr(c.tmp("vec3", code), "vector")}


def _n_bump(c, node, frame):
    strength = c.input(node, "Strength", "float", frame).code
    dist = c.input(node, "Distance", "float", frame).code
    h = c.tmp("float", c.input(node, "Height", "float", frame).code)
    n = c.implicit(node, "Normal", frame, Expr("N", "vector")).code
    inv = "true" if node.invert else "false"
    code = f"node_bump({strength}, {dist}, vec2(dFdx({h}), dFdy({h})), {n}, dFdx(P), dFdy(P), {inv}, front)"
    return {"Normal": Expr(c.tmp("vec3", code), "vector")}


def _n_fresnel(c, node, frame):
    ior = c.input(node, "IOR", "float", frame).code
    n = c.implicit(node, "Normal", frame, Expr("N", "vector")).code
    return {"Fac": Expr(c.tmp("float", f"node_fresnel({ior}, dot(node_view(P), {n}), !front)"), "float")}


def _n_layer_weight(c, node, frame):
    b = c.input(node, "Blend", "float", frame).code
    n = c.implicit(node, "Normal", frame, Expr("N", "vector")).code
    v = c.tmp("vec2", f"node_layer_weight({b}, dot(node_view(P), {n}), !front)")
    return {"Fresnel": Expr(f"{v}.x", "float"), "Facing": Expr(f"{v}.y", "float")}


def _n_new_geometry(c, node, frame):
    true_normal = c.tmp("vec3", "node_true_normal(P, N)") if node.outputs["True Normal"].is_linked else "N"
    out = {"Position": Expr("P", "vector"), "Normal": Expr("N", "vector"), "True Normal": Expr(true_normal, "vector"),
           "Incoming": Expr("node_view(P)", "vector"), "Backfacing": Expr("(front ? 0.0 : 1.0)", "float")}
    for name in ("Tangent", "Parametric", "Pointiness", "Random Per Island"):
        if node.outputs[name].is_linked:
            # properties of the mesh alone: Cycles bakes them (a mesh-space tangent on a still object)
            out[name] = c.baked(node.outputs[name], frame)
    return out


def _n_object_info(c, node, frame):
    # Location, Random and Color reach the shader (v_m3, v_objinfo: gpu_scene.model_uniform)
    out = {"Location": Expr("v_m3", "vector"), "Random": Expr("v_objinfo.x", "float"),
           "Color": Expr("v_objinfo.yzw", "color"),
           "Material Index": Expr(c.value(float(getattr(c.mat, "pass_index", 0)), "float"), "float")}
    # the object's alpha and pass index: uniform slots filled per instance (sync.instance_values)
    if node.outputs["Alpha"].is_linked:
        out["Alpha"] = Expr(f"{c.object_value(('object_alpha',))}.x", "float")
    if node.outputs["Object Index"].is_linked:
        out["Object Index"] = Expr(f"{c.object_value(('object_index',))}.x", "float")
    for o in node.outputs:
        if o.is_linked and o.identifier not in out:
            c.warn(f"object info '{node.name}': the {o.name} output is not supported; reads as 0")
    out.update({o.identifier: Expr("0.0" if o.type == "VALUE" else "vec3(0.0)",
                                   "float" if o.type == "VALUE" else "color")
                for o in node.outputs if o.identifier not in out})
    return out


# -- shaders ----------------------------------------------------------------------------------

def _bsdf_normal(c, node, frame):
    return c.implicit(node, "Normal", frame, Expr("N", "vector")).code


def _n_principled(c, node, frame):
    base = c.input(node, "Base Color", "color", frame).code
    metal = c.input(node, "Metallic", "float", frame).code
    rough = c.input(node, "Roughness", "float", frame).code
    ior = c.input(node, "IOR", "float", frame).code
    alpha = c.tmp("float", f"clamp({c.input(node, 'Alpha', 'float', frame).code}, 0.0, 1.0)")
    spec = c.input(node, "Specular IOR Level", "float", frame).code
    tint = c.input(node, "Specular Tint", "color", frame).code
    trans = c.input(node, "Transmission Weight", "float", frame).code
    emit_c = c.input(node, "Emission Color", "color", frame).code
    emit_s = c.input(node, "Emission Strength", "float", frame).code
    nrm = _bsdf_normal(c, node, frame)
    for sock_name in ("Coat Weight", "Sheen Weight", "Subsurface Weight", "Thin Film Thickness"):
        sock = node.inputs.get(sock_name)
        if sock is not None and (sock.is_linked or float(sock.default_value) > 0.0):
            c.warn(f"{sock_name.rsplit(' ', 1)[0].lower()} is not drawn by the engine yet")
    if node.inputs["Alpha"].is_linked or float(node.inputs["Alpha"].default_value) < 1.0:
        c.uses_alpha = True
    tr = node.inputs["Transmission Weight"]
    if tr.is_linked or float(tr.default_value) > 0.0:
        c.blended = True
    f0 = c.tmp("vec3", f"node_dielectric_f0({spec}, {ior}, {tint})")
    ms = "1.0" if node.distribution == "MULTI_GGX" else "0.0"
    return {"BSDF": Closure(w=alpha, ms=f"({alpha} * {ms})", base=f"({alpha} * {base})", metal=f"({alpha} * {metal})",
                            rough=f"({alpha} * {rough})", f0=f"({alpha} * {f0})",
                            trans=f"({alpha} * clamp({trans}, 0.0, 1.0))", nrm=f"({alpha} * {nrm})",
                            emit=f"({alpha} * {emit_c} * {emit_s})", clear=f"(1.0 - {alpha})")}


def _n_diffuse(c, node, frame):
    col = c.input(node, "Color", "color", frame).code
    nrm = _bsdf_normal(c, node, frame)
    return {"BSDF": Closure(w="1.0", base=col, metal="0.0", rough="1.0", f0="vec3(0.0)", nrm=nrm)}


def _n_glossy(c, node, frame):
    col = c.input(node, "Color", "color", frame).code
    rough = c.input(node, "Roughness", "float", frame).code
    nrm = _bsdf_normal(c, node, frame)
    ms = "1.0" if getattr(node, "distribution", "GGX") == "MULTI_GGX" else "0.0"
    return {"BSDF": Closure(w="1.0", ms=ms, base=col, metal="1.0", rough=rough, f0="vec3(0.0)", nrm=nrm)}


def _n_glass(c, node, frame):
    col = c.input(node, "Color", "color", frame).code
    rough = c.input(node, "Roughness", "float", frame).code
    ior = c.input(node, "IOR", "float", frame).code
    nrm = _bsdf_normal(c, node, frame)
    c.blended = True
    f0 = c.tmp("vec3", f"node_dielectric_f0(0.5, {ior}, vec3(1.0))")
    ms = "1.0" if getattr(node, "distribution", "GGX") == "MULTI_GGX" else "0.0"
    return {"BSDF": Closure(w="1.0", ms=ms, base=col, metal="0.0", rough=rough, f0=f0, trans="1.0", nrm=nrm)}


def _n_emission(c, node, frame):
    col = c.input(node, "Color", "color", frame).code
    s = c.input(node, "Strength", "float", frame).code
    return {"Emission": Closure(emit=f"({col} * {s})")}


def _n_transparent(c, node, frame):
    col = c.input(node, "Color", "color", frame).code
    c.uses_alpha = True
    return {"BSDF": Closure(clear=f"node_vec_to_float({col})")}


def _combine(c, node, frame, first, fn):
    """Two shader inputs (from input index `first`) combined field by field: fn(a, b) -> GLSL."""
    closures = []
    for sock in (node.inputs[first], node.inputs[first + 1]):
        e = c.input(node, sock, "shader", frame)
        closures.append(e if isinstance(e, Closure) else Closure())
    a, b = closures
    out = Closure()
    for name, typ in Closure.FIELDS:
        setattr(out, name, c.tmp(typ, fn(getattr(a, name), getattr(b, name))))
    return {"Shader": out}


def _n_mix_shader(c, node, frame):
    f = c.tmp("float", f"clamp({c.input(node, node.inputs[0], 'float', frame).code}, 0.0, 1.0)")
    return _combine(c, node, frame, 1, lambda a, b: f"mix({a}, {b}, {f})")


def _n_add_shader(c, node, frame):
    return _combine(c, node, frame, 0, lambda a, b: f"({a} + {b})")


def _n_holdout(c, node, frame):
    raise _Unsupported(f"holdout '{node.name}' is not supported; drawn as no shader")


NODE_TABLE = {
    "ShaderNodeValue": _n_value,
    "ShaderNodeRGB": _n_rgb,
    "ShaderNodeMath": _n_math,
    "ShaderNodeVectorMath": _n_vector_math,
    "ShaderNodeMix": _n_mix,
    "ShaderNodeMixRGB": _n_mix_rgb,
    "ShaderNodeMapRange": _n_map_range,
    "ShaderNodeClamp": _n_clamp,
    "ShaderNodeInvert": _n_invert,
    "ShaderNodeGamma": _n_gamma,
    "ShaderNodeBrightContrast": _n_bright_contrast,
    "ShaderNodeHueSaturation": _n_hsv,
    "ShaderNodeSeparateColor": _n_separate_color,
    "ShaderNodeCombineColor": _n_combine_color,
    "ShaderNodeSeparateXYZ": _n_separate_xyz,
    "ShaderNodeCombineXYZ": _n_combine_xyz,
    "ShaderNodeSeparateRGB": _n_separate_rgb,
    "ShaderNodeCombineRGB": _n_combine_rgb,
    "ShaderNodeValToRGB": _n_color_ramp,
    "ShaderNodeRGBCurve": _n_rgb_curve,
    "ShaderNodeFloatCurve": _n_float_curve,
    "ShaderNodeVectorCurve": _n_vector_curve,
    "ShaderNodeTexCoord": _n_tex_coord,
    "ShaderNodeUVMap": _n_uvmap,
    "ShaderNodeAttribute": _n_attribute,
    "ShaderNodeVertexColor": _n_vertex_color,
    "ShaderNodeMapping": _n_mapping,
    "ShaderNodeTexImage": _n_image,
    "ShaderNodeNormalMap": _n_normal_map,
    "ShaderNodeBump": _n_bump,
    "ShaderNodeFresnel": _n_fresnel,
    "ShaderNodeLayerWeight": _n_layer_weight,
    "ShaderNodeNewGeometry": _n_new_geometry,
    "ShaderNodeObjectInfo": _n_object_info,
    "ShaderNodeBsdfPrincipled": _n_principled,
    "ShaderNodeBsdfDiffuse": _n_diffuse,
    "ShaderNodeBsdfAnisotropic": _n_glossy,
    "ShaderNodeBsdfGlossy": _n_glossy,
    "ShaderNodeBsdfGlass": _n_glass,
    "ShaderNodeBsdfRefraction": _n_glass,
    "ShaderNodeEmission": _n_emission,
    "ShaderNodeBsdfTransparent": _n_transparent,
    "ShaderNodeMixShader": _n_mix_shader,
    "ShaderNodeAddShader": _n_add_shader,
    "ShaderNodeHoldout": _n_holdout,
}


# ------------------------------------------------------------------------------------------------
# The whole material
# ------------------------------------------------------------------------------------------------

def active_output(tree):
    outputs = [n for n in tree.nodes if n.bl_idname == "ShaderNodeOutputMaterial"]
    active = [n for n in outputs if n.is_active_output and n.target in {"ALL", "EEVEE"}] or outputs
    return active[0] if active else None


def _finish(c, closure):
    """The Surface from a closure's weighted sums (and the program around it)."""
    body = list(c.lines)
    if closure is None:
        closure = Closure(w="1.0", base="vec3(0.0)", f0="vec3(0.0)", nrm="N")
    cl = closure
    body += [
        f"  float w = {cl.w};",
        f"  float clear_w = clamp({cl.clear}, 0.0, 1.0);",
        "  float opacity = 1.0 - clear_w;",
        "  float inv_w = w > 1e-6 ? 1.0 / w : 0.0;",
        "  /* the lit part of the opaque fraction (< 1 where a BSDF's weight is missing, e.g. emission only) */",
        "  float lit = opacity > 1e-6 ? clamp(w / opacity, 0.0, 1.0) : 0.0;",
        "  Surface s;",
        f"  s.base_color = max({cl.base} * inv_w, vec3(0.0)) * lit;",
        f"  s.metallic = clamp({cl.metal} * inv_w, 0.0, 1.0);",
        f"  s.roughness = clamp({cl.rough} * inv_w, 0.0, 1.0);",
        f"  s.f0_dielectric = clamp({cl.f0} * inv_w, 0.0, 1.0) * lit;",
        f"  s.transmission = clamp({cl.trans} * inv_w, 0.0, 1.0);",
        f"  vec3 nsum = {cl.nrm};",
        "  s.normal = dot(nsum, nsum) > 1e-12 ? normalize(nsum) : N;",
        "  s.alpha = opacity;",
        f"  s.multiscatter = {cl.ms} * inv_w;",
        # not clamped: Cycles renders a negative emission as it is
        f"  s.emission = ({cl.emit}) / max(opacity, 1e-6);",
        "  return s;",
    ]
    src = ["/* generated by addon/engine/node_compiler.py */", "#ifndef MATERIAL_NODES_LIB_GLSL",
           "#define MATERIAL_NODES_LIB_GLSL", "Surface material_eval(vec3 P, vec3 N, bool front)", "{"] + body + [
           "}", "#endif", ""]
    prog = Program()
    prog.source = "\n".join(src)
    prog.values = np.array(c.values, np.float32).reshape(-1, 4)
    prog.images = list(c.images)
    prog.bakes = tuple(im for im in c.images if isinstance(im, BakeSlot))
    prog.object_values = tuple(c.object_values)
    prog.luts = np.stack(c.luts) if c.luts else None
    prog.uv_names = tuple(c.uvs)
    prog.attr_names = tuple(c.attrs)
    prog.tangent_uv = c.tangent_uv
    prog.warnings = list(c.warnings)
    prog.uses_alpha = c.uses_alpha
    prog.blended = c.blended
    return prog


def compile_material(mat):
    """The Program of a bpy Material (its node tree, or its viewport values without one)."""
    c = Compiler(mat)
    tree = mat.node_tree       # Blender 5 always draws a material's nodes (use_nodes is deprecated)
    if tree is None:
        base = c.value(tuple(mat.diffuse_color)[:3], "vector")
        metal = c.value(float(mat.metallic), "float")
        rough = c.value(float(mat.roughness), "float")
        f0 = c.value((0.04, 0.04, 0.04), "vector")
        # Blender's default surface: a Principled BSDF with its defaults (Multiscatter GGX)
        return _finish(c, Closure(w="1.0", ms="1.0", base=base, metal=metal, rough=rough, f0=f0, nrm="N"))
    out = active_output(tree)
    closure = None
    if out is not None:
        sock = out.inputs.get("Surface")
        if sock is not None:
            e = c.input(out, sock, "shader", _Frame(tree))
            closure = e if isinstance(e, Closure) else None
    if closure is None:
        c.warn("no surface shader connected to the Material Output; drawn black")
    return _finish(c, closure)


def default_program():
    """The Program of an empty slot: Blender's default grey surface."""
    class _Default:
        name = "(default)"
        node_tree = None
        diffuse_color = (0.8, 0.8, 0.8, 1.0)
        metallic = 0.0
        roughness = 0.5
    return compile_material(_Default())
