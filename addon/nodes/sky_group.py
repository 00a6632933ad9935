"""The "Firmament Sky" world node group: the talk's LUT sky, overcast mix and ground, in Cycles and EEVEE.

Per pixel it evaluates only what depends on the view direction, term for term like
core.sky.sky_radiance; the per-frame constants (core.sky.SkyFrame) are written into the group
node's inputs by the frame handler (no drivers). The LUTs are the EXR files in data/, loaded as
Non-Color float images (packed into the .blend so a file renders on a farm without the extension's
folder) and sampled with Linear interpolation and Extend, i.e. bilinear between texel centres,
which is what core.sky_lut.sample_bilinear does.
"""
import os

import bpy

from ...core import sky_lut
from ...core.celestial import euler_xyz_from_matrix
from ...core.sky import DISK_EDGE_WIDTH_RAD, STAR_HORIZON_FADE, STAR_MAP_SCALE

STAR_MAP_SIZE = (2048, 1024)

GROUP_NAME = "Firmament Sky"
GROUP_VERSION = 5          # bump when the graph changes: existing groups are rebuilt
DATA_DIR = os.path.join(os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__)))), "data")

# (name, socket type, default) of the group's inputs, in core.sky.SkyFrame's order
INPUTS = (
    ("Sun Direction", "NodeSocketVector", (0.0, 1.0, 0.0)),
    ("Sun U", "NodeSocketFloat", 0.5),
    ("Row 0", "NodeSocketFloat", 0.0),
    ("Row 1", "NodeSocketFloat", 0.0),
    ("Slice Mix", "NodeSocketFloat", 0.0),
    ("G 0", "NodeSocketFloat", 0.8),
    ("G 1", "NodeSocketFloat", 0.8),
    ("Ground", "NodeSocketColor", (0.0, 0.0, 0.0, 1.0)),
    ("Overcast Amount", "NodeSocketFloat", 0.0),
    ("Overcast Zenith", "NodeSocketColor", (0.0, 0.0, 0.0, 1.0)),
    ("Overcast Ground", "NodeSocketColor", (0.0, 0.0, 0.0, 1.0)),
    ("Exposure", "NodeSocketFloat", 1.0),
    ("Sun Disk", "NodeSocketColor", (0.0, 0.0, 0.0, 1.0)),
    ("Sun Radius", "NodeSocketFloat", 0.00465),
    ("Moon Direction", "NodeSocketVector", (0.0, 0.0, -1.0)),
    ("Moon Lit", "NodeSocketColor", (0.0, 0.0, 0.0, 1.0)),
    ("Moon Shine", "NodeSocketColor", (0.0, 0.0, 0.0, 1.0)),
    ("Moon Radius", "NodeSocketFloat", 0.00452),
    ("Star Rotation", "NodeSocketVector", (0.0, 0.0, 0.0)),
    ("Star Scale", "NodeSocketFloat", 0.0),
)
STAR_IMAGE = "Firmament Stars"


class _Graph:
    """A tiny builder: every method adds one node and returns its output socket."""

    def __init__(self, tree):
        self.tree = tree
        self.nodes = tree.nodes
        self.links = tree.links
        self.col = 0

    def _place(self, node):
        node.location = (200 * (self.col // 12), -160 * (self.col % 12))
        self.col += 1
        return node

    def _feed(self, socket, value):
        if isinstance(value, bpy.types.NodeSocket):
            self.links.new(value, socket)
        elif value is not None:
            socket.default_value = value

    def math(self, op, a, b=None, c=None, clamp=False):
        n = self._place(self.nodes.new("ShaderNodeMath"))
        n.operation = op
        n.use_clamp = clamp
        for i, v in enumerate((a, b, c)):
            self._feed(n.inputs[i], v)
        return n.outputs[0]

    def vmath(self, op, a, b=None, scale=None):
        n = self._place(self.nodes.new("ShaderNodeVectorMath"))
        n.operation = op
        self._feed(n.inputs[0], a)
        if b is not None:
            self._feed(n.inputs[1], b)
        if scale is not None:
            self._feed(n.inputs["Scale"], scale)
        out = n.outputs["Value"] if op in ("DOT_PRODUCT", "LENGTH", "DISTANCE") else n.outputs["Vector"]
        return out

    def separate(self, vec):
        n = self._place(self.nodes.new("ShaderNodeSeparateXYZ"))
        self._feed(n.inputs[0], vec)
        return n.outputs

    def combine(self, x, y, z=0.0):
        n = self._place(self.nodes.new("ShaderNodeCombineXYZ"))
        for i, v in enumerate((x, y, z)):
            self._feed(n.inputs[i], v)
        return n.outputs[0]

    def image(self, image, vector):
        n = self._place(self.nodes.new("ShaderNodeTexImage"))
        n.image = image
        n.interpolation = 'Linear'
        n.extension = 'EXTEND'
        self._feed(n.inputs["Vector"], vector)
        return n.outputs["Color"]

    def mix(self, factor, a, b):
        """Linear mix of two colours/vectors: a * (1 - f) + b * f (ShaderNodeMix, RGBA, no clamp)."""
        n = self._place(self.nodes.new("ShaderNodeMix"))
        n.data_type = 'RGBA'
        n.blend_type = 'MIX'
        n.clamp_factor = False
        n.clamp_result = False
        self._feed(n.inputs["Factor"], factor)
        self._feed(n.inputs[6], a)
        self._feed(n.inputs[7], b)
        return n.outputs[2]

    def scale(self, vec, s):
        return self.vmath("SCALE", vec, scale=s)


def lut_image(name, folder=None):
    """The LUT image datablock of <folder or data/>/<name>, loaded once, Non-Color, packed."""
    img = bpy.data.images.get(name)
    if img is None:
        path = os.path.join(folder or DATA_DIR, name)
        if not os.path.isfile(path):
            raise FileNotFoundError(f"Firmament sky table missing: {path} (run `make luts`)")
        img = bpy.data.images.load(path, check_existing=True)
        img.name = name
    img.colorspace_settings.name = 'Non-Color'
    img.alpha_mode = 'NONE'
    if img.packed_file is None:
        img.pack()
    return img


def _build(tree, folder=None):
    tree.nodes.clear()
    iface = tree.interface
    iface.clear()
    for name, kind, default in INPUTS:
        sock = iface.new_socket(name, in_out='INPUT', socket_type=kind)
        if hasattr(sock, "default_value"):
            sock.default_value = default
    iface.new_socket("Color", in_out='OUTPUT', socket_type='NodeSocketColor')

    g = _Graph(tree)
    gin = g._place(tree.nodes.new("NodeGroupInput")).outputs
    gout = tree.nodes.new("NodeGroupOutput")
    gout.location = (1800, 0)
    texco = g._place(tree.nodes.new("ShaderNodeTexCoord"))
    view = g.vmath("NORMALIZE", texco.outputs["Generated"])
    sun = g.vmath("NORMALIZE", gin["Sun Direction"])
    z = g.separate(view)[2]
    cos_mu = g.math("MINIMUM", g.math("MAXIMUM", g.vmath("DOT_PRODUCT", view, sun), -1.0), 1.0)
    phase_r = g.math("ADD", g.math("MULTIPLY", cos_mu, cos_mu), 1.0)

    def phase_m(gval):
        """The talk's phaseM(mu, g) (core.sky_lut.phase_mie); gval a socket or a float."""
        g2 = g.math("MULTIPLY", gval, gval)
        front = g.math("DIVIDE", g.math("SUBTRACT", 1.0, g2), g.math("ADD", 2.0, g2))
        base = g.math("SUBTRACT", g.math("ADD", 1.0, g2), g.math("MULTIPLY", g.math("MULTIPLY", 2.0, gval), cos_mu))
        return g.math("MULTIPLY", g.math("MULTIPLY", front, phase_r), g.math("POWER", base, -1.5))

    # view table coordinate: t = sqrt(clamp(elevation / 90 deg)) * (VIEW_COUNT - 1)
    el_deg = g.math("DEGREES", g.math("ARCSINE", g.math("MINIMUM", g.math("MAXIMUM", z, -1.0), 1.0)))
    t = g.math("MULTIPLY", g.math("SQRT", g.math("DIVIDE", el_deg, 90.0, clamp=True)), float(sky_lut.VIEW_COUNT - 1))
    height = float(len(sky_lut.HAZINESS) * sky_lut.VIEW_COUNT)
    img_r = lut_image(sky_lut.LUT_FILES[0], folder)
    img_m = lut_image(sky_lut.LUT_FILES[1], folder)
    img_t = lut_image(sky_lut.LUT_FILES[3], folder)
    phase_t = phase_m(float(sky_lut.TWILIGHT_G))

    def slice_sky(row, gval):
        v = g.math("DIVIDE", g.math("ADD", g.math("ADD", row, t), 0.5), height)
        uv = g.combine(gin["Sun U"], v)
        r = g.vmath("SCALE", g.image(img_r, uv), scale=phase_r)
        m = g.vmath("SCALE", g.image(img_m, uv), scale=phase_m(gval))
        tw = g.vmath("SCALE", g.image(img_t, uv), scale=phase_t)
        return g.vmath("ADD", g.vmath("ADD", r, m), tw)

    clear = g.mix(gin["Slice Mix"], slice_sky(gin["Row 0"], gin["G 0"]), slice_sky(gin["Row 1"], gin["G 1"]))
    clear = g.vmath("MAXIMUM", clear, (0.0, 0.0, 0.0))
    below = g.math("LESS_THAN", z, 0.0)
    clear = g.mix(below, clear, gin["Ground"])
    # CIE overcast: Lzoc (1 + 2 sin(elevation)) / 3 above the horizon, its ground below
    ramp = g.math("DIVIDE", g.math("ADD", 1.0, g.math("MULTIPLY", 2.0, g.math("MAXIMUM", z, 0.0))), 3.0)
    over = g.mix(below, g.scale(gin["Overcast Zenith"], ramp), gin["Overcast Ground"])
    sky = g.mix(gin["Overcast Amount"], clear, over)
    sky = g.scale(sky, gin["Exposure"])
    sky = g.vmath("ADD", sky, _celestial(g, gin, view, sun, z))
    tree.links.new(sky, gout.inputs["Color"])
    tree["firmament_version"] = GROUP_VERSION


def _chord_angle(g, view, target):
    """2 asin(|v - d| / 2): the angle between two unit vectors, precise at the disks' tiny angles."""
    chord = g.vmath("LENGTH", g.vmath("SUBTRACT", view, target))
    return g.math("MULTIPLY", 2.0, g.math("ARCSINE", g.math("MINIMUM", g.math("MULTIPLY", chord, 0.5), 1.0)))


def _coverage(g, theta, radius):
    """clamp((radius + w/2 - theta) / w): core.celestial.disk_coverage."""
    w = DISK_EDGE_WIDTH_RAD
    return g.math("DIVIDE", g.math("SUBTRACT", g.math("ADD", radius, 0.5 * w), theta), w, clamp=True)


def _celestial(g, gin, view, sun, z):
    """Sun and moon disks (camera rays only: the lamps carry their light) and the star map."""
    from ...core import celestial
    camera = g._place(g.nodes.new("ShaderNodeLightPath")).outputs["Is Camera Ray"]
    # sun: limb-darkened disk (core.celestial.sun_disk)
    theta = _chord_angle(g, view, sun)
    r = g.math("DIVIDE", theta, gin["Sun Radius"])
    mu = g.math("SQRT", g.math("MAXIMUM", g.math("SUBTRACT", 1.0, g.math("MULTIPLY", r, r)), 0.0))
    one_mu = g.math("SUBTRACT", 1.0, mu)
    one_mu2 = g.math("SUBTRACT", 1.0, g.math("MULTIPLY", mu, mu))
    u = tuple(float(x) for x in celestial.LIMB_DARKENING_U)
    v = tuple(float(x) for x in celestial.LIMB_DARKENING_V)
    limb = g.vmath("SUBTRACT", g.vmath("SUBTRACT", (1.0, 1.0, 1.0), g.vmath("SCALE", u, scale=one_mu)),
                   g.vmath("SCALE", v, scale=one_mu2))
    sun_disk = g.vmath("SCALE", g.vmath("MULTIPLY", gin["Sun Disk"], limb),
                       scale=_coverage(g, theta, gin["Sun Radius"]))
    # moon: a Lommel-Seeliger sphere lit from the sun (core.celestial.moon_disk)
    m = g.vmath("NORMALIZE", gin["Moon Direction"])
    d = g.vmath("SUBTRACT", view, m)
    perp = g.vmath("SUBTRACT", d, g.vmath("SCALE", m, scale=g.vmath("DOT_PRODUCT", d, m)))
    q = g.vmath("SCALE", perp, scale=g.math("DIVIDE", 1.0, g.math("SINE", gin["Moon Radius"])))
    qlen = g.vmath("LENGTH", q)
    q = g.vmath("SCALE", q, scale=g.math("DIVIDE", 1.0, g.math("MAXIMUM", g.math("DIVIDE", qlen, celestial.MOON_RIM_Q), 1.0)))
    mu = g.math("SQRT", g.math("MAXIMUM", g.math("SUBTRACT", 1.0, g.vmath("DOT_PRODUCT", q, q)), 0.0))
    normal = g.vmath("SUBTRACT", q, g.vmath("SCALE", m, scale=mu))
    mu0 = g.vmath("DOT_PRODUCT", normal, sun)
    lit = g.math("DIVIDE", g.math("MAXIMUM", mu0, 0.0), g.math("MAXIMUM", g.math("ADD", mu0, mu), 1e-6))
    moon = g.vmath("ADD", g.vmath("SCALE", gin["Moon Lit"], scale=lit), gin["Moon Shine"])
    moon = g.vmath("SCALE", moon, scale=_coverage(g, _chord_angle(g, view, m), gin["Moon Radius"]))
    disks = g.vmath("SCALE", g.vmath("ADD", sun_disk, moon), scale=camera)
    # stars and Milky Way: the equatorial star map, turned by the local sidereal time
    rot = g._place(g.nodes.new("ShaderNodeVectorRotate"))
    rot.rotation_type = 'EULER_XYZ'
    g._feed(rot.inputs["Vector"], view)
    g._feed(rot.inputs["Rotation"], gin["Star Rotation"])
    env = g._place(g.nodes.new("ShaderNodeTexEnvironment"))
    env.image = star_image()
    env.interpolation = 'Linear'
    env.projection = 'EQUIRECTANGULAR'
    g._feed(env.inputs["Vector"], rot.outputs["Vector"])
    fade = g.math("MULTIPLY", z, STAR_HORIZON_FADE, clamp=True)
    stars = g.vmath("SCALE", env.outputs["Color"], scale=g.math("MULTIPLY", gin["Star Scale"], fade))
    return g.vmath("ADD", disks, stars)


def star_image():
    """The star map (core.stars.star_map, equatorial, x STAR_MAP_SCALE): an EXR baked once into the
    extension's user cache folder and loaded from there (re-pointed on load if the file moved)."""
    img = bpy.data.images.get(STAR_IMAGE)
    path = star_map_path()
    if img is not None and os.path.isfile(bpy.path.abspath(img.filepath)):
        return img
    if not os.path.isfile(path):
        from ...core import exr, stars
        os.makedirs(os.path.dirname(path), exist_ok=True)
        exr.write_rgb(path, stars.star_map(STAR_MAP_SIZE[0], STAR_MAP_SIZE[1], scale=STAR_MAP_SCALE), half=True)
    if img is None:
        img = bpy.data.images.load(path)
        img.name = STAR_IMAGE
    else:
        img.filepath = path
        img.reload()
    img.colorspace_settings.name = 'Non-Color'
    return img


def star_map_path():
    try:
        base = bpy.utils.extension_path_user(__package__.rsplit(".", 2)[0], path="cache", create=True)
    except (ValueError, TypeError):
        base = os.path.join(bpy.utils.user_resource('CACHE'), "firmament")
    return os.path.join(base, f"stars_{STAR_MAP_SIZE[0]}x{STAR_MAP_SIZE[1]}_v1.exr")


def ensure_sky_group(folder=None):
    """The node group, built (or rebuilt when its version is old) on first use.

    folder: where the LUT EXRs are (default: the extension's data/; tests pass their own)."""
    tree = bpy.data.node_groups.get(GROUP_NAME)
    if tree is not None and tree.get("firmament_version") == GROUP_VERSION:
        return tree
    for name in (sky_lut.LUT_FILES[0], sky_lut.LUT_FILES[1], sky_lut.LUT_FILES[3]):
        path = os.path.join(folder or DATA_DIR, name)
        if bpy.data.images.get(name) is None and not os.path.isfile(path):
            raise FileNotFoundError(f"Firmament sky table missing: {path} (run `make luts`)")
    if tree is None:
        tree = bpy.data.node_groups.new(GROUP_NAME, "ShaderNodeTree")
    _build(tree, folder)
    return tree


def sky_world(name="Firmament Sky World", folder=None):
    """A world: Firmament Sky group -> Background (strength 1) -> World Output. Returns (world, group node).

    Raises FileNotFoundError/ValueError (naming the file) before creating anything if a table is missing."""
    group = ensure_sky_group(folder)
    world = bpy.data.worlds.new(name)
    if world.node_tree is None:
        world.use_nodes = True
    nt = world.node_tree
    nt.nodes.clear()
    node = nt.nodes.new("ShaderNodeGroup")
    node.name = GROUP_NAME
    node.node_tree = group
    bg = nt.nodes.new("ShaderNodeBackground")
    bg.inputs["Strength"].default_value = 1.0
    out = nt.nodes.new("ShaderNodeOutputWorld")
    node.location, bg.location, out.location = (-300, 0), (0, 0), (250, 0)
    nt.links.new(node.outputs["Color"], bg.inputs["Color"])
    nt.links.new(bg.outputs["Background"], out.inputs["Surface"])
    return world, node


_written = {}   # group node pointer -> {input name: value} last written (cleared on undo/load)


def forget_written():
    _written.clear()


def set_frame(group_node, frame):
    """Write a core.sky.SkyFrame into a group node's inputs (only values that changed since the last write)."""
    values = {
        "Sun Direction": tuple(float(x) for x in frame.sun_dir),
        "Sun U": frame.sun_u, "Row 0": frame.row0, "Row 1": frame.row1, "Slice Mix": frame.slice_mix,
        "G 0": frame.g0, "G 1": frame.g1,
        "Ground": (*(float(x) for x in frame.ground_rgb), 1.0),
        "Overcast Amount": frame.overcast_amount,
        "Overcast Zenith": (*(float(x) for x in frame.overcast_zenith_rgb), 1.0),
        "Overcast Ground": (*(float(x) for x in frame.overcast_ground_rgb), 1.0),
        "Exposure": frame.exposure,
        "Sun Disk": (*(float(x) for x in frame.sun_disk_rgb), 1.0),
        "Sun Radius": frame.sun_radius,
        "Moon Direction": tuple(float(x) for x in frame.moon_dir),
        "Moon Lit": (*(float(x) for x in frame.moon_lit_rgb), 1.0),
        "Moon Shine": (*(float(x) for x in frame.moon_shine_rgb), 1.0),
        "Moon Radius": frame.moon_radius,
        "Star Rotation": tuple(float(x) for x in euler_xyz_from_matrix(frame.star_matrix)),
        "Star Scale": frame.star_scale,
    }
    inputs = group_node.inputs
    last = _written.setdefault(group_node.as_pointer(), {})
    # a node freed and another allocated at the same address, or an edit by hand: start afresh
    if last and inputs["Exposure"].default_value != last.get("Exposure"):
        last.clear()
    for name, value in values.items():
        if last.get(name) != value:
            inputs[name].default_value = value
            last[name] = value
