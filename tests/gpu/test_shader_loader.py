"""The GLSL shader loader (addon/engine/shaders.py) on the gpu module under Mesa llvmpipe.

Include resolution is plain Python (tmp files); compile-error mapping compiles the deliberately
broken shaders in tests/gpu/glsl/; rendering tests draw into a small RGBA32F framebuffer and
compare the readback with numpy. Tolerances are stated next to each comparison.
"""
import ast
import os

import numpy as np
import pytest

import gpu

GLSL_TEST_DIR = os.path.join(os.path.dirname(os.path.abspath(__file__)), "glsl")   # test-only shaders

CLEAR = (-1.0, -1.0, -1.0, -1.0)   # a value no shader here writes
PATTERN_PCS = (("FLOAT", "u_gain"), ("FLOAT", "u_offset"), ("INT", "u_mode"))


# ------------------------------------------------------------------------------------------
# helpers
# ------------------------------------------------------------------------------------------

def write(dirpath, name, text):
    path = os.path.join(str(dirpath), name)
    os.makedirs(os.path.dirname(path), exist_ok=True)
    with open(path, "w", encoding="utf-8") as fh:
        fh.write(text)
    return os.path.realpath(path)


def marker_line(path, marker="EXPECTED-ERROR"):
    with open(path, encoding="utf-8") as fh:
        hits = [i for i, text in enumerate(fh.read().split("\n"), start=1) if marker in text]
    assert len(hits) == 1, f"{path}: expected one {marker} line, found {hits}"
    return hits[0]


def texture(array):
    """An RGBA32F texture from a float32 array shaped (H, W, 4) or (D, H, W, 4), row y=0 first."""
    array = np.ascontiguousarray(array, dtype=np.float32)
    size = tuple(reversed(array.shape[:-1]))       # (W, H) or (W, H, D)
    buf = gpu.types.Buffer("FLOAT", array.size, array.ravel())
    tex = gpu.types.GPUTexture(size, format="RGBA32F", data=buf)
    return tex


def render(w, h, draw):
    """Run draw() with a fresh w x h RGBA32F framebuffer bound; return its pixels (H, W, 4)."""
    target = gpu.types.GPUTexture((w, h), format="RGBA32F")
    fb = gpu.types.GPUFrameBuffer(color_slots=(target,))
    with fb.bind():
        fb.clear(color=CLEAR)
        draw()
        buf = fb.read_color(0, 0, w, h, 4, 0, "FLOAT")
    return np.array(buf.to_list(), dtype=np.float32).reshape(h, w, 4)


def pixel_uv(w, h):
    """The uv fullscreen_vert.glsl gives each pixel centre, as (H, W) arrays."""
    u = (np.arange(w, dtype=np.float64) + 0.5) / w
    v = (np.arange(h, dtype=np.float64) + 0.5) / h
    return np.meshgrid(u, v)


# ------------------------------------------------------------------------------------------
# include resolution (pure Python)
# ------------------------------------------------------------------------------------------

def assert_line_map_faithful(res):
    """Every output line is its origin line, verbatim, or (for a directive) that line commented out."""
    cache = {}
    for out_text, (path, line) in zip(res.lines, res.line_map):
        if path not in cache:
            with open(path, encoding="utf-8") as fh:
                cache[path] = fh.read().split("\n")
        original = cache[path][line - 1]
        if out_text != original:
            assert out_text.startswith("// " + original.strip()), (out_text, path, line)


def test_nested_includes_paste_in_order_with_a_faithful_line_map(shaders, tmp_path):
    c = write(tmp_path, "sub/c_lib.glsl", "#ifndef C_LIB\n#define C_LIB\nfloat c() { return 3.0; }\n#endif\n")
    b = write(tmp_path, "sub/b_lib.glsl",
              "#ifndef B_LIB\n#define B_LIB\n#include \"c_lib.glsl\"\nfloat b() { return c(); }\n#endif\n")
    a = write(tmp_path, "a_frag.glsl", "// top\n#include \"sub/b_lib.glsl\"\nvoid main() { b(); }\n")
    res = shaders.resolve_includes("a_frag.glsl", (str(tmp_path),))
    assert res.files == (a, b, c)
    body = [t for t in res.lines if not t.startswith("//")]
    assert body.index("float c() { return 3.0; }") < body.index("float b() { return c(); }") \
        < body.index("void main() { b(); }")
    assert len(res.line_map) == len(res.lines) == res.source.count("\n")
    assert res.line_map[res.lines.index("float c() { return 3.0; }")] == (c, 3)
    assert res.line_map[res.lines.index("void main() { b(); }")] == (a, 3)
    assert "#include" not in "\n".join(t for t in res.lines if not t.startswith("//"))
    assert_line_map_faithful(res)


def test_each_file_is_pasted_once(shaders, tmp_path):
    write(tmp_path, "d_lib.glsl", "#ifndef D_LIB\n#define D_LIB\nfloat d() { return 1.0; }\n#endif\n")
    write(tmp_path, "b_lib.glsl", "#ifndef B_LIB\n#define B_LIB\n#include \"d_lib.glsl\"\n#endif\n")
    write(tmp_path, "c_lib.glsl", "#ifndef C_LIB\n#define C_LIB\n#include \"d_lib.glsl\"\n#endif\n")
    write(tmp_path, "a_frag.glsl",
          "#include \"b_lib.glsl\"\n#include \"c_lib.glsl\"\n#include \"d_lib.glsl\"\nvoid main() {}\n")
    res = shaders.resolve_includes("a_frag.glsl", (str(tmp_path),))
    assert res.source.count("float d()") == 1
    assert sum("(already included)" in t for t in res.lines) == 2
    assert_line_map_faithful(res)


def test_an_include_guard_already_defined_skips_another_file(shaders, tmp_path):
    # Two different files (say, a vendored copy) with the same guard: only the first is pasted.
    guarded = ("/* doc */\n#ifndef SAME_GUARD\n#define SAME_GUARD\nfloat {}() {{ return 1.0; }}\n"
               "#endif /* SAME_GUARD */\n")
    write(tmp_path, "one/x_lib.glsl", guarded.format("first"))
    write(tmp_path, "two/x_lib.glsl", guarded.format("second"))
    write(tmp_path, "a_frag.glsl", "#include \"one/x_lib.glsl\"\n#include \"two/x_lib.glsl\"\nvoid main() {}\n")
    res = shaders.resolve_includes("a_frag.glsl", (str(tmp_path),))
    assert "float first()" in res.source and "float second()" not in res.source
    assert any("include guard already defined" in t for t in res.lines)


def test_include_guard_detection(shaders):
    guard = shaders.include_guard
    assert guard("// c\n\n#ifndef A_LIB\n#define A_LIB\nx\n#endif // A_LIB\n\n".split("\n")) == "A_LIB"
    assert guard("/* multi\n line */\n#ifndef A\n#define A\n#endif".split("\n")) == "A"
    assert guard("#ifndef A\n#define B\n#endif".split("\n")) is None
    assert guard("#ifndef A\n#define A\n#endif\nfloat after;".split("\n")) is None


def test_include_cycle_names_the_chain(shaders, tmp_path):
    write(tmp_path, "a_lib.glsl", "#ifndef A_LIB\n#define A_LIB\n#include \"b_lib.glsl\"\n#endif\n")
    b = write(tmp_path, "b_lib.glsl", "#ifndef B_LIB\n#define B_LIB\n\n#include \"a_lib.glsl\"\n#endif\n")
    write(tmp_path, "main_frag.glsl", "#include \"a_lib.glsl\"\nvoid main() {}\n")
    with pytest.raises(shaders.ShaderSourceError) as err:
        shaders.resolve_includes("main_frag.glsl", (str(tmp_path),))
    e = err.value
    assert (e.file, e.line) == (b, 4)
    assert "include cycle: a_lib.glsl -> b_lib.glsl -> a_lib.glsl" in e.message
    assert str(e).startswith(f"{b}:4: ")


def test_a_file_including_itself_is_a_cycle(shaders, tmp_path):
    a = write(tmp_path, "self_frag.glsl", "#include \"self_frag.glsl\"\n")
    with pytest.raises(shaders.ShaderSourceError, match="include cycle: self_frag.glsl -> self_frag.glsl") as err:
        shaders.resolve_includes(a)
    assert (err.value.file, err.value.line) == (a, 1)


def test_missing_include_names_the_including_file_and_line(shaders, tmp_path):
    write(tmp_path, "ok_lib.glsl", "#ifndef OK_LIB\n#define OK_LIB\n#endif\n")
    lib = write(tmp_path, "mid_lib.glsl",
                "#ifndef MID_LIB\n#define MID_LIB\n#include \"ok_lib.glsl\"\n\n#include \"nowhere_lib.glsl\"\n#endif\n")
    write(tmp_path, "main_frag.glsl", "#include \"mid_lib.glsl\"\n")
    with pytest.raises(shaders.ShaderSourceError) as err:
        shaders.resolve_includes("main_frag.glsl", (str(tmp_path),))
    e = err.value
    assert (e.file, e.line) == (lib, 5)
    assert str(e).startswith(f"{lib}:5: cannot find included file \"nowhere_lib.glsl\"")


def test_missing_entry_file_and_bad_directives(shaders, tmp_path):
    with pytest.raises(shaders.ShaderSourceError, match="cannot find shader source"):
        shaders.resolve_includes("absent_frag.glsl", (str(tmp_path),))
    bad = write(tmp_path, "angle_frag.glsl", "\n#include <common_lib.glsl>\n")
    with pytest.raises(shaders.ShaderSourceError, match="quoted file name") as err:
        shaders.resolve_includes(bad)
    assert (err.value.file, err.value.line) == (bad, 2)
    ver = write(tmp_path, "version_frag.glsl", "#version 450\n")
    with pytest.raises(shaders.ShaderSourceError, match="no #version"):
        shaders.resolve_includes(ver)


def test_blender_require_pragma_is_an_include(shaders, tmp_path):
    write(tmp_path, "r_frag.glsl", "#pragma BLENDER_REQUIRE(common_lib.glsl)\nvoid main() {}\n")
    res = shaders.resolve_includes("r_frag.glsl", (str(tmp_path), shaders.GLSL_DIR))
    assert "float luminance(vec3 linear_rgb)" in res.source


def test_shipped_sources_follow_the_conventions(shaders):
    names = sorted(n for n in os.listdir(shaders.GLSL_DIR) if n.endswith(".glsl"))
    assert "common_lib.glsl" in names and "fullscreen_vert.glsl" in names
    for name in names:
        assert name.rsplit("_", 1)[-1] in ("lib.glsl", "vert.glsl", "frag.glsl", "comp.glsl"), name
        with open(os.path.join(shaders.GLSL_DIR, name), encoding="utf-8") as fh:
            lines = fh.read().split("\n")
        if name.endswith("_lib.glsl"):
            assert shaders.include_guard(lines), f"{name} has no #ifndef/#define/#endif guard"
        shaders.resolve_includes(name)     # every include resolves, no cycles


def test_module_does_not_import_gpu_at_import_time(shaders):
    with open(shaders.__file__, encoding="utf-8") as fh:
        tree = ast.parse(fh.read())
    top = [n for n in tree.body if isinstance(n, (ast.Import, ast.ImportFrom))]
    names = {a.name.split(".")[0] for n in top for a in n.names} | \
            {(n.module or "").split(".")[0] for n in top if isinstance(n, ast.ImportFrom)}
    assert not names & {"gpu", "bpy", "gpu_extras", "bgl"}, names
    assert shaders.GLSL_DIR.endswith("shaders_glsl") and os.path.isdir(shaders.GLSL_DIR)


def test_desc_tables_are_frozen_and_checked(shaders):
    d = shaders.fullscreen_desc("t", "test_pattern_frag.glsl", push_constants=[["FLOAT", "u_gain"]],
                                images=[(0, "RGBA16F", "FLOAT_2D", "img", {"WRITE", "READ"})])
    assert d.push_constants == (("FLOAT", "u_gain"),)
    assert d.images == ((0, "RGBA16F", "FLOAT_2D", "img", ("READ", "WRITE")),)
    assert hash(d) == hash(shaders.fullscreen_desc("t", "test_pattern_frag.glsl",
                                                   push_constants=(("FLOAT", "u_gain"),),
                                                   images=((0, "RGBA16F", "FLOAT_2D", "img", {"READ", "WRITE"}),)))
    with pytest.raises(ValueError, match="cannot set unsigned"):
        shaders.fullscreen_desc("u", "test_pattern_frag.glsl", push_constants=(("UINT", "u_n"),))
    with pytest.raises(ValueError, match="share a slot"):
        shaders.fullscreen_desc("s", "x_frag.glsl", samplers=((0, "FLOAT_2D", "a"), (0, "FLOAT_2D", "b")))
    with pytest.raises(ValueError, match="local_group_size"):
        shaders.ShaderDesc("c", compute="x_comp.glsl")
    with pytest.raises(ValueError, match="vertex and fragment"):
        shaders.ShaderDesc("v", vertex="fullscreen_vert.glsl")


# ------------------------------------------------------------------------------------------
# compiling and compile errors
# ------------------------------------------------------------------------------------------

def broken_desc(shaders, fragment, vertex="fullscreen_vert.glsl", **kw):
    return shaders.ShaderDesc(name=fragment.removesuffix(".glsl"), vertex=vertex, fragment=fragment,
                              vertex_in=shaders.FULLSCREEN_VERTEX_IN, interface=shaders.FULLSCREEN_INTERFACE,
                              fragment_out=((0, "VEC4", "out_color"),), include_dirs=(GLSL_TEST_DIR,), **kw)


def compile_error(shaders, desc):
    with pytest.raises(shaders.ShaderCompileError) as err:
        shaders.load_shader(desc)
    return err.value


def test_compile_error_in_an_included_file_names_that_file_and_line(shaders, capfd):
    e = compile_error(shaders, broken_desc(shaders, "broken_frag.glsl"))
    lib = os.path.realpath(os.path.join(GLSL_TEST_DIR, "broken_lib.glsl"))
    line = marker_line(lib)
    assert (e.file, e.line) == (lib, line)
    assert str(e).startswith(f"{lib}:{line}:")
    first = e.diagnostics[0]
    assert first.stage == "fragment" and first.mapped
    assert "undefined_in_lib" in first.message and "undeclared" in first.message
    assert "undefined_in_lib" in first.source_line
    assert "undefined_in_lib" in e.log and "--- driver output ---" in str(e)
    # The captured text is written back to the fd it came from (Blender's log: fd 1), so nothing
    # is lost and pytest shows it with a failure.
    out, err = capfd.readouterr()
    assert "undefined_in_lib" in out + err


def test_compile_error_after_nested_includes_maps_into_the_main_file(shaders):
    e = compile_error(shaders, broken_desc(shaders, "broken_main_frag.glsl"))
    main = os.path.realpath(os.path.join(GLSL_TEST_DIR, "broken_main_frag.glsl"))
    assert (e.file, e.line) == (main, marker_line(main))
    assert "undefined_in_main" in e.message


def test_compile_error_in_the_vertex_stage(shaders):
    desc = shaders.ShaderDesc(name="broken_vert", vertex="broken_vert.glsl", fragment="test_pattern_frag.glsl",
                              vertex_in=shaders.FULLSCREEN_VERTEX_IN, interface=shaders.FULLSCREEN_INTERFACE,
                              push_constants=PATTERN_PCS, fragment_out=((0, "VEC4", "out_color"),),
                              include_dirs=(GLSL_TEST_DIR,))
    e = compile_error(shaders, desc)
    vert = os.path.realpath(os.path.join(GLSL_TEST_DIR, "broken_vert.glsl"))
    assert (e.file, e.line) == (vert, marker_line(vert))
    assert e.diagnostics[0].stage == "vertex"


def test_compile_error_in_typedef_source_is_found_by_its_code_line(shaders):
    # Blender attributes typedef_source errors to its own gpu_shader_python_base.glsl; the loader
    # finds the line from the code Blender echoes.
    desc = shaders.fullscreen_desc("typedef_err", "test_pattern_frag.glsl", push_constants=PATTERN_PCS,
                                   typedef_source="broken_types_lib.glsl", include_dirs=(GLSL_TEST_DIR,))
    e = compile_error(shaders, desc)
    types = os.path.realpath(os.path.join(GLSL_TEST_DIR, "broken_types_lib.glsl"))
    assert (e.file, e.line) == (types, marker_line(types))
    assert e.diagnostics[0].mapped
    assert len([d for d in e.diagnostics if d.line == e.line]) == 1   # vertex + fragment copies merged


def test_parse_compile_log_shape(shaders):
    """The exact text Blender 5.3 writes to fd 2 for a Mesa compile error, parsed offline."""
    res = shaders.ResolvedSource(source="a\nb\n  x = y + z;\n", line_map=(("f.glsl", 10), ("g.glsl", 1), ("g.glsl", 2)),
                                 files=("f.glsl", "g.glsl"))
    log = ("00:00.593  gpu.shader       | ERROR pyGPU_Shader FragShader: \n"
           "                            |       | \n"
           "                            |   396 |   x = y + z;\n"
           "                            |       |       ^\n"
           "                            |       | python_shader.glsl:3:7: Error: `y' undeclared\n"
           "                            |       | \n"
           "                            |       |   x = y + z;\n"
           "                            |       |           ^\n"
           "                            |       | python_shader.glsl:3:11: Error: `z' undeclared\n"
           "                            | \n")
    diags = shaders.parse_compile_log(log, {"fragment": res})
    assert [(d.stage, d.file, d.line, d.column, d.message) for d in diags] == [
        ("fragment", "g.glsl", 2, 7, "Error: `y' undeclared"),
        ("fragment", "g.glsl", 2, 11, "Error: `z' undeclared")]


def test_build_create_info_alone_compiles(shaders):
    import gc
    desc = shaders.fullscreen_desc("pattern_info", "test_pattern_frag.glsl", push_constants=PATTERN_PCS,
                                   include_dirs=(GLSL_TEST_DIR,))
    info = shaders.build_create_info(desc)
    gc.collect()     # the create-info must keep its interface and sources alive by itself
    assert isinstance(gpu.shader.create_from_info(info), gpu.types.GPUShader)


def test_load_shader_caches_by_desc_and_source(shaders, tmp_path):
    pcs = PATTERN_PCS
    with open(os.path.join(GLSL_TEST_DIR, "test_pattern_frag.glsl"), encoding="utf-8") as fh:
        text = fh.read()
    write(tmp_path, "copy_frag.glsl", text)
    desc = shaders.fullscreen_desc("cache_probe", "copy_frag.glsl", push_constants=pcs, include_dirs=(str(tmp_path),))
    first = shaders.load_shader(desc)
    assert shaders.load_shader(desc) is first
    write(tmp_path, "copy_frag.glsl", text + "\n// edited\n")
    assert shaders.load_shader(desc) is not first


# ------------------------------------------------------------------------------------------
# rendering
# ------------------------------------------------------------------------------------------

def test_pattern_shader_matches_numpy(shaders):
    w, h = 16, 8
    shader = shaders.load_shader(shaders.fullscreen_desc("test_pattern", "test_pattern_frag.glsl",
                                                         push_constants=PATTERN_PCS, include_dirs=(GLSL_TEST_DIR,)))
    gain, offset, mode = 1.5, 0.25, 3
    got = render(w, h, lambda: shaders.draw_fullscreen(
        shader, uniforms={"u_gain": gain, "u_offset": np.float32(offset), "u_mode": mode}))
    u, v = pixel_uv(w, h)
    want = np.stack([u * gain,
                     np.clip(v * 2.0 - offset, 0.0, 1.0),
                     0.2126 * u + 0.7152 * v + 0.0722 * offset,      # Rec.709 luminance
                     np.sin(np.pi * u) * mode], axis=-1)
    # Tolerance: float32 arithmetic and llvmpipe's sin(); 1e-5 is ~100 ulp at these magnitudes.
    np.testing.assert_allclose(got, want, rtol=0, atol=1e-5)
    assert shaders.fullscreen_batch() is shaders.fullscreen_batch(shader)


def two_sampler_desc(shaders, b_is_3d, with_level):
    defines = [("TEX_B_IS_3D",), ("TEX_B_LAYER", "1")] if b_is_3d else []
    pcs = [("INT", "u_level")] if with_level else []
    if with_level:
        defines.append(("USE_LEVEL",))
    return shaders.fullscreen_desc(
        f"two_sampler_{'3d' if b_is_3d else '2d'}{'_level' if with_level else ''}", "two_sampler_frag.glsl",
        samplers=((0, "FLOAT_2D", "u_tex_a"), (1, "FLOAT_3D" if b_is_3d else "FLOAT_2D", "u_tex_b")),
        push_constants=pcs, defines=defines, include_dirs=(GLSL_TEST_DIR,))


W2, H2 = 8, 4


@pytest.fixture(scope="module")
def two_textures():
    """Distinct random contents: tex_a 2-D, tex_b 2-D and tex_b as a 3-D texture of 2 layers."""
    rng = np.random.default_rng(7)
    a = rng.uniform(0.0, 1.0, (H2, W2, 4)).astype(np.float32)
    b = rng.uniform(2.0, 3.0, (H2, W2, 4)).astype(np.float32)       # other range: a mix-up shows
    v = rng.uniform(4.0, 5.0, (2, H2, W2, 4)).astype(np.float32)
    return {"a": (a, texture(a)), "b": (b, texture(b)), "v": (v, texture(v))}


def expected_two(a, b_green, level):
    return np.stack([a[..., 0], b_green, np.full(a.shape[:2], level / 8.0), np.ones(a.shape[:2])], axis=-1)


@pytest.mark.parametrize("b_is_3d", [False, True], ids=["2d+2d", "2d+3d"])
@pytest.mark.parametrize("with_level", [False, True], ids=["no-pc", "int-pc"])
def test_bind_samples_each_texture_in_its_slot(shaders, two_textures, b_is_3d, with_level):
    shader = shaders.load_shader(two_sampler_desc(shaders, b_is_3d, with_level))
    a, tex_a = two_textures["a"]
    b, tex_b = two_textures["v"] if b_is_3d else two_textures["b"]
    uniforms = {"u_level": 5} if with_level else {}
    got = render(W2, H2, lambda: shaders.draw_fullscreen(shader, {"u_tex_a": tex_a, "u_tex_b": tex_b}, uniforms))
    b_green = b[1, ..., 1] if b_is_3d else b[..., 1]
    # texelFetch of RGBA32F texels: exact.
    np.testing.assert_array_equal(got, expected_two(a, b_green, 5 if with_level else 0))


def naive_draw(shaders, shader, binds):
    """Bind the way the Python API reads: the calls in the order given, no workaround."""
    def draw():
        shader.bind()
        for kind, name, value in binds:
            if kind == "sampler":
                shader.uniform_sampler(name, value)
            else:
                shader.uniform_int(name, value)
        shaders.fullscreen_batch().draw(shader)
    return draw


def bug_or_correct(got, buggy, correct, what):
    """The naive binding's output is either what the 5.3 bug gives (llvmpipe today) or the correct
    picture (a driver or Blender without the bug); anything else fails. Returns whether the bug showed."""
    if np.array_equal(got, buggy):
        print(f"{what}: the Blender 5.3 sampler-binding bug is present")
        return True
    np.testing.assert_array_equal(got, correct, err_msg=f"{what}: neither the bug's known output nor the right one")
    print(f"{what}: no sampler-binding bug here")
    return False


class TestBlenderSamplerBindingBug:
    """Documents the Blender 5.3 bug that bind() works around (docs/blender-5.3-notes.md):
    `uniform_sampler` also writes its slot number into GL uniform location 0. Naive binding gives
    either the bug's known WRONG result (llvmpipe, Blender 5.3) or the right one where the bug is
    absent; any other output fails. bind() itself is held to the right result everywhere
    (test_bind_samples_each_texture_in_its_slot).
    """

    def test_ascending_same_type_samples_the_wrong_texture(self, shaders, two_textures):
        shader = shaders.load_shader(two_sampler_desc(shaders, b_is_3d=False, with_level=False))
        a, tex_a = two_textures["a"]
        b, tex_b = two_textures["b"]
        ascending = [("sampler", "u_tex_a", tex_a), ("sampler", "u_tex_b", tex_b)]
        got = render(W2, H2, naive_draw(shaders, shader, ascending))
        # bug: u_tex_a (slot 0, at location 0) was overwritten with 1, its red channel reads tex_b
        bug_or_correct(got, expected_two(b, b[..., 1], 0), expected_two(a, b[..., 1], 0), "ascending 2d+2d")

    def test_ascending_mixed_types_draws_nothing(self, shaders, two_textures):
        shader = shaders.load_shader(two_sampler_desc(shaders, b_is_3d=True, with_level=False))
        a, tex_a = two_textures["a"]
        v, tex_v = two_textures["v"]
        ascending = [("sampler", "u_tex_a", tex_a), ("sampler", "u_tex_b", tex_v)]
        got = render(W2, H2, naive_draw(shaders, shader, ascending))
        # bug: a 2-D and a 3-D sampler on one texture unit, GL refuses the draw, silently
        bug_or_correct(got, np.full((H2, W2, 4), CLEAR, np.float32), expected_two(a, v[1, ..., 1], 0),
                       "ascending 2d+3d")

    def test_int_push_constant_set_before_samplers_is_overwritten(self, shaders, two_textures):
        shader = shaders.load_shader(two_sampler_desc(shaders, b_is_3d=False, with_level=True))
        a, tex_a = two_textures["a"]
        b, tex_b = two_textures["b"]
        got = render(W2, H2, naive_draw(shaders, shader, [("int", "u_level", 5),
                                                 ("sampler", "u_tex_a", tex_a), ("sampler", "u_tex_b", tex_b)]))
        # bug: u_level sits at location 0 here, so the samplers sample right, but u_level ends up
        # holding the last sampler's slot, 1, instead of 5
        bug_or_correct(got, expected_two(a, b[..., 1], 1), expected_two(a, b[..., 1], 5), "int before samplers")


def test_bind_rejects_unknown_and_missing_names(shaders, two_textures):
    shader = shaders.load_shader(two_sampler_desc(shaders, b_is_3d=False, with_level=True))
    _a, tex_a = two_textures["a"]
    _b, tex_b = two_textures["b"]
    with pytest.raises(ValueError, match="not given: u_tex_b, u_level"):
        shaders.bind(shader, {"u_tex_a": tex_a})
    with pytest.raises(ValueError, match="not declared in the desc: u_other"):
        shaders.bind(shader, {"u_tex_a": tex_a, "u_tex_b": tex_b, "u_other": tex_b}, {"u_level": 1})
    with pytest.raises(ValueError, match="did not come from load_shader"):
        shaders.bind(object(), {})


def test_bind_sets_every_push_constant_type(shaders):
    import mathutils
    desc = shaders.fullscreen_desc(
        "push_constants", "push_constants_frag.glsl", include_dirs=(GLSL_TEST_DIR,),
        push_constants=(("FLOAT", "u_scale"), ("VEC4", "u_vecs", 2), ("MAT4", "u_matrix"),
                        ("IVEC2", "u_ivec"), ("BOOL", "u_flag")))
    shader = shaders.load_shader(desc)
    m = np.arange(16, dtype=np.float32).reshape(4, 4)       # row-major: m[row, col]
    vecs = np.array([[0, 0, 0, 0], [0, 0.75, 0, 0]], np.float32)
    for matrix, flag in ((m, True), (mathutils.Matrix(m.tolist()), False)):
        got = render(4, 2, lambda: shaders.draw_fullscreen(
            shader, uniforms={"u_scale": 0.5, "u_vecs": vecs, "u_matrix": matrix, "u_ivec": (3, 4), "u_flag": flag}))
        # GLSL u_matrix[1][2] is column 1, row 2: m[2, 1] == 9 for both numpy and mathutils input.
        np.testing.assert_array_equal(got, np.broadcast_to([1.25, 9.0, 34.0, 1.0 if flag else -2.0], (2, 4, 4)))


def test_compute_shader_with_sampler_and_image(shaders, two_textures):
    desc = shaders.ShaderDesc(
        name="fill_test", compute="fill_test_comp.glsl", include_dirs=(GLSL_TEST_DIR,), local_group_size=(4, 4),
        samplers=((0, "FLOAT_2D", "u_src"),), images=((0, "RGBA32F", "FLOAT_2D", "out_img", {"WRITE"}),),
        push_constants=(("INT", "u_bias"), ("FLOAT", "u_gain")))
    shader = shaders.load_shader(desc)
    a, tex_a = two_textures["a"]
    out = gpu.types.GPUTexture((W2, H2), format="RGBA32F")
    shaders.dispatch_compute(shader, (2, 1), samplers={"u_src": tex_a}, images={"out_img": out},
                             uniforms={"u_bias": 2, "u_gain": 0.5})
    got = np.frombuffer(out.read(), np.float32).reshape(H2, W2, 4)
    # a * 0.5 + 2.0 is exact in float32 for these inputs up to one rounding: 1 ulp of 2.5.
    np.testing.assert_allclose(got, a * np.float32(0.5) + np.float32(2.0), rtol=0, atol=3e-7)


def test_sources_are_read_once_until_a_file_changes(shaders, tmp_path, monkeypatch):
    """load_shader resolves a desc's includes once per process (a stat per file afterwards) and
    again when one of its files changes."""
    write(tmp_path, "lib_a.glsl", "#ifndef LIB_A\n#define LIB_A\nfloat a_value() { return 0.25; }\n#endif\n")
    write(tmp_path, "probe_frag.glsl", '#include "lib_a.glsl"\nvoid main() { out_color = vec4(a_value()); }\n')
    desc = shaders.fullscreen_desc("source_cache_probe", "probe_frag.glsl", include_dirs=(str(tmp_path),))
    reads = []
    real = shaders.resolve_includes
    monkeypatch.setattr(shaders, "resolve_includes", lambda *a, **k: reads.append(a[0]) or real(*a, **k))
    first = shaders.load_shader(desc)
    for _ in range(5):
        assert shaders.load_shader(desc) is first
    assert sorted(reads) == ["fullscreen_vert.glsl", "probe_frag.glsl"]       # one read per stage
    import time
    time.sleep(0.01)
    write(tmp_path, "lib_a.glsl", "#ifndef LIB_A\n#define LIB_A\nfloat a_value() { return 0.5; }\n#endif\n")
    second = shaders.load_shader(desc)
    assert second is not first and len(reads) == 4
