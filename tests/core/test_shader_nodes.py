"""core.shader_nodes (the numpy twin of nodes_lib.glsl) on its own: identities Blender's nodes keep
(HSV and HSL round trips, MIX is a lerp, a factor of 0 returns the first colour for every blend
mode that mixes, Map Range maps its ends, Mapping's TEXTURE inverts POINT), the "safe" operations'
zeros, and image sampling at texel centres returns the texels for every interpolation that
interpolates them exactly. The GLSL side is compared in tests/gpu/test_node_glsl.py and the whole
compiler against Cycles in tests/gpu/test_node_compiler.py."""
import numpy as np
import pytest

from core import shader_nodes as sn

RNG = np.random.default_rng(0)


def test_colour_space_round_trips():
    c = RNG.uniform(0, 1, (500, 3))
    assert np.allclose(sn.hsv_to_rgb(sn.rgb_to_hsv(c)), c, atol=1e-12)
    assert np.allclose(sn.hsl_to_rgb(sn.rgb_to_hsl(c)), c, atol=1e-12)
    grey = np.full((4, 3), 0.4)
    assert np.allclose(sn.rgb_to_hsv(grey)[:, :2], 0.0)


@pytest.mark.parametrize("mode", [m for m in sn.BLEND_MODES if m not in ("SUBTRACT", "ADD", "DIVIDE", "LINEAR_LIGHT",
                                                                           "SCREEN", "DODGE", "BURN", "SATURATION", "VALUE")])
def test_blend_with_zero_factor_keeps_the_first_colour(mode):
    a, b = RNG.uniform(0.05, 1, (100, 3)), RNG.uniform(0.05, 1, (100, 3))
    assert np.allclose(sn.mix_color(mode, 0.0, a, b), a, atol=1e-12)


def test_mix_is_a_lerp_and_clamps_its_factor():
    a, b = RNG.uniform(0, 1, (10, 3)), RNG.uniform(0, 1, (10, 3))
    assert np.allclose(sn.mix_color("MIX", 0.25, a, b), 0.75 * a + 0.25 * b)
    assert np.allclose(sn.mix_color("MIX", 1.7, a, b), b)                 # clamp_factor (the node's default)
    assert np.allclose(sn.mix_color("MIX", 1.7, a, b, clamp_factor=False), a + 1.7 * (b - a))


def test_safe_math_returns_zero_where_undefined():
    assert sn.math("DIVIDE", 3.0, 0.0) == 0.0
    assert sn.math("SQRT", -4.0) == 0.0
    assert sn.math("LOGARITHM", -1.0, 10.0) == 0.0
    assert sn.math("POWER", -8.0, 1.0 / 3.0) == 0.0                      # negative base, fractional exponent
    assert sn.math("POWER", -2.0, 3.0) == -8.0
    assert sn.math("MODULO", 5.0, 0.0) == 0.0
    assert sn.math("MODULO", -5.0, 3.0) == -2.0                          # C fmod: truncated
    assert sn.math("FLOORED_MODULO", -5.0, 3.0) == 1.0
    assert sn.math("ADD", 0.7, 0.6, use_clamp=True) == 1.0
    v, _ = sn.vector_math("DIVIDE", [1.0, 2.0, 3.0], [0.0, 2.0, 0.0])
    assert np.allclose(v, [0.0, 1.0, 0.0])


def test_map_range_maps_its_ends():
    for interp in ("LINEAR", "SMOOTHSTEP", "SMOOTHERSTEP"):
        assert np.isclose(sn.map_range(2.0, 2.0, 5.0, -1.0, 3.0, interpolation=interp), -1.0)
        assert np.isclose(sn.map_range(5.0, 2.0, 5.0, -1.0, 3.0, interpolation=interp), 3.0)
    assert sn.map_range(9.0, 2.0, 5.0, -1.0, 3.0) == 3.0                 # clamped
    assert np.isclose(sn.map_range(9.0, 2.0, 5.0, -1.0, 3.0, clamp_result=False), -1.0 + 7.0 / 3.0 * 4.0)


def test_mapping_texture_inverts_point():
    v = RNG.uniform(-2, 2, (50, 3))
    loc, rot, scl = np.array([0.3, -0.2, 0.5]), np.array([0.4, -0.7, 1.1]), np.array([1.5, 0.7, 2.0])
    p = sn.mapping(v, loc, rot, scl, "POINT")
    back = sn.mapping(p, loc, rot, 1.0 / scl, "TEXTURE")
    # TEXTURE is (R^T (v - loc)) / scale: with 1 / scale it undoes POINT's R (v scale) + loc
    assert np.allclose(back, v * scl * scl, atol=1e-12)
    r = sn.euler_matrix(rot)
    assert np.allclose(r @ r.T, np.eye(3), atol=1e-12) and np.isclose(np.linalg.det(r), 1.0)


@pytest.mark.parametrize("interp", ["Closest", "Linear"])
@pytest.mark.parametrize("ext", sn.EXTENSIONS)
def test_image_sampling_reads_texels_at_their_centres(interp, ext):
    img = RNG.uniform(0, 1, (3, 5, 4))
    j, i = np.mgrid[0:3, 0:5]
    uv = np.stack([(i + 0.5) / 5, (j + 0.5) / 3], -1)
    assert np.allclose(sn.image_sample(img, uv, interp, ext), img, atol=1e-12)


def test_image_extension_modes_outside_the_square():
    img = RNG.uniform(0, 1, (4, 4, 4))
    uv = np.array([[1.125, 0.375], [-0.125, 0.375]])
    assert np.allclose(sn.image_sample(img, uv, "Closest", "CLIP"), 0.0)
    assert np.allclose(sn.image_sample(img, uv[:1], "Closest", "REPEAT"), img[1, 0])
    assert np.allclose(sn.image_sample(img, uv[:1], "Closest", "EXTEND"), img[1, 3])
    assert np.allclose(sn.image_sample(img, uv[:1], "Closest", "MIRROR"), img[1, 3])
    cubic = sn.image_sample(np.ones((4, 4, 4)), RNG.uniform(0, 1, (20, 2)), "Cubic", "REPEAT")
    assert np.allclose(cubic, 1.0)                                        # B-spline weights sum to 1


def test_fresnel_and_layer_weight_limits():
    assert np.isclose(sn.fresnel(1.5, 1.0), 0.04)
    assert np.isclose(sn.fresnel(1.5, 0.0), 1.0)
    fr, facing = sn.layer_weight(0.5, 1.0)
    assert np.isclose(facing, 0.0) and np.isclose(fr, sn.fresnel(2.0, 1.0))


def test_object_random_is_cycles_hash_of_the_name():
    # measured in Cycles (Object Info > Random into an Emission, tests/gpu/test_node_compiler.py's setup)
    for name, cycles in (("Plane", 0.13576430082321167), ("Plane.001", 0.4241271913051605),
                         ("Plane.002", 0.7039015293121338), ("Plane.003", 0.9411532878875732)):
        assert sn.object_random(name) == pytest.approx(cycles, abs=1e-7)
    assert sn.object_random("x", random_id=0xFFFFFFFF) == 1.0
