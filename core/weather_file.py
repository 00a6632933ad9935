"""Weather files: one spreadsheet-friendly UTF-8 table per weather, rows = parameters, columns = hours.

This is the talk's "weather file" ("Rendering Techniques of Final Fantasy XV", SIGGRAPH
2016, Weather System): a TIME_OF_DAY header row of hours and one row per parameter
(VOLLIGHT_FARFOG_THICKNESS, RAIN_EMIT_RADIUS, ...) whose filled cells are keys; empty
cells are not keys, so the curve interpolates across them. Firmament adds a magic and
version row, NAME and DESCRIPTION rows and an INTERPOLATION column:

    FIRMAMENT_WEATHER  1
    NAME               Partly cloudy
    DESCRIPTION        Scattered cumulus ...
    TIME_OF_DAY        INTERPOLATION  0    6    12   18
    SKY_HAZINESS       LINEAR         0.7            0.8
    CLOUD_COVERAGE     SMOOTH         0.3  0.4  0.6

Cells are tab separated (.tsv, the canonical form) or comma separated (.csv; the
delimiter is detected from the first row), quoted the way spreadsheets and Python's csv
module quote: a quoted cell may hold the delimiter, but NAME and DESCRIPTION are plain text
without tabs, and a cell holds at most 131072 characters (the csv module's limit). Lines
starting with # are comments, blank lines and trailing empty cells are ignored, and an
empty INTERPOLATION cell means LINEAR. dump_weather writes the
canonical form (numbers as the shortest repr that round-trips, without a trailing
".0"), so parse_weather(dump_weather(w)) == w. Every problem in a file is reported as a
WeatherFileError naming the file, the 1-based line and the row.
"""
import codecs
import csv
import difflib
import io
import math
import os
import re
import stat
import tempfile

from .weather import INTERPOLATIONS, Curve, Weather
from .weather_params import PARAM_BY_KEY

FORMAT_MAGIC = 'FIRMAMENT_WEATHER'
FORMAT_VERSION = 1

_HEADER_ROWS = (FORMAT_MAGIC, 'NAME', 'DESCRIPTION', 'TIME_OF_DAY')
_COMMENT = ("# Firmament weather file. Rows are parameters and columns are hours of the day "
            "(0 to 24 and round again). Empty cells are not keys: they are interpolated "
            "as the row's INTERPOLATION says (STEP or LINEAR or SMOOTH; empty means LINEAR).\n")
_NUMBER = re.compile(r'[+-]?(?:\d+\.?\d*|\.\d+)(?:[eE][+-]?\d+)?', re.ASCII)
_NON_FINITE = re.compile(r'[+-]?(?:nan|inf|infinity)', re.IGNORECASE)
_DECIMAL_COMMA = re.compile(r'[+-]?\d*,\d+', re.ASCII)
# Control characters other than tab and line ends (and, in text, C1 controls and lone surrogates).
_BAD_BYTE = re.compile(b'[\x00-\x08\x0b\x0c\x0e-\x1f\x7f]')
_BAD_CHAR = re.compile('[\x00-\x08\x0b\x0c\x0e-\x1f\x7f-\x9f\ud800-\udfff]')


class WeatherFileError(ValueError):
    """A weather file could not be read; str() is "path:line: parameter: reason"."""

    def __init__(self, path, line, parameter, reason):
        super().__init__(path, line, parameter, reason)
        self.path = path
        self.line = line
        self.parameter = parameter
        self.reason = reason

    def __str__(self):
        where = self.path if self.line is None else f"{self.path}:{self.line}"
        return f"{where}: {self.parameter}: {self.reason}" if self.parameter else f"{where}: {self.reason}"


def _fmt(x):
    """The shortest text that reads back as exactly x, without a trailing '.0'."""
    text = repr(float(x))
    return text[:-2] if text.endswith('.0') else text


# ----------------------------------------------------------------------------- reading

def _decode(data, path):
    if isinstance(data, str):
        text = data[1:] if data.startswith('\ufeff') else data
    elif isinstance(data, (bytes, bytearray, memoryview)):
        raw = bytes(data)
        if raw.startswith((codecs.BOM_UTF16_LE, codecs.BOM_UTF16_BE)):
            raise WeatherFileError(path, None, None, "the file is UTF-16 (or UTF-32) encoded; save it as UTF-8")
        _check_characters(raw, _BAD_BYTE, path)
        if raw.startswith(codecs.BOM_UTF8):
            raw = raw[len(codecs.BOM_UTF8):]
        try:
            text = raw.decode('utf-8')
        except UnicodeDecodeError as e:
            line = raw[:e.start].replace(b'\r\n', b'\n').replace(b'\r', b'\n').count(b'\n') + 1
            raise WeatherFileError(path, line, None, f"not valid UTF-8 (byte 0x{raw[e.start]:02x}); "
                                                     f"save the file as UTF-8") from None
    else:
        raise TypeError(f"weather file data must be str or bytes, not {type(data).__name__}")
    _check_characters(text, _BAD_CHAR, path)
    return text.replace('\r\n', '\n').replace('\r', '\n')


def _check_characters(data, pattern, path):
    """Reject binary data: NUL bytes and control characters other than tab and line ends."""
    bad = pattern.search(data)
    if not bad:
        return
    nl, cr = ('\n', '\r') if isinstance(data, str) else (b'\n', b'\r')
    before = data[:bad.start()]
    line = before.replace(cr + nl, nl).replace(cr, nl).count(nl) + 1
    char = ord(bad.group())
    if char == 0:
        raise WeatherFileError(path, line, None, "NUL byte: this is binary data, not a text file "
                                                 "(a UTF-16 file must be saved as UTF-8)")
    raise WeatherFileError(path, line, None, f"control character U+{char:04X}: this is not a text file")


def _rows(text, path):
    """The file's rows as (line number, cells), without comments and blank lines."""
    rows, delimiter = [], None
    for lineno, line in enumerate(text.split('\n'), 1):
        stripped = line.strip()
        if not stripped or stripped.lstrip('"').startswith('#'):
            continue
        if delimiter is None:
            delimiter = '\t' if '\t' in line else ',' if ',' in line else '\t'
        try:
            cells = next(csv.reader([line], delimiter=delimiter, strict=False))
        except csv.Error as e:
            raise _split_error(path, lineno, line, delimiter, e) from None
        if any(c.strip() for c in cells):
            rows.append((lineno, cells))
    return rows


def _split_error(path, lineno, line, delimiter, error):
    """The csv module's refusal of a line, in words: a cell longer than its field limit (the
    only way a single line with no NUL can fail), else the module's own reason."""
    limit = csv.field_size_limit()
    first = line.split(delimiter, 1)[0].strip().strip('"').strip()
    row = first if first in _HEADER_ROWS or first in PARAM_BY_KEY else None
    if len(line) > limit:
        return WeatherFileError(path, lineno, row, f"a cell is longer than {limit} characters, the most a "
                                                   f"weather file's cell may hold (is a closing quote missing?)")
    return WeatherFileError(path, lineno, row, f"cannot split the row into cells: {error}")


def _trim(cells):
    """cells without its trailing empty (or blank) cells."""
    end = len(cells)
    while end and not cells[end - 1].strip():
        end -= 1
    return cells[:end]


def _number(cell, fail):
    text = cell.strip()
    if _NUMBER.fullmatch(text):
        value = float(text)
        if not math.isfinite(value):
            fail(f"{text!r} is too large: values must be finite numbers")
        return value
    if _NON_FINITE.fullmatch(text):
        fail(f"{text!r} is not allowed: values must be finite numbers (no NaN or infinity)")
    hint = " (use '.' as the decimal separator)" if _DECIMAL_COMMA.fullmatch(text) else ""
    fail(f"cannot read {text[:40]!r} as a number{hint}")


def _single_text(path, line, key, cells):
    rest = list(cells[1:])
    while rest and rest[-1] == '':
        rest.pop()
    if len(rest) > 1:
        raise WeatherFileError(path, line, key, f"expected one cell after {key}, found {len(rest)} "
                                                f"(quote text that contains the delimiter)")
    return rest[0] if rest else ''


def _header_text(path, line, key, cells, what):
    """The one text cell of a NAME or DESCRIPTION row. A quoted cell may hold the delimiter, but a
    weather's name and description are plain text: a tab (quoted or, in a .csv, bare) is refused
    here, with its line, before the Weather refuses it without one."""
    text = _single_text(path, line, key, cells)
    if '\t' in text:
        raise WeatherFileError(path, line, key, f"the {what} contains a tab (character {text.index(chr(9)) + 1}); "
                                                f"a weather's {what} cannot hold tabs: use a space")
    return text


def _parse_hours(path, line, cells):
    def fail(reason):
        raise WeatherFileError(path, line, 'TIME_OF_DAY', reason)

    second = cells[1].strip() if len(cells) > 1 else ''
    if second.upper() != 'INTERPOLATION':
        fail(f"the second cell must be INTERPOLATION (the heading of the interpolation column), found {second[:40]!r}")
    hours = []
    for col, cell in enumerate(_trim(cells[2:]), 3):
        if not cell.strip():
            fail(f"column {col} has no hour (delete the column or give it an hour)")
        h = _number(cell, lambda reason: fail(f"column {col}: {reason}"))
        if not 0.0 <= h < 24.0:
            fail(f"hour {_fmt(h)} in column {col} is outside [0, 24)")
        if hours:
            prev = hours[-1]
            if h == prev:
                fail(f"duplicate hour {_fmt(h)} in columns {col - 1} and {col}")
            if h < prev:
                fail(f"hours must increase from left to right: {_fmt(h)} in column {col} comes after {_fmt(prev)}")
        hours.append(h)
    return hours


def _parse_curve(path, line, key, cells, hours):
    def fail(reason):
        raise WeatherFileError(path, line, key, reason)

    spec = PARAM_BY_KEY[key]
    interp_text = cells[1].strip() if len(cells) > 1 else ''
    interpolation = interp_text.upper() or 'LINEAR'
    if interpolation not in INTERPOLATIONS:
        fail(f"unknown interpolation {interp_text[:40]!r} (expected STEP, LINEAR or SMOOTH; empty means LINEAR)")
    value_cells = _trim(cells[2:])
    if not value_cells:
        fail("no values: a parameter row needs at least one value (or delete the row to use the default)")
    if len(value_cells) > len(hours):
        fail(f"the value in column {len(value_cells) + 2} has no hour: "
             f"the TIME_OF_DAY row has {len(hours)} hour{'s' if len(hours) != 1 else ''}")
    key_hours, values = [], []
    for col, (cell, hour) in enumerate(zip(value_cells, hours), 3):
        if not cell.strip():
            continue
        where = f"(column {col}, hour {_fmt(hour)})"
        v = _number(cell, lambda reason: fail(f"{reason} {where}"))
        text = cell.strip()
        if spec.kind == 'BOOL' and v not in (0.0, 1.0):
            fail(f"BOOL value must be 0 or 1, found {text!r} {where}")
        if not spec.minimum <= v <= spec.maximum:
            fail(f"value {text!r} is outside the range [{_fmt(spec.minimum)}, {_fmt(spec.maximum)}] {where}")
        if spec.kind == 'INT' and not v.is_integer():
            fail(f"INT parameter needs a whole number, found {text!r} {where}")
        key_hours.append(hour)
        values.append(v)
    try:
        return Curve(tuple(key_hours), tuple(values), interpolation)
    except ValueError as e:
        fail(str(e))


def parse_weather(data, path='<string>') -> Weather:
    """Read a weather file's contents (str, or bytes in UTF-8 with or without a BOM)."""
    path = os.fsdecode(path) if isinstance(path, (bytes, os.PathLike)) else str(path)
    rows = _rows(_decode(data, path), path)
    if not rows:
        raise WeatherFileError(path, None, None, "empty file: no rows")

    first_line, first = rows[0]
    if first[0].strip() != FORMAT_MAGIC:
        raise WeatherFileError(path, first_line, FORMAT_MAGIC,
                               f"missing required row: the file must start with "
                               f"'{FORMAT_MAGIC}<TAB>{FORMAT_VERSION}', found {first[0].strip()[:40]!r}")
    version = _single_text(path, first_line, FORMAT_MAGIC, first).strip()
    if not version:
        raise WeatherFileError(path, first_line, FORMAT_MAGIC,
                               f"missing format version (write '{FORMAT_MAGIC}<TAB>{FORMAT_VERSION}')")
    if version != str(FORMAT_VERSION):
        raise WeatherFileError(path, first_line, FORMAT_MAGIC,
                               f"unsupported format version {version[:40]!r} "
                               f"(this Firmament reads version {FORMAT_VERSION})")

    header, params, seen = {}, [], {FORMAT_MAGIC: first_line}
    for line, cells in rows[1:]:
        key = cells[0].strip()
        if not key:
            raise WeatherFileError(path, line, None, "the row has no name in its first cell")
        if key not in _HEADER_ROWS and key not in PARAM_BY_KEY:
            close = difflib.get_close_matches(key.upper(), PARAM_BY_KEY, n=1)
            hint = f" (did you mean {close[0]}?)" if close else ""
            raise WeatherFileError(path, line, key[:60], f"unknown parameter{hint}")
        if key in seen:
            raise WeatherFileError(path, line, key, f"duplicate row (already given on line {seen[key]})")
        seen[key] = line
        if key in _HEADER_ROWS:
            header[key] = (line, cells)
        else:
            params.append((line, key, cells))

    for required in ('NAME', 'TIME_OF_DAY'):
        if required not in header:
            raise WeatherFileError(path, None, required, "missing required row")
    name_line, name_cells = header['NAME']
    name = _header_text(path, name_line, 'NAME', name_cells, 'name')
    if not name:
        raise WeatherFileError(path, name_line, 'NAME', "the weather's name is empty")
    description = ''
    if 'DESCRIPTION' in header:
        description = _header_text(path, header['DESCRIPTION'][0], 'DESCRIPTION', header['DESCRIPTION'][1],
                                   'description')
    hours = _parse_hours(path, *header['TIME_OF_DAY'])

    curves = {key: _parse_curve(path, line, key, cells, hours) for line, key, cells in params}
    try:
        return Weather(name, curves, description)
    except ValueError as e:
        raise WeatherFileError(path, None, None, str(e)) from None


def load_weather(path) -> Weather:
    """Read a weather file (.tsv or .csv) from disk."""
    shown = os.fsdecode(path)
    try:
        with open(path, 'rb') as f:
            data = f.read()
    except FileNotFoundError:
        raise WeatherFileError(shown, None, None, "file not found") from None
    except IsADirectoryError:
        raise WeatherFileError(shown, None, None, "this is a directory, not a weather file") from None
    except OSError as e:
        raise WeatherFileError(shown, None, None, f"cannot read the file: {e.strerror or e}") from None
    return parse_weather(data, shown)


# ----------------------------------------------------------------------------- writing

def dump_weather(weather: Weather, delimiter: str = '\t') -> str:
    """The canonical weather file for `weather`: parameter rows in PARAMS order, one
    comment row per parameter group, and as hour columns the sorted union of all the
    curves' hours."""
    out = io.StringIO()
    writer = csv.writer(out, delimiter=delimiter, lineterminator='\n', quoting=csv.QUOTE_MINIMAL)
    writer.writerow([FORMAT_MAGIC, str(FORMAT_VERSION)])
    out.write(_COMMENT)
    writer.writerow(['NAME', weather.name])
    if weather.description:
        writer.writerow(['DESCRIPTION', weather.description])
    hours = sorted(set().union(*(curve.hours for curve in weather.curves.values())))
    column = {h: i for i, h in enumerate(hours)}
    writer.writerow(['TIME_OF_DAY', 'INTERPOLATION'] + [_fmt(h) for h in hours])
    group = None
    for key, curve in weather.curves.items():
        if PARAM_BY_KEY[key].group != group:
            group = PARAM_BY_KEY[key].group
            out.write(f"# {group}\n")
        cells = [''] * (column[curve.hours[-1]] + 1)
        for h, v in zip(curve.hours, curve.values):
            cells[column[h]] = _fmt(v)
        writer.writerow([key, curve.interpolation] + cells)
    return out.getvalue()


def save_weather(weather: Weather, path) -> None:
    """Write `weather` to `path` atomically (a temporary file in the same folder, then
    os.replace). A .csv path gets commas, anything else tabs."""
    path = os.fsdecode(path)
    delimiter = ',' if path.lower().endswith('.csv') else '\t'
    data = dump_weather(weather, delimiter).encode('utf-8')
    folder = os.path.dirname(os.path.abspath(path))
    try:
        mode = stat.S_IMODE(os.stat(path).st_mode)
    except OSError:
        mode = 0o644
    fd, tmp = tempfile.mkstemp(prefix='.' + os.path.basename(path) + '.', suffix='.tmp', dir=folder)
    try:
        with os.fdopen(fd, 'wb') as f:
            f.write(data)
            f.flush()
            os.fsync(f.fileno())
        os.chmod(tmp, mode)
        os.replace(tmp, path)
    except BaseException:
        try:
            os.unlink(tmp)
        except OSError:
            pass
        raise
