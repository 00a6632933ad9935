"""Random shader node graphs of the kinds importers and asset packs make, for the node compiler's
Cycles oracle (tests/gpu/test_node_compiler.py) and the scene fuzzer (tests/blender/test_scene_fuzz.py):
`Graph(tree, rng, image).colour(depth)` / `.scalar(depth)` build a random subgraph in a material's
tree and return its output socket. Operations whose result jumps (FLOOR, comparisons, ...) are left
out of SAFE_MATH so two evaluators agree pixel by pixel."""
import bpy

SAFE_MATH = ("ADD", "SUBTRACT", "MULTIPLY", "DIVIDE", "MULTIPLY_ADD", "POWER", "SQRT", "ABSOLUTE", "EXPONENT",
             "MINIMUM", "MAXIMUM", "SMOOTH_MIN", "SMOOTH_MAX", "SINE", "COSINE", "ARCTANGENT", "ARCTAN2",
             "TANH", "PINGPONG", "WRAP", "LOGARITHM", "INVERSE_SQRT", "ARCSINE", "ARCCOSINE", "RADIANS")
SAFE_VECTOR = ("ADD", "SUBTRACT", "MULTIPLY", "CROSS_PRODUCT", "PROJECT", "REFLECT", "NORMALIZE", "SCALE",
               "ABSOLUTE", "MINIMUM", "MAXIMUM", "SINE", "COSINE", "LENGTH", "DOT_PRODUCT", "DISTANCE",
               "FACEFORWARD", "WRAP")
BLENDS = ("MIX", "DARKEN", "MULTIPLY", "BURN", "LIGHTEN", "SCREEN", "DODGE", "ADD", "OVERLAY", "SOFT_LIGHT",
          "LINEAR_LIGHT", "DIFFERENCE", "EXCLUSION", "SUBTRACT", "DIVIDE", "HUE", "SATURATION", "COLOR", "VALUE")


class Graph:
    def __init__(self, tree, rng, image, depth=3):
        self.t, self.rng, self.image, self.depth = tree, rng, image, depth
        self.nodes, self.links = tree.nodes, tree.links

    def node(self, kind, **props):
        n = self.nodes.new(kind)
        for k, v in props.items():
            setattr(n, k, v)
        return n

    def link(self, out, sock):
        self.links.new(out, sock)

    def coords(self):
        tc = self.node("ShaderNodeTexCoord")
        return tc.outputs[self.rng.choice(["Generated", "UV", "Object"])]

    def scalar(self, d):
        r = self.rng
        if d <= 0:
            sep = self.node("ShaderNodeSeparateXYZ")
            self.link(self.coords(), sep.inputs[0])
            return sep.outputs[r.randrange(2)]
        k = r.randrange(5)
        if k == 0:
            n = self.node("ShaderNodeMath", operation=r.choice(SAFE_MATH), use_clamp=r.random() < 0.3)
            self.link(self.scalar(d - 1), n.inputs[0])
            if r.random() < 0.5:
                self.link(self.scalar(d - 1), n.inputs[1])
            else:
                n.inputs[1].default_value = r.uniform(0.2, 2.0)
            n.inputs[2].default_value = r.uniform(0.1, 1.0)
            return n.outputs[0]
        if k == 1:
            n = self.node("ShaderNodeMapRange", interpolation_type=r.choice(["LINEAR", "SMOOTHSTEP", "SMOOTHERSTEP"]),
                          clamp=r.random() < 0.5)
            self.link(self.scalar(d - 1), n.inputs["Value"])
            n.inputs["From Min"].default_value = r.uniform(-0.5, 0.3)
            n.inputs["From Max"].default_value = r.uniform(0.6, 1.5)
            n.inputs["To Min"].default_value = r.uniform(-1, 0.5)
            n.inputs["To Max"].default_value = r.uniform(0.5, 2)
            return n.outputs["Result"]
        if k == 2:
            n = self.node("ShaderNodeClamp", clamp_type=r.choice(["MINMAX", "RANGE"]))
            self.link(self.scalar(d - 1), n.inputs["Value"])
            n.inputs["Min"].default_value = r.uniform(0, 0.4)
            n.inputs["Max"].default_value = r.uniform(0.5, 1)
            return n.outputs[0]
        if k == 3:
            n = self.node("ShaderNodeFloatCurve")
            n.mapping.curves[0].points.new(0.4, r.uniform(0.1, 0.9))
            n.mapping.update()
            self.link(self.scalar(d - 1), n.inputs["Value"])
            return n.outputs[0]
        sep = self.node("ShaderNodeSeparateColor", mode=r.choice(["RGB", "HSV", "HSL"]))
        self.link(self.colour(d - 1), sep.inputs[0])
        return sep.outputs[r.randrange(3)]

    def colour(self, d):
        r = self.rng
        if d <= 0:
            if r.random() < 0.3:
                tex = self.node("ShaderNodeTexImage", interpolation=r.choice(["Closest", "Linear", "Cubic"]),
                                extension=r.choice(["REPEAT", "EXTEND", "CLIP", "MIRROR"]))
                tex.image = self.image
                mp = self.node("ShaderNodeMapping", vector_type=r.choice(["POINT", "TEXTURE"]))
                mp.inputs["Scale"].default_value = (r.uniform(0.5, 2.5), r.uniform(0.5, 2.5), 1.0)
                mp.inputs["Rotation"].default_value = (0, 0, r.uniform(-1, 1))
                mp.inputs["Location"].default_value = (r.uniform(-0.3, 0.3), r.uniform(-0.3, 0.3), 0)
                uvmap = self.node("ShaderNodeUVMap")
                self.link(uvmap.outputs[0], mp.inputs["Vector"])
                self.link(mp.outputs[0], tex.inputs["Vector"])
                return tex.outputs[r.choice(["Color", "Alpha"])] if r.random() < 0.2 else tex.outputs["Color"]
            if r.random() < 0.25:
                return self.node("ShaderNodeVertexColor", layer_name="Col").outputs["Color"]
            return self.coords()
        k = r.randrange(9)
        if k == 0:
            n = self.node("ShaderNodeMix", data_type="RGBA", blend_type=r.choice(BLENDS), clamp_result=r.random() < 0.3)
            self.link(self.scalar(d - 1), n.inputs["Factor"])
            self.link(self.colour(d - 1), n.inputs[6])
            self.link(self.colour(d - 1), n.inputs[7])
            return n.outputs[2]
        if k == 1:
            n = self.node("ShaderNodeHueSaturation")
            n.inputs["Hue"].default_value = r.uniform(0, 1)
            n.inputs["Saturation"].default_value = r.uniform(0.3, 1.8)
            n.inputs["Value"].default_value = r.uniform(0.5, 1.5)
            self.link(self.colour(d - 1), n.inputs["Color"])
            return n.outputs[0]
        if k == 2:
            n = self.node(r.choice(["ShaderNodeInvert", "ShaderNodeGamma", "ShaderNodeBrightContrast"]))
            for s in n.inputs:
                if s.type == "VALUE":
                    s.default_value = r.uniform(0.2, 1.5) if s.name == "Gamma" else r.uniform(-0.3, 0.8)
            self.link(self.colour(d - 1), n.inputs["Color"])
            return n.outputs[0]
        if k == 3:
            n = self.node("ShaderNodeValToRGB")
            n.color_ramp.interpolation = r.choice(["LINEAR", "EASE", "CONSTANT", "B_SPLINE", "CARDINAL"])
            e = n.color_ramp.elements.new(r.uniform(0.3, 0.7))
            e.color = (r.random(), r.random(), r.random(), 1.0)
            self.link(self.scalar(d - 1), n.inputs[0])
            return n.outputs[0]
        if k == 4:
            n = self.node("ShaderNodeRGBCurve")
            n.mapping.curves[3].points.new(0.5, r.uniform(0.2, 0.8))
            n.mapping.curves[0].points.new(0.3, r.uniform(0.1, 0.6))
            n.mapping.update()
            self.link(self.colour(d - 1), n.inputs["Color"])
            return n.outputs[0]
        if k == 5:
            n = self.node("ShaderNodeCombineColor", mode=r.choice(["RGB", "HSV", "HSL"]))
            for i in range(3):
                if r.random() < 0.6:
                    self.link(self.scalar(d - 1), n.inputs[i])
                else:
                    n.inputs[i].default_value = r.uniform(0, 1)
            return n.outputs[0]
        if k == 6:
            n = self.node("ShaderNodeVectorMath", operation=r.choice(SAFE_VECTOR))
            self.link(self.colour(d - 1), n.inputs[0])
            self.link(self.colour(d - 1), n.inputs[1])
            n.inputs[3].default_value = r.uniform(0.2, 2)
            return n.outputs[1] if n.operation in ("LENGTH", "DOT_PRODUCT", "DISTANCE") else n.outputs[0]
        if k == 7:
            # a node group around a Mix, fed through a reroute, with a muted Invert on the way
            grp = bpy.data.node_groups.new("g", "ShaderNodeTree")
            gi, go = grp.nodes.new("NodeGroupInput"), grp.nodes.new("NodeGroupOutput")
            grp.interface.new_socket("A", in_out="INPUT", socket_type="NodeSocketColor")
            grp.interface.new_socket("B", in_out="INPUT", socket_type="NodeSocketColor")
            grp.interface.new_socket("C", in_out="OUTPUT", socket_type="NodeSocketColor")
            mix = grp.nodes.new("ShaderNodeMix")
            mix.data_type = "RGBA"
            mix.blend_type = r.choice(BLENDS)
            mix.inputs["Factor"].default_value = r.uniform(0.2, 0.8)
            inv = grp.nodes.new("ShaderNodeInvert")
            inv.mute = True
            grp.links.new(gi.outputs[0], inv.inputs["Color"])
            grp.links.new(inv.outputs[0], mix.inputs[6])
            grp.links.new(gi.outputs[1], mix.inputs[7])
            grp.links.new(mix.outputs[2], go.inputs[0])
            n = self.node("ShaderNodeGroup")
            n.node_tree = grp
            rr = self.node("NodeReroute")
            self.link(self.colour(d - 1), rr.inputs[0])
            self.link(rr.outputs[0], n.inputs[0])
            self.link(self.colour(d - 1), n.inputs[1])
            return n.outputs[0]
        n = self.node("ShaderNodeCombineXYZ")
        for i in range(3):
            self.link(self.scalar(d - 1), n.inputs[i])
        return n.outputs[0]
