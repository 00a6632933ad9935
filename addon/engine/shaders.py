"""GLSL shader loader: include resolution, create-info tables, compile-error mapping, safe binding.

Blender's `gpu` module has no `#include` (and silently ignores `#pragma BLENDER_REQUIRE`), so
`resolve_includes` pastes shaders_glsl/ libraries together in Python and keeps, for every output
line, the file and line it came from. Resources are declared apart from code, EEVEE-style: a
`ShaderDesc` is a frozen table of push constants, samplers, images, buffers, stage interface and
outputs, and `build_create_info` turns it into a `gpu.types.GPUShaderCreateInfo` through one table
of (field, create-info method). `load_shader` compiles and caches; when the driver rejects a
shader, the gpu module only raises "Shader Compile Error, see console", so Blender's log with the
driver's text is captured from the process's fds 1 and 2 and its line numbers are mapped back to
the original .glsl file and line (`ShaderCompileError`). Blender 5.3's `uniform_sampler` also
writes the sampler's slot into GL uniform location 0 (docs/blender-5.3-notes.md), so everything
that draws goes through `bind`, which binds samplers from the highest slot down and sets every
push constant afterwards.

This module imports without `gpu` (it is imported lazily inside the functions that need it), so
it loads in background mode before `gpu.init()` and the include resolver is plain Python.
"""
from __future__ import annotations

import contextlib
import dataclasses
import hashlib
import os
import re
import sys
import tempfile

GLSL_DIR = os.path.normpath(os.path.join(os.path.dirname(os.path.abspath(__file__)), os.pardir, os.pardir,
                                         "shaders_glsl"))

__all__ = (
    "GLSL_DIR", "ShaderSourceError", "ShaderCompileError", "CompileDiagnostic", "ResolvedSource",
    "ShaderDesc", "resolve_includes", "include_guard", "resolve_stages", "build_create_info",
    "load_shader", "parse_compile_log", "clear_cache", "bind", "FULLSCREEN_VERTEX_IN", "FULLSCREEN_INTERFACE",
    "dispatch_compute", "fullscreen_desc", "fullscreen_batch", "draw_fullscreen", "capture_output", "capture_fd2",
)


# --------------------------------------------------------------------------------------------
# Errors
# --------------------------------------------------------------------------------------------

class ShaderSourceError(Exception):
    """A problem located in a GLSL source file; str() is "file:line: message"."""

    def __init__(self, file, line, message):
        self.file = file
        self.line = line
        self.message = message
        super().__init__(f"{file}:{line}: {message}")


@dataclasses.dataclass(frozen=True)
class CompileDiagnostic:
    """One driver message, mapped back to the original .glsl file and line when possible."""
    stage: str              # 'vertex', 'fragment', 'compute' or '?'
    file: str               # original .glsl path, or the name Blender printed when unmapped
    line: int
    column: int | None
    message: str            # the driver's text, e.g. "Error: `foo' undeclared"
    source_line: str = ""   # the offending code line as Blender echoed it
    mapped: bool = True

    def __str__(self):
        col = f":{self.column}" if self.column is not None else ""
        return f"{self.file}:{self.line}{col}: {self.message} [{self.stage} stage]"


class ShaderCompileError(ShaderSourceError):
    """The driver rejected a shader. `file`/`line`/`column` are those of the first diagnostic;
    str() is "file:line:col: message", then one line per further diagnostic, then the log.

    `diagnostics` holds every parsed message, `log` the raw text captured from fd 1 and fd 2
    while the shader compiled (Blender's log, with the driver's messages, goes to fd 1).
    """

    def __init__(self, shader_name, diagnostics, log):
        self.shader_name = shader_name
        self.diagnostics = tuple(diagnostics)
        self.log = log
        if self.diagnostics:
            first = self.diagnostics[0]
            file, line, col = first.file, first.line, first.column
            head = f"{first.message} [{first.stage} stage of shader '{shader_name}']"
            rest = [str(d) for d in self.diagnostics[1:]]
        else:
            file, line, col = f"<shader '{shader_name}'>", 0, None
            head = "compile failed and no driver message could be parsed"
            rest = []
        message = "\n".join([head, *rest, "--- driver output ---", log.rstrip() or "(nothing captured)"])
        super().__init__(file, line, message)
        self.column = col
        if col is not None:   # "file:line:col: message", the compiler convention
            self.args = (f"{file}:{line}:{col}: {message}",)


# --------------------------------------------------------------------------------------------
# Include resolution (pure Python)
# --------------------------------------------------------------------------------------------

@dataclasses.dataclass(frozen=True)
class ResolvedSource:
    """One GLSL stage with its includes pasted in.

    `line_map[i]` is the (file_path, line_number) that output line i + 1 came from; `files` lists
    every file read, in inclusion order.
    """
    source: str
    line_map: tuple
    files: tuple

    @property
    def lines(self):
        return self.source.split("\n")[:len(self.line_map)]

    def origin(self, line):
        """(file, line) of 1-based output `line`, or None when out of range."""
        if 1 <= line <= len(self.line_map):
            return self.line_map[line - 1]
        return None


_INCLUDE_RE = re.compile(r'^\s*#\s*include\s*(?P<arg>"[^"]*"|<[^>]*>|\S*)\s*(?://.*|/\*.*\*/\s*)?$')
_REQUIRE_RE = re.compile(r'^\s*#\s*pragma\s+BLENDER_REQUIRE\s*\(\s*(?P<arg>[^)\s]+)\s*\)\s*(?://.*)?$')
_VERSION_RE = re.compile(r'^\s*#\s*version\b')
_IFNDEF_RE = re.compile(r'^\s*#\s*ifndef\s+(\w+)\s*(?://.*)?$')
_DEFINE_RE = re.compile(r'^\s*#\s*define\s+(\w+)\s*(?://.*)?$')
_ENDIF_RE = re.compile(r'^\s*#\s*endif\b')


def _code_lines(lines):
    """Indices of lines that hold something besides blanks and comments."""
    out = []
    in_block = False
    for i, text in enumerate(lines):
        s = text
        code = ""
        while s:
            if in_block:
                end = s.find("*/")
                if end < 0:
                    s = ""
                    break
                s = s[end + 2:]
                in_block = False
            else:
                start_block = s.find("/*")
                start_line = s.find("//")
                if start_line >= 0 and (start_block < 0 or start_line < start_block):
                    code += s[:start_line]
                    s = ""
                elif start_block >= 0:
                    code += s[:start_block]
                    s = s[start_block + 2:]
                    in_block = True
                else:
                    code += s
                    s = ""
        if code.strip():
            out.append(i)
    return out


def include_guard(lines):
    """The macro of a classic `#ifndef X / #define X ... #endif` guard around the whole file, or None."""
    code = _code_lines(lines)
    if len(code) < 3:
        return None
    m1 = _IFNDEF_RE.match(lines[code[0]])
    m2 = _DEFINE_RE.match(lines[code[1]])
    if m1 and m2 and m1.group(1) == m2.group(1) and _ENDIF_RE.match(lines[code[-1]]):
        return m1.group(1)
    return None


# Files a desc's include_dirs replace even when one sits next to the including file: the generated
# material body (node_compiler writes it per material; shaders_glsl/ holds the template's stand-in).
OVERRIDABLE_INCLUDES = frozenset({"material_nodes_lib.glsl"})


def _find_file(name, including_dir, search_dirs):
    if os.path.isabs(name):
        candidates = [name]
    else:
        candidates = ([os.path.join(including_dir, name)] if including_dir else [])
        candidates += [os.path.join(d, name) for d in search_dirs]
        if name in OVERRIDABLE_INCLUDES and including_dir:
            candidates = candidates[1:] + candidates[:1]
    for cand in candidates:
        if os.path.isfile(cand):
            return os.path.realpath(cand), candidates
    return None, candidates


class _Resolver:
    def __init__(self, search_dirs):
        self.search_dirs = tuple(search_dirs)
        self.out = []
        self.line_map = []
        self.files = []
        self.done = set()      # real paths already pasted in
        self.guards = {}       # guard macro -> file that defined it
        self.stack = []        # real paths being pasted, outermost first

    def emit(self, text, file, line):
        self.out.append(text)
        self.line_map.append((file, line))

    def paste(self, path, site):
        """Paste file `path`; `site` is (file, line) of the directive, or None for the entry file."""
        if path in self.stack:
            chain = self.stack[self.stack.index(path):] + [path]
            names = " -> ".join(os.path.basename(p) for p in chain)
            raise ShaderSourceError(site[0], site[1], f"include cycle: {names}")
        try:
            with open(path, encoding="utf-8") as fh:
                lines = fh.read().split("\n")
        except (OSError, UnicodeDecodeError) as exc:
            file, line = site if site else (path, 0)
            raise ShaderSourceError(file, line, f"cannot read {path}: {exc}") from None
        if lines and lines[-1] == "":
            lines.pop()
        guard = include_guard(lines)
        if guard is not None and guard in self.guards:
            # A different file carrying a guard that is already defined: the GLSL preprocessor
            # would drop its body anyway, so do not paste it (and do not count it twice).
            self.done.add(path)
            return False
        if guard is not None:
            self.guards[guard] = path
        self.stack.append(path)
        self.files.append(path)
        here = os.path.dirname(path)
        for number, text in enumerate(lines, start=1):
            if _VERSION_RE.match(text):
                raise ShaderSourceError(path, number, "no #version in Firmament sources: Blender writes its own")
            m = _INCLUDE_RE.match(text) or _REQUIRE_RE.match(text)
            if not m:
                self.emit(text, path, number)
                continue
            arg = m.group("arg")
            if _INCLUDE_RE.match(text):
                if not (len(arg) >= 2 and arg[0] == '"' and arg[-1] == '"'):
                    raise ShaderSourceError(path, number, '#include wants a quoted file name, "file.glsl"; '
                                            f'got {arg or "nothing"}')
                arg = arg[1:-1]
            if not arg:
                raise ShaderSourceError(path, number, "#include of an empty file name")
            found, tried = _find_file(arg, here, self.search_dirs)
            if found is None:
                raise ShaderSourceError(path, number,
                                        f'cannot find included file "{arg}" (looked in: {", ".join(tried)})')
            if found in self.stack:
                self.paste(found, (path, number))    # raises the cycle error
            if found in self.done:
                self.emit(f"// {text.strip()}  (already included)", path, number)
                continue
            self.emit(f"// {text.strip()}", path, number)
            if not self.paste(found, (path, number)):
                self.out[-1] += "  (skipped: include guard already defined)"
        self.stack.pop()
        self.done.add(path)
        return True


def resolve_includes(name, search_dirs=(GLSL_DIR,)):
    """Resolve `#include "file.glsl"` (and `#pragma BLENDER_REQUIRE(file.glsl)`) starting at `name`.

    `name` is a path or a file name looked up in `search_dirs`; an included name is looked up next
    to the including file first, then in `search_dirs` (for OVERRIDABLE_INCLUDES the other way round). Each file is pasted at most once (also a
    different file whose `#ifndef/#define/#endif` guard is already defined); a cycle is an error
    that names the chain. The directive lines stay in the output as comments, so `line_map` maps
    every output line to exactly one original line. Errors are `ShaderSourceError`.
    """
    found, tried = _find_file(name, None, search_dirs)
    if found is None:
        raise ShaderSourceError(name, 0, f"cannot find shader source (looked in: {', '.join(tried)})")
    resolver = _Resolver(search_dirs)
    resolver.paste(found, None)
    return ResolvedSource(source="\n".join(resolver.out) + "\n", line_map=tuple(resolver.line_map),
                          files=tuple(resolver.files))


# --------------------------------------------------------------------------------------------
# Resource tables
# --------------------------------------------------------------------------------------------

def _freeze(value):
    if isinstance(value, (list, tuple)):
        return tuple(_freeze(v) for v in value)
    if isinstance(value, (set, frozenset)):
        return tuple(sorted(value))
    return value


# Push constant types the 5.3 Python API cannot set: uniform_int() on a uint uniform writes nothing.
_UNSETTABLE_TYPES = {"UINT", "UVEC2", "UVEC3", "UVEC4"}


@dataclasses.dataclass(frozen=True)
class ShaderDesc:
    """A shader's resources, declared apart from its code (EEVEE's create-info style).

    Sources (`vertex`, `fragment`, `compute`, `typedef_source`) are .glsl file names looked up in
    `include_dirs` then GLSL_DIR. Each table row mirrors the GPUShaderCreateInfo call:
      push_constants ((type, name) | (type, name, array_size), ...)
      samplers       ((slot, type, name), ...)                     e.g. (0, 'FLOAT_2D', 'u_tex')
      images         ((slot, format, type, name) | (..., qualifiers), ...)
      uniform_bufs   ((slot, type_name, name), ...)
      storage_bufs   ((slot, type_name, name) | (..., qualifiers), ...)
      vertex_in      ((slot, type, name), ...)
      interface      ((type, name) | (qualifier, type, name), ...) qualifier smooth/flat/no_perspective
      fragment_out   ((slot, type, name) | (..., blend), ...)
      defines        ((name, value) | (name,), ...)
    Lists and sets are frozen into tuples, so a desc is hashable and can key the shader cache.
    """
    name: str
    vertex: str | None = None
    fragment: str | None = None
    compute: str | None = None
    push_constants: tuple = ()
    samplers: tuple = ()
    images: tuple = ()
    uniform_bufs: tuple = ()
    storage_bufs: tuple = ()
    vertex_in: tuple = ()
    interface: tuple = ()
    fragment_out: tuple = ()
    defines: tuple = ()
    typedef_source: str | None = None
    local_group_size: tuple | None = None
    include_dirs: tuple = ()

    def __post_init__(self):
        for f in dataclasses.fields(self):
            object.__setattr__(self, f.name, _freeze(getattr(self, f.name)))
        if self.compute is not None:
            if self.vertex is not None or self.fragment is not None:
                raise ValueError(f"{self.name}: a compute shader has no vertex or fragment stage")
            if not self.local_group_size:
                raise ValueError(f"{self.name}: a compute shader needs local_group_size")
        elif self.vertex is None or self.fragment is None:
            raise ValueError(f"{self.name}: needs vertex and fragment sources, or a compute source")
        for row in self.push_constants:
            if len(row) not in (2, 3):
                raise ValueError(f"{self.name}: push constant rows are (type, name[, size]), got {row!r}")
            if row[0] in _UNSETTABLE_TYPES:
                raise ValueError(f"{self.name}: push constant {row[1]} is {row[0]}; Blender 5.3's Python API "
                                 "cannot set unsigned uniforms (uniform_int writes nothing): use INT")
        slots = [row[0] for row in self.samplers]
        if len(set(slots)) != len(slots):
            raise ValueError(f"{self.name}: two samplers share a slot: {self.samplers!r}")

    @property
    def search_dirs(self):
        return tuple(self.include_dirs) + (GLSL_DIR,)

    def sampler_slots(self):
        return {name: slot for slot, _type, name in self.samplers}


def _row(n_args, kw_names=()):
    """A converter from a table row to (args, kwargs): the first n_args are positional, the rest
    (optional) become the keyword arguments kw_names, sets where the API wants sets."""
    def convert(row):
        args = tuple(row[:n_args])
        kwargs = {}
        for key, value in zip(kw_names, row[n_args:]):
            kwargs[key] = set(value) if key == "qualifiers" else value
        return args, kwargs
    return convert


def _define_row(row):
    return (row[0], str(row[1]) if len(row) > 1 else ""), {}


def _push_constant_row(row):
    return (row[0], row[1], row[2] if len(row) > 2 else 0), {}


# (ShaderDesc field, GPUShaderCreateInfo method, row converter). Order is the call order.
_CREATE_INFO_TABLE = (
    ("defines", "define", _define_row),
    ("vertex_in", "vertex_in", _row(3)),
    ("push_constants", "push_constant", _push_constant_row),
    ("samplers", "sampler", _row(3)),
    ("images", "image", _row(4, ("qualifiers",))),
    ("uniform_bufs", "uniform_buf", _row(3)),
    ("storage_bufs", "storage_buf", _row(3, ("qualifiers",))),
    ("fragment_out", "fragment_out", _row(3, ("blend",))),
)

# (stage key, ShaderDesc field, GPUShaderCreateInfo source method)
_SOURCE_TABLE = (
    ("typedef", "typedef_source", "typedef_source"),
    ("vertex", "vertex", "vertex_source"),
    ("fragment", "fragment", "fragment_source"),
    ("compute", "compute", "compute_source"),
)

_INTERFACE_QUALIFIERS = ("smooth", "flat", "no_perspective")


def resolve_stages(desc):
    """{stage key: ResolvedSource} for every source the desc names."""
    return {stage: resolve_includes(getattr(desc, field), desc.search_dirs)
            for stage, field, _method in _SOURCE_TABLE if getattr(desc, field) is not None}


def _build(desc, resolved):
    import gpu
    info = gpu.types.GPUShaderCreateInfo()
    for field, method, convert in _CREATE_INFO_TABLE:
        for row in getattr(desc, field):
            args, kwargs = convert(row)
            getattr(info, method)(*args, **kwargs)
    if desc.interface:
        iface = gpu.types.GPUStageInterfaceInfo(re.sub(r"\W", "_", desc.name) + "_iface")
        for row in desc.interface:
            qualifier, typ, name = row if len(row) == 3 else ("smooth",) + tuple(row)
            if qualifier not in _INTERFACE_QUALIFIERS:
                raise ValueError(f"{desc.name}: interface qualifier {qualifier!r} not in {_INTERFACE_QUALIFIERS}")
            getattr(iface, qualifier)(typ, name)
        info.vertex_out(iface)   # the create-info keeps a reference to the interface
    if desc.local_group_size:
        info.local_group_size(*desc.local_group_size)
    for stage, _field, method in _SOURCE_TABLE:
        if stage in resolved:
            getattr(info, method)(resolved[stage].source)
    return info


def build_create_info(desc):
    """A gpu.types.GPUShaderCreateInfo for `desc` (sources resolved, resources from its tables)."""
    return _build(desc, resolve_stages(desc))


# --------------------------------------------------------------------------------------------
# Compiling, with the driver's messages captured from fds 1 and 2
# --------------------------------------------------------------------------------------------

class _Captured:
    def __init__(self):
        self.texts = {}

    @property
    def text(self):
        return "".join(self.texts.values())


def _flush_all():
    for stream in (sys.stdout, sys.stderr):
        try:
            stream.flush()
        except Exception:
            pass
    try:    # C stdio: Blender's log goes through printf/fputs; stdout is fully buffered on a file
        import ctypes
        ctypes.CDLL(None).fflush(None)
    except Exception:   # not available on every platform
        pass


@contextlib.contextmanager
def capture_output(fds=(1, 2)):
    """Redirect file descriptors `fds` to temporary files for the block.

    Yields a holder whose `.texts` maps each fd to what was written to it (`.text` joins them).
    Afterwards each text is written back to its original fd, so nothing is lost (pytest's capture,
    a terminal or Blender's console still see it). Blender 5.3 as a Python module writes its
    shader log (CLG) to fd 1 and the driver/EGL chatter to fd 2, hence both by default.
    """
    holder = _Captured()
    _flush_all()
    saved = {}
    tmps = {}
    try:
        for fd in fds:
            saved[fd] = os.dup(fd)
            tmps[fd] = tempfile.TemporaryFile()
            os.dup2(tmps[fd].fileno(), fd)
        yield holder
    finally:
        _flush_all()
        for fd in fds:
            if fd not in saved:
                continue
            os.dup2(saved[fd], fd)
            os.close(saved[fd])
            if fd in tmps:
                tmps[fd].seek(0)
                data = tmps[fd].read()
                tmps[fd].close()
                holder.texts[fd] = data.decode("utf-8", "replace")
                view = memoryview(data)
                while view:
                    view = view[os.write(fd, view):]


def capture_fd2():
    """capture_output() for fd 2 only."""
    return capture_output((2,))


# Blender 5.3 reformats the driver log (Mesa: "0:12(5): error: ...") as blocks like
#   00:00.593  gpu.shader       | ERROR pyGPU_Shader FragShader:
#                               |   396 |   out_color = vec4(uv) + undefined_thing;
#                               |       |                          ^
#                               |       | python_shader.glsl:4:36: Error: `undefined_thing' undeclared
# where the line of "python_shader.glsl:L:C" counts from the first line of the stage source we
# passed (Blender's own header and resource declarations come before it, the "396"). Errors in
# typedef_source are attributed to Blender's "gpu_shader_python_base.glsl" instead, so the echoed
# code line is also used to find the line in our sources.
_STAGE_RE = re.compile(r"\b(VertShader|FragShader|ComputeShader|GeomShader)\s*:\s*$")
_STAGE_NAMES = {"VertShader": "vertex", "FragShader": "fragment", "ComputeShader": "compute",
                "GeomShader": "geometry"}
_CONT_RE = re.compile(r"^\s*\|\s*(?P<num>\d*)\s*\|\s?(?P<text>.*)$")
_ITEM_RE = re.compile(r"^(?P<file>[^\s:|]+):(?P<line>\d+)(?::(?P<col>\d+))?:\s*(?P<msg>\S.*)$")
_MESA_RE = re.compile(r"\b\d+:(?P<line>\d+)\((?P<col>\d+)\):\s*(?P<msg>(?:error|warning)\b.*)$")
_BLENDER_USER_FILE = "python_shader.glsl"


def _norm(text):
    """Code text compared without comments and whitespace (Blender may rewrite both)."""
    text = re.sub(r"/\*.*?\*/", " ", text).split("//", 1)[0]
    return " ".join(text.split())


def _find_echo(echo, candidates):
    """The unique (stage, line) in `candidates` whose text equals the echoed code, else None."""
    key = _norm(echo)
    if not key:
        return None
    hits = [(stage, i + 1) for stage, res in candidates for i, t in enumerate(res.lines) if _norm(t) == key]
    return hits[0] if len(hits) == 1 else None


def parse_compile_log(log, resolved):
    """CompileDiagnostics from Blender's fd-2 text for shader sources `resolved` ({stage: ResolvedSource})."""
    diags = []
    seen = set()
    stage = "?"
    echo = ""
    for raw in log.splitlines():
        m = _STAGE_RE.search(raw)
        if m and not _CONT_RE.match(raw):
            stage = _STAGE_NAMES[m.group(1)]
            echo = ""
            continue
        m = _CONT_RE.match(raw)
        if m:
            text = m.group("text")
            item = _ITEM_RE.match(text.strip())
            if not item:
                if m.group("num") or (text.strip() and set(text.strip()) - {"^", "~", " "}):
                    echo = text
                continue
            file, line = item.group("file"), int(item.group("line"))
            col = int(item.group("col")) if item.group("col") else None
            msg = item.group("msg").strip()
        else:
            mm = _MESA_RE.search(raw)
            if not mm:
                continue
            # Raw driver text Blender did not reformat: its line counts from Blender's generated
            # header, which we cannot see, so it stays unmapped.
            file, line, col, msg = "<generated source>", int(mm.group("line")), int(mm.group("col")), mm.group("msg")
        diag = _map_item(stage, file, line, col, msg, echo, resolved)
        key = (diag.file, diag.line, diag.column, diag.message)
        if key not in seen:
            seen.add(key)
            diags.append(diag)
    return diags


def _map_item(stage, file, line, col, msg, echo, resolved):
    own = resolved.get(stage)
    typedef = resolved.get("typedef")
    others = [(s, r) for s, r in (("typedef", typedef), (stage, own)) if r is not None]
    where = None
    if file == _BLENDER_USER_FILE and own is not None and own.origin(line) is not None:
        where = (stage, line)
        if echo and _norm(echo) != _norm(own.lines[line - 1]):
            where = _find_echo(echo, others) or where
    elif echo:
        where = _find_echo(echo, others)
    if where is None:
        return CompileDiagnostic(stage, file, line, col, msg, echo.strip(), mapped=False)
    src_file, src_line = resolved[where[0]].origin(where[1])
    return CompileDiagnostic(stage, src_file, src_line, col, msg, echo.strip(), mapped=True)


_shader_cache = {}     # (desc, source digest) -> GPUShader
_shader_descs = {}     # id(GPUShader) -> ShaderDesc, for bind()


def _digest(resolved):
    h = hashlib.sha256()
    for stage in sorted(resolved):
        h.update(stage.encode())
        h.update(b"\0")
        h.update(resolved[stage].source.encode())
        h.update(b"\0")
    return h.hexdigest()


_source_cache = {}    # desc -> (stamp of every file read, resolved stages, digest)


def _stamp(files):
    out = []
    for path in files:
        try:
            st = os.stat(path)
            out.append((path, st.st_mtime_ns, st.st_size))
        except OSError:
            out.append((path, None, None))
    return tuple(out)


def _resolved_and_digest(desc):
    """The desc's resolved stages and their digest, re-read only when one of the files they came
    from changed (a stat per file instead of reading and pasting every include per draw)."""
    hit = _source_cache.get(desc)
    if hit is not None and _stamp(path for path, _mtime, _size in hit[0]) == hit[0]:
        return hit[1], hit[2]
    resolved = resolve_stages(desc)
    files = sorted({f for r in resolved.values() for f in r.files})
    digest = _digest(resolved)
    _source_cache[desc] = (_stamp(files), resolved, digest)
    return resolved, digest


def load_shader(desc):
    """Compile `desc` (cached by the desc and a hash of its resolved sources) into a GPUShader.

    The sources are resolved once per process and re-read when a file they came from changes.
    Raises ShaderSourceError for include problems and ShaderCompileError, naming the original
    .glsl file and line, when the driver rejects the code.
    """
    import gpu
    resolved, digest = _resolved_and_digest(desc)
    key = (desc, digest)
    shader = _shader_cache.get(key)
    if shader is not None:
        return shader
    info = _build(desc, resolved)
    failure = None
    with capture_output() as captured:
        try:
            shader = gpu.shader.create_from_info(info)
        except Exception as exc:   # the gpu module raises a bare Exception
            failure = exc
    if failure is not None:
        raise ShaderCompileError(desc.name, parse_compile_log(captured.text, resolved), captured.text) from failure
    _shader_cache[key] = shader
    _shader_descs[id(shader)] = desc
    return shader


def clear_cache():
    """Forget every compiled shader and the fullscreen batch (e.g. after the GPU context changed)."""
    _shader_cache.clear()
    _source_cache.clear()
    _shader_descs.clear()
    _dropped.clear()
    _fullscreen.clear()


# --------------------------------------------------------------------------------------------
# Binding (works around the 5.3 sampler bug) and drawing
# --------------------------------------------------------------------------------------------

_FLOAT_TYPES = {"FLOAT": 1, "VEC2": 2, "VEC3": 3, "VEC4": 4, "MAT3": 9, "MAT4": 16}
_INT_TYPES = {"INT": 1, "IVEC2": 2, "IVEC3": 3, "IVEC4": 4}


def _flat(value, matrix=False):
    """A vector or matrix value as the gpu module takes it."""
    if hasattr(value, "ravel"):      # numpy
        # A 2-D numpy matrix is row-major (m[row, col]); GLSL wants columns first.
        return value.ravel(order="F" if matrix and value.ndim == 2 else "C").tolist()
    return value      # mathutils vectors/matrices and flat sequences go through unchanged


_dropped = {}    # id(shader) -> names of declared push constants the GLSL compiler removed


def _set_push_constant(shader, desc, row, value):
    """Set one push constant. The GLSL compiler drops a uniform the code never reads (a shared
    resource table can declare more than a variant uses): the first bind learns that and later
    binds skip the name, so a draw loop pays no exception per call."""
    dropped = _dropped.setdefault(id(shader), set())
    if row[1] in dropped:
        return
    try:
        _set_push_constant_checked(shader, desc, row, value)
    except ValueError as exc:
        if "not found" not in str(exc):
            raise
        dropped.add(row[1])


def _set_push_constant_checked(shader, desc, row, value):
    typ, name = row[0], row[1]
    size = row[2] if len(row) > 2 else 0
    if size:
        # An array: uniform_float/uniform_int take at most one vec4 or matrix, so go through
        # uniform_vector_* with the array's location.
        import gpu
        kinds = {**{t: ("FLOAT", n, float, shader.uniform_vector_float) for t, n in _FLOAT_TYPES.items()
                    if not t.startswith("MAT")},
                 **{t: ("INT", n, int, shader.uniform_vector_int) for t, n in _INT_TYPES.items()}}
        if typ not in kinds:
            raise ValueError(f"{desc.name}: cannot set array push constant {name} of type {typ}")
        buf_type, comps, cast, setter = kinds[typ]
        flat = [cast(v) for v in (value.ravel().tolist() if hasattr(value, "ravel") else _flatten(value))]
        if len(flat) != comps * size:
            raise ValueError(f"{desc.name}: {name} wants {comps * size} values, got {len(flat)}")
        setter(shader.uniform_from_name(name), gpu.types.Buffer(buf_type, len(flat), flat), comps, size)
    elif typ in _FLOAT_TYPES:
        shader.uniform_float(name, float(value) if typ == "FLOAT" else _flat(value, typ.startswith("MAT")))
    elif typ in _INT_TYPES:
        shader.uniform_int(name, int(value) if typ == "INT" else [int(x) for x in _flat(value)])
    elif typ == "BOOL":
        shader.uniform_bool(name, bool(value))
    else:
        raise ValueError(f"{desc.name}: cannot set push constant {name} of type {typ}")


def _flatten(value):
    out = []
    for v in value:
        if hasattr(v, "__len__"):
            out.extend(_flatten(v))
        else:
            out.append(v)
    return out


def _buffer_name(row):
    return row[2].split("[")[0]


def bind(shader, samplers=None, uniforms=None, desc=None, images=None, buffers=None):
    """Bind `shader` with its textures, images and push constants, in the order Blender 5.3 needs.

    Blender 5.3's `uniform_sampler` also writes the sampler's slot number into GL uniform location
    0: with samplers bound in ascending slot order, the sampler at location 0 ends up reading the
    last slot (mixed sampler types then draw nothing), and a push constant at location 0 set
    before the samplers is overwritten. So: `shader.bind()`, samplers from the highest slot down to
    slot 0 (the last write to location 0 is then slot 0's own, correct value), images (`image()`
    does not show the bug; bound high to low too), then every push constant. Every declared
    resource must be given (an unset push constant would keep whatever the bug wrote); an unknown
    name is an error. `buffers` maps the desc's uniform blocks (GPUUniformBuf) and storage blocks
    (GPUStorageBuf, named without their "[]") to buffers; they are bound after the samplers.
    `desc` is needed only for a shader that did not come from load_shader.
    """
    desc = desc or _shader_descs.get(id(shader))
    if desc is None:
        raise ValueError("bind() needs the ShaderDesc of a shader that did not come from load_shader()")
    samplers = dict(samplers or {})
    uniforms = dict(uniforms or {})
    images = dict(images or {})
    buffers = dict(buffers or {})
    slots = desc.sampler_slots()
    image_slots = {row[3]: row[0] for row in desc.images}
    declared_pc = {row[1]: row for row in desc.push_constants}
    ubos = {_buffer_name(row) for row in desc.uniform_bufs}
    ssbos = {_buffer_name(row) for row in desc.storage_bufs}
    declared_buffers = dict.fromkeys(ubos | ssbos)
    given = ((samplers, slots), (images, image_slots), (uniforms, declared_pc), (buffers, declared_buffers))
    unknown = [n for values, declared in given for n in sorted(set(values) - set(declared))]
    if unknown:
        raise ValueError(f"{desc.name}: not declared in the desc: {', '.join(unknown)}")
    missing = [n for values, declared in given for n in sorted(set(declared) - set(values))]
    if missing:
        raise ValueError(f"{desc.name}: not given: {', '.join(missing)}")
    shader.bind()
    for name in sorted(buffers):
        (shader.uniform_block if name in ubos else shader.storage_block)(name, buffers[name])
    for name in sorted(samplers, key=slots.__getitem__, reverse=True):
        shader.uniform_sampler(name, samplers[name])
    for name in sorted(images, key=image_slots.__getitem__, reverse=True):
        shader.image(name, images[name])
    for row in desc.push_constants:
        _set_push_constant(shader, desc, row, uniforms[row[1]])


def dispatch_compute(shader, groups, samplers=None, uniforms=None, images=None):
    """bind() then dispatch `groups` = (x, y, z) work groups of a compute shader."""
    import gpu
    bind(shader, samplers, uniforms, images=images)
    x, y, z = (tuple(groups) + (1, 1))[:3]
    gpu.compute.dispatch(shader, x, y, z)


FULLSCREEN_VERTEX_IN = ((0, "VEC2", "pos"),)
FULLSCREEN_INTERFACE = (("VEC2", "uv"),)
_fullscreen = {}


def fullscreen_desc(name, fragment, **resources):
    """A ShaderDesc for a fullscreen pass: fullscreen_vert.glsl (emits `uv`) and `fragment`.

    `fragment_out` defaults to one VEC4 `out_color` in slot 0; other keywords go to ShaderDesc.
    """
    resources.setdefault("fragment_out", ((0, "VEC4", "out_color"),))
    return ShaderDesc(name=name, vertex="fullscreen_vert.glsl", fragment=fragment,
                      vertex_in=FULLSCREEN_VERTEX_IN, interface=FULLSCREEN_INTERFACE, **resources)


def fullscreen_batch(shader=None):
    """The one cached fullscreen-triangle batch (attribute `pos`, clip space (-1,-1), (3,-1), (-1,3)).

    One long-lived batch for every pass, as docs/blender-5.3-notes.md advises; `shader` is
    accepted for symmetry with gpu_extras and not needed.
    """
    batch = _fullscreen.get("batch")
    if batch is None:
        import gpu
        fmt = gpu.types.GPUVertFormat()
        fmt.attr_add(id="pos", comp_type="F32", len=2, fetch_mode="FLOAT")
        vbo = gpu.types.GPUVertBuf(fmt, 3)
        vbo.attr_fill("pos", ((-1.0, -1.0), (3.0, -1.0), (-1.0, 3.0)))
        batch = gpu.types.GPUBatch(type="TRIS", buf=vbo)
        _fullscreen.update(batch=batch, vbo=vbo)
    return batch


def draw_fullscreen(shader, samplers=None, uniforms=None, buffers=None):
    """bind() then draw the fullscreen triangle into the bound framebuffer."""
    batch = fullscreen_batch(shader)
    bind(shader, samplers, uniforms, buffers=buffers)
    batch.draw(shader)
