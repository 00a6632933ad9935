"""The "Firmament Sky" world node group: the talk's LUT sky, overcast mix and ground, in Cycles and EEVEE.

Per pixel it evaluates only what depends on the view direction, term for term like
core.sky.sky_radiance; the per-frame constants (core.sky.SkyFrame) reach the group's inputs
through View Layer attribute nodes that read world custom properties the frame handler writes
(set_frame; no drivers), or are written into the inputs directly (set_inputs). The LUTs are the EXR files in data/, loaded as
Non-Color float images (packed into the .blend so a file renders on a farm without the extension's
folder), sampled bilinearly between texel centres as core.sky_lut.sample_bilinear does: the group
fetches the four neighbouring texels with Closest interpolation and mixes them itself. (EEVEE's
Linear image sampling on llvmpipe is not a plain bilinear at the texel resolution: measured,
its weights between two columns read 0.16 instead of 0.08 and 0.81 instead of 0.87, and where the
twilight tables' terms cancel that drew 8 % stripes across the dawn sky; Cycles was exact.)
"""
import os

import bpy

from ...core import sky_lut
from ...core.celestial import euler_xyz_from_matrix
from ...core.sky import DISK_EDGE_WIDTH_RAD, STAR_HORIZON_FADE, STAR_MAP_SCALE
from .builder import new_world

STAR_MAP_SIZE = (2048, 1024)

GROUP_NAME = "Firmament Sky"
GROUP_VERSION = 7          # bump when the graph changes: existing groups are rebuilt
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

    def image(self, image, vector, interpolation='Linear'):
        n = self._place(self.nodes.new("ShaderNodeTexImage"))
        n.image = image
        n.interpolation = interpolation
        n.extension = 'EXTEND'
        self._feed(n.inputs["Vector"], vector)
        return n.outputs["Color"]

    def bilinear(self, image, corners, fx, fy):
        """Bilinear between four texel centres: corners = (uv00, uv10, uv01, uv11) at exact centres
        (fetched with Closest), fx, fy the weights towards the second column and row."""
        t00, t10, t01, t11 = (self.image(image, uv, 'Closest') for uv in corners)
        return self.mix(fy, self.mix(fx, t00, t10), self.mix(fx, t01, t11))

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

    # texel coordinates (centres at integers): sun column x from Sun U, view row y = row + t
    width = float(sky_lut.SUN_COUNT)
    x = g.math("MINIMUM", g.math("MAXIMUM", g.math("SUBTRACT", g.math("MULTIPLY", gin["Sun U"], width), 0.5), 0.0),
               width - 1.0)
    x0 = g.math("MINIMUM", g.math("FLOOR", x), width - 2.0)
    fx = g.math("SUBTRACT", x, x0)
    u0 = g.math("DIVIDE", g.math("ADD", x0, 0.5), width)
    u1 = g.math("DIVIDE", g.math("ADD", x0, 1.5), width)
    t0 = g.math("MINIMUM", g.math("FLOOR", t), float(sky_lut.VIEW_COUNT - 2))
    fy = g.math("SUBTRACT", t, t0)

    def slice_sky(row, gval):
        v0 = g.math("DIVIDE", g.math("ADD", g.math("ADD", row, t0), 0.5), height)
        v1 = g.math("DIVIDE", g.math("ADD", g.math("ADD", row, t0), 1.5), height)
        corners = (g.combine(u0, v0), g.combine(u1, v0), g.combine(u0, v1), g.combine(u1, v1))
        r = g.vmath("SCALE", g.bilinear(img_r, corners, fx, fy), scale=phase_r)
        m = g.vmath("SCALE", g.bilinear(img_m, corners, fx, fy), scale=phase_m(gval))
        tw = g.vmath("SCALE", g.bilinear(img_t, corners, fx, fy), scale=phase_t)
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
    glow = _night_glow(g, gin, view, sun, z, rot.outputs["Vector"])
    return g.vmath("ADD", g.vmath("ADD", disks, stars), glow)


def _night_glow(g, gin, view, sun, z, view_eq):
    """core.night_sky.night_sky_glow times Star Scale x STAR_MAP_SCALE (exposure and clouds), every ray."""
    from ...core import night_sky as ns
    s = g.math("MAXIMUM", z, 0.0)
    h = g.math("DEGREES", g.math("ARCSINE", g.math("MINIMUM", s, 1.0)))
    air_mass = g.math("DIVIDE", 1.0, g.math("ADD", s, g.math("MULTIPLY", 0.50572,
                                                              g.math("POWER", g.math("ADD", h, 6.07995), -1.6364))))
    t = g.math("POWER", 10.0, g.math("MULTIPLY", air_mass, -0.4 * ns.NIGHT_EXTINCTION_MAG))
    through = g.math("ADD", g.math("MULTIPLY", t, 1.0 - ns.SCATTERED_FRACTION), ns.SCATTERED_FRACTION)
    k = ns.EARTH_RADIUS_KM / (ns.EARTH_RADIUS_KM + ns.AIRGLOW_HEIGHT_KM)
    van_rhijn = g.math("DIVIDE", 1.0, g.math("SQRT", g.math("SUBTRACT", 1.0, g.math(
        "MULTIPLY", k * k, g.math("SUBTRACT", 1.0, g.math("MULTIPLY", s, s))))))
    elongation = g.math("DEGREES", g.math("ARCCOSINE", g.math("MINIMUM", g.math("MAXIMUM", g.vmath(
        "DOT_PRODUCT", view, sun), -1.0), 1.0)))
    e = g.math("MAXIMUM", elongation, ns.ZODIACAL_MIN_ELONGATION_DEG)
    in_plane = g.math("ADD", ns.ZODIACAL_FLOOR_S10, g.math("MULTIPLY", ns.ZODIACAL_NEAR_S10, g.math(
        "POWER", g.math("DIVIDE", 30.0, e), ns.ZODIACAL_POWER)))
    pole = tuple(float(x) for x in ns.ECLIPTIC_POLE_EQUATORIAL)
    beta = g.math("ABSOLUTE", g.math("DEGREES", g.math("ARCSINE", g.math("MINIMUM", g.math("MAXIMUM", g.vmath(
        "DOT_PRODUCT", view_eq, pole), -1.0), 1.0))))
    band = g.math("EXPONENT", g.math("DIVIDE", beta, -ns.ZODIACAL_BETA_SCALE_DEG))
    zodiacal = g.math("ADD", ns.ZODIACAL_POLE_S10, g.math("MULTIPLY", g.math("SUBTRACT", in_plane, ns.ZODIACAL_POLE_S10),
                                                            band))
    rgb = g.vmath("ADD", g.vmath("SCALE", tuple(float(x) for x in ns.AIRGLOW_RGB),
                                 scale=g.math("MULTIPLY", van_rhijn, ns.AIRGLOW_ZENITH_S10)),
                  g.vmath("SCALE", tuple(float(x) for x in ns.ZODIACAL_RGB), scale=zodiacal))
    above = g.math("GREATER_THAN", z, 0.0)
    scale = g.math("MULTIPLY", g.math("MULTIPLY", through, above),
                   g.math("MULTIPLY", gin["Star Scale"], STAR_MAP_SCALE * float(ns.S10_Y)))
    return g.vmath("SCALE", rgb, scale=scale)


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


def sky_world(name="Firmament Sky World", folder=None, wired=True):
    """A world: Firmament Sky group -> Background (strength 1) -> World Output. Returns (world, group node).

    wired (default): every group input is fed by a View Layer attribute that set_frame writes (see
    wire_world); wired=False leaves the inputs open for set_inputs or a user's own nodes.
    Raises FileNotFoundError/ValueError (naming the file) before creating anything if a table is missing."""
    group = ensure_sky_group(folder)
    world, nt = new_world(name)
    # the AO distance (Cycles' Fast GI, the engine's SSAO reach): 1 m, local occlusion over the probe
    # grids' large-scale one; a new world's 10 m darkened a whole yard twice (measured: -1.6 dB)
    world.light_settings.distance = 1.0
    # Cycles' light-sampling map of the world: the sky lights smoothly (the sun's disk is drawn for
    # camera rays only, the sun lamp lights), so 256 x 128 texels do; Automatic picks 1024 and builds
    # it by evaluating this group about a million times before every render: 11 s of a 128 x 72 test
    # render's 16 s here, 0.7 s at 256
    world.cycles.sampling_method = 'MANUAL'
    world.cycles.sample_map_resolution = 256
    node = nt.nodes.new("ShaderNodeGroup")
    node.name = GROUP_NAME
    node.node_tree = group
    bg = nt.nodes.new("ShaderNodeBackground")
    bg.inputs["Strength"].default_value = 1.0
    out = nt.nodes.new("ShaderNodeOutputWorld")
    node.location, bg.location, out.location = (-300, 0), (0, 0), (250, 0)
    nt.links.new(node.outputs["Color"], bg.inputs["Color"])
    nt.links.new(bg.outputs["Background"], out.inputs["Surface"])
    if wired:
        wire_world(world)
    return world, node


# ---------------------------------------------------------------------------------------------
# per-frame values: world custom properties read by View Layer attribute nodes
# ---------------------------------------------------------------------------------------------
#
# Writing a node socket's default_value costs ~17 us in Blender 5.3 (each write runs the node-tree
# update), and the frame handler changes ~12 of them every frame. A custom property on the world
# costs ~0.5 us, and an Attribute node of type View Layer reads it in both Cycles and EEVEE (looked
# up in the view layer, the scene, then the world; re-read on every frame of an animation render,
# tests/blender/test_sky_nodes.py). So the rig's world feeds the group's per-frame inputs from such
# attributes, set_frame writes them as world custom properties, and one world.update_tag() tells
# the depsgraph. EEVEE's shader compilation on llvmpipe grows steeply with the number of distinct
# View Layer attributes (measured: 8 -> +0.4 s, 12 -> +3 s, 16 -> over 100 s), so the values are
# packed four to an attribute (RGB/XYZ in Vector/Color, the fourth in Alpha) into 8 attributes.
# What changes only when the haziness crosses a table slice (Row, G) or never (the radii) stays in
# the group node's own inputs, written only when it changes.

ATTRIBUTE_PREFIX = "firmament_sky_"
WIRING_KEY = "firmament_sky_wiring"     # world custom property: the wiring version of its attributes
WIRING_VERSION = 2

# (attribute suffix, 3-component input, 4th component: a float input or (vector input, index))
PACKS = (
    ("sun", "Sun Direction", "Sun U"),
    ("moon", "Moon Direction", "Star Scale"),
    ("ground", "Ground", "Exposure"),
    ("overcast", "Overcast Zenith", "Overcast Amount"),
    ("overcast_ground", "Overcast Ground", "Slice Mix"),
    ("sun_disk", "Sun Disk", ("Star Rotation", 0)),
    ("moon_lit", "Moon Lit", ("Star Rotation", 1)),
    ("moon_shine", "Moon Shine", ("Star Rotation", 2)),
)
SOCKET_INPUTS = ("Row 0", "Row 1", "G 0", "G 1", "Sun Radius", "Moon Radius")
_KINDS = {name: kind for name, kind, _default in INPUTS}
_ATTRIBUTES = tuple((ATTRIBUTE_PREFIX + suffix, rgb, fourth) for suffix, rgb, fourth in PACKS)
_EXPOSURE_ATTRIBUTE = ATTRIBUTE_PREFIX + "ground"
STAR_ROTATION_NODE = "Firmament Star Rotation"


def attribute_of(input_name):
    """(world custom property, component index) that carries a group input's value in a wired world:
    index None for a 3-component input (components 0-2), 3 for a float in the fourth component;
    None for the inputs kept as sockets."""
    for attr, rgb, fourth in _ATTRIBUTES:
        if rgb == input_name:
            return attr, None
        if fourth == input_name:
            return attr, 3
    return None


def frame_values(frame):
    """{group input name: value} of a core.sky.SkyFrame: floats, and 3-tuples for vectors and colours."""
    def v3(x):
        return float(x[0]), float(x[1]), float(x[2])
    return {
        "Sun Direction": v3(frame.sun_dir),
        "Sun U": float(frame.sun_u), "Row 0": float(frame.row0), "Row 1": float(frame.row1),
        "Slice Mix": float(frame.slice_mix), "G 0": float(frame.g0), "G 1": float(frame.g1),
        "Ground": v3(frame.ground_rgb),
        "Overcast Amount": float(frame.overcast_amount),
        "Overcast Zenith": v3(frame.overcast_zenith_rgb),
        "Overcast Ground": v3(frame.overcast_ground_rgb),
        "Exposure": float(frame.exposure),
        "Sun Disk": v3(frame.sun_disk_rgb),
        "Sun Radius": float(frame.sun_radius),
        "Moon Direction": v3(frame.moon_dir),
        "Moon Lit": v3(frame.moon_lit_rgb),
        "Moon Shine": v3(frame.moon_shine_rgb),
        "Moon Radius": float(frame.moon_radius),
        "Star Rotation": v3(euler_xyz_from_matrix(frame.star_matrix)),
        "Star Scale": float(frame.star_scale),
    }


def _packed(values, rgb, fourth):
    if isinstance(fourth, tuple):
        return (*values[rgb], values[fourth[0]][fourth[1]])
    return (*values[rgb], values[fourth])


def _socket_values(node):
    """The group node's current input values in frame_values' form (what a wired world starts from)."""
    out = {}
    for name, kind, _default in INPUTS:
        v = node.inputs[name].default_value
        out[name] = float(v) if kind == "NodeSocketFloat" else (float(v[0]), float(v[1]), float(v[2]))
    return out


def wire_world(world):
    """Feed the world's Firmament Sky node from its 8 View Layer attributes (idempotent).

    Seeds each missing custom property from the node's current input values, so a wired world
    renders as before until set_frame writes. Returns False when the world has no Firmament Sky node."""
    nt = world.node_tree
    node = nt.nodes.get(GROUP_NAME) if nt is not None else None
    if node is None or getattr(node, "node_tree", None) is None:
        return False
    current = _socket_values(node)
    x0, y0 = node.location
    alphas = {}
    for i, (attr, rgb, fourth) in enumerate(_ATTRIBUTES):
        an = nt.nodes.get(attr)
        if an is None or an.bl_idname != "ShaderNodeAttribute":
            an = nt.nodes.new("ShaderNodeAttribute")
            an.name = attr
        an.label = f"{rgb} + {fourth if isinstance(fourth, str) else fourth[0] + ' ' + 'XYZ'[fourth[1]]}"
        an.attribute_type = 'VIEW_LAYER'
        an.attribute_name = attr
        an.hide = True
        an.location = (x0 - 420, y0 - 40 * i)
        out = an.outputs["Vector"] if _KINDS[rgb] == "NodeSocketVector" else an.outputs["Color"]
        nt.links.new(out, node.inputs[rgb])
        if isinstance(fourth, tuple):
            alphas[fourth[1]] = an.outputs["Alpha"]
        else:
            nt.links.new(an.outputs["Alpha"], node.inputs[fourth])
        if attr not in world:
            world[attr] = _packed(current, rgb, fourth)
    combine = nt.nodes.get(STAR_ROTATION_NODE)
    if combine is None:
        combine = nt.nodes.new("ShaderNodeCombineXYZ")
        combine.name = STAR_ROTATION_NODE
    combine.hide = True
    combine.location = (x0 - 200, y0 - 40 * len(_ATTRIBUTES))
    for k in range(3):
        nt.links.new(alphas[k], combine.inputs[k])
    nt.links.new(combine.outputs[0], node.inputs["Star Rotation"])
    world[WIRING_KEY] = WIRING_VERSION
    _written.pop(world.as_pointer(), None)
    return True


_written = {}   # world pointer -> {attribute or input: value} last written (cleared on undo/load)


def forget_written():
    _written.clear()


def set_frame(world, frame):
    """Write a core.sky.SkyFrame into a Firmament world: its packed custom properties and the few
    socket inputs, only what changed since the last write, then one update tag. Wires an older
    world's group on first use."""
    if world.get(WIRING_KEY) != WIRING_VERSION and not wire_world(world):
        return
    node = world.node_tree.nodes.get(GROUP_NAME)
    values = frame_values(frame)
    last = _written.setdefault(world.as_pointer(), {})
    # a world freed and another allocated at the same address, or an edit by hand: start afresh
    if last:
        stored = world.get(_EXPOSURE_ATTRIBUTE)
        if stored is None or tuple(stored) != last.get(_EXPOSURE_ATTRIBUTE):
            last.clear()
    changed = False
    for attr, rgb, fourth in _ATTRIBUTES:
        value = _packed(values, rgb, fourth)
        if last.get(attr) != value:
            world[attr] = value
            last[attr] = value
            changed = True
    for name in SOCKET_INPUTS:
        value = values[name]
        if last.get(name) != value:
            node.inputs[name].default_value = value
            last[name] = value
    if changed:
        world.update_tag()


def set_inputs(group_node, frame):
    """Write a core.sky.SkyFrame straight into a group node's open inputs (an unwired world, or a user's
    own node setup); colours get alpha 1."""
    inputs = group_node.inputs
    values = frame_values(frame)
    for name, kind, _default in INPUTS:
        value = values[name]
        inputs[name].default_value = (*value, 1.0) if kind == "NodeSocketColor" else value
