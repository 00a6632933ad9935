"""Tests for core.weather_file: parsing, canonical dumping, errors, atomic saving and the shipped presets."""
import os
import pickle
from pathlib import Path

import pytest
from hypothesis import HealthCheck, given, settings, strategies as st

from core import weather as W
from core.weather import Curve, Weather
from core.weather_file import WeatherFileError, dump_weather, load_weather, parse_weather, save_weather
from core.weather_params import PARAM_BY_KEY, PARAMS
from strategies import hour_lists, value_strategy

PRESETS = Path(__file__).resolve().parents[2] / 'presets' / 'weathers'
PRESET_NAMES = ('clear', 'hazy', 'partly_cloudy', 'overcast', 'light_rain', 'storm', 'fog', 'clear_night')

GOOD = (
    "FIRMAMENT_WEATHER\t1\n"
    "NAME\tTest\n"
    "TIME_OF_DAY\tINTERPOLATION\t0\t6\t12\t18\n"
    "SKY_HAZINESS\tLINEAR\t0.7\t\t0.9\n"
    "RAIN_PARTICLE_EMIT_RATE\tSTEP\t0\t100\n"
)


# ----------------------------------------------------------------------------- strategies

@st.composite
def weathers(draw):
    keys = draw(st.lists(st.sampled_from([p.key for p in PARAMS]), unique=True, max_size=8))
    curves = {}
    for key in keys:
        hours = draw(hour_lists)
        values = draw(st.lists(value_strategy(PARAM_BY_KEY[key]), min_size=len(hours), max_size=len(hours)))
        curves[key] = Curve(tuple(hours), tuple(values), draw(st.sampled_from(W.INTERPOLATIONS)))
    text = st.characters(blacklist_categories=('Cc', 'Cs'))
    name = draw(st.text(text, min_size=1, max_size=15))
    description = draw(st.text(text, max_size=30))
    return Weather(name, curves, description)


# ----------------------------------------------------------------------------- parsing

def test_parse_interpolates_across_empty_cells():
    w = parse_weather(GOOD)
    assert w.name == 'Test' and w.description == ''
    assert w.curves['SKY_HAZINESS'] == Curve((0, 12), (0.7, 0.9), 'LINEAR')
    assert w.curves['RAIN_PARTICLE_EMIT_RATE'] == Curve((0, 6), (0, 100), 'STEP')
    assert w.value('SKY_HAZINESS', 6) == pytest.approx(0.8)
    assert w.value('RAIN_PARTICLE_EMIT_RATE', 13) == 100


def test_parse_talk_style_table():
    # The layout of the talk's weather file: sparse keys, most rows a single value.
    text = ("FIRMAMENT_WEATHER\t1\nNAME\tTalk\nTIME_OF_DAY\tINTERPOLATION\t" + "\t".join(map(str, range(14))) + "\n"
            "VOLLIGHT_FARFOG_THICKNESS\t\t2000\t\t\t2000\t0.5\t\t\t\t\t\t\t\t0.5\t\n"
            "VOLLIGHT_FARFOG_EXTINCTION\tSMOOTH\t0.001\t\t\t\t0.001\t\t\t5\t\t\t\t\t\t5\t\n"
            "VOLLIGHT_FARFOG_ZNEAR\t\t200\t\t\t\t\t\t\t\t\t\t\t\t\t\n"
            "VOLLIGHT_FARFOG_PLAYER_RELATIVE\t\t0\n")
    w = parse_weather(text)
    assert w.curves['VOLLIGHT_FARFOG_THICKNESS'] == Curve((0, 3, 4, 12), (2000, 2000, 0.5, 0.5), 'LINEAR')
    assert w.curves['VOLLIGHT_FARFOG_EXTINCTION'].interpolation == 'SMOOTH'
    assert w.value('VOLLIGHT_FARFOG_THICKNESS', 2) == 2000 and w.value('VOLLIGHT_FARFOG_THICKNESS', 8) == 0.5
    assert w.value('VOLLIGHT_FARFOG_ZNEAR', 17) == 200


def test_parse_comments_blank_lines_crlf_bom_and_padding():
    text = ("\ufeff# a comment\r\n\r\nFIRMAMENT_WEATHER\t1\t\t\t\r\n  # indented comment\r\n"
            "NAME\tTest\t\t\t\r\n\t\t\t\t\r\nDESCRIPTION\t  spaced  \r\n"
            "TIME_OF_DAY\tinterpolation\t0\t6\t12\t18\t\t\r\n"
            "SKY_HAZINESS\tsmooth\t 0.7 \t\t0.9\t\t\t\r\n"
            "RAIN_PARTICLE_EMIT_RATE\tSTEP\t0\t100\t\t\t\r\n")
    w = parse_weather(text.encode('utf-8'))
    assert w.description == '  spaced  '
    assert w.curves['SKY_HAZINESS'] == Curve((0, 12), (0.7, 0.9), 'SMOOTH')
    assert parse_weather(b'\xef\xbb\xbf' + GOOD.encode()) == parse_weather(GOOD)


def test_parse_csv_with_quoted_description():
    text = ('FIRMAMENT_WEATHER,1,,,\nNAME,"Rain, light",,,\nDESCRIPTION,"Drizzle, ""soft"" and grey",,,\n'
            'TIME_OF_DAY,INTERPOLATION,0,6,12\nWETNESS,,0.5,,1\n')
    w = parse_weather(text, 'x.csv')
    assert w.name == 'Rain, light' and w.description == 'Drizzle, "soft" and grey'
    assert w.curves['WETNESS'] == Curve((0, 12), (0.5, 1.0), 'LINEAR')


def test_parse_accepts_str_and_bytes_alike():
    assert parse_weather(GOOD) == parse_weather(GOOD.encode('utf-8')) == parse_weather(bytearray(GOOD.encode()))


def test_weather_without_curves():
    w = parse_weather("FIRMAMENT_WEATHER\t1\nNAME\tDefaults\nTIME_OF_DAY\tINTERPOLATION\n")
    assert w == Weather('Defaults', {})
    assert parse_weather(dump_weather(w)) == w


# ----------------------------------------------------------------------------- round trips

@pytest.mark.parametrize('name', PRESET_NAMES)
def test_preset_is_canonical(name):
    path = PRESETS / f'{name}.tsv'
    text = path.read_text(encoding='utf-8')
    with open(path, encoding='utf-8', newline='') as f:
        assert dump_weather(load_weather(path)) == f.read()
    assert parse_weather(text) == load_weather(path)
    # The presets specify (nearly) every parameter and are canonical, sorted-hour tables.
    assert len(load_weather(path).curves) >= 0.8 * len(PARAMS)


def test_presets_are_the_shipped_set():
    assert sorted(p.stem for p in PRESETS.glob('*.tsv')) == sorted(PRESET_NAMES)
    names = [load_weather(PRESETS / f'{n}.tsv').name for n in PRESET_NAMES]
    assert len(set(names)) == len(names)


def _preset(name):
    return load_weather(PRESETS / f'{name}.tsv')


def test_presets_are_plausible():
    rate = lambda n, h: _preset(n).value('RAIN_PARTICLE_EMIT_RATE', h)
    assert all(rate(n, h) == 0 for n in ('clear', 'hazy', 'fog', 'clear_night') for h in range(24))
    assert all(0 < rate('light_rain', h) < rate('storm', h) for h in range(24))
    fog = _preset('fog')
    ext = {h: fog.value('VOLLIGHT_FARFOG_EXTINCTION', h) for h in range(24)}
    assert 4 <= max(ext, key=ext.get) <= 8                        # thickest around dawn
    assert ext[6] > 2 * ext[14]
    hazy = _preset('hazy')
    assert hazy.value('SKY_HAZINESS', 15) > hazy.value('SKY_HAZINESS', 8)
    storm, clear = _preset('storm'), _preset('clear')
    assert storm.value('WIND_SPEED', 18) > 3 * clear.value('WIND_SPEED', 18)
    assert storm.value('WETNESS', 12) == 1 and clear.value('WETNESS', 12) == 0
    for name in PRESET_NAMES:
        w = _preset(name)
        for h in range(24):
            assert w.value('CLOUD_ALTITUDE_MIN', h) < w.value('CLOUD_ALTITUDE_MAX', h)
            assert w.value('VOLLIGHT_FARFOG_ZNEAR', h) < w.value('VOLLIGHT_FARFOG_ZFAR', h)


@settings(max_examples=150, deadline=None)
@given(weathers())
def test_round_trip_generated_weathers(w):
    text = dump_weather(w)
    assert parse_weather(text) == w
    assert dump_weather(parse_weather(text)) == text
    assert parse_weather(dump_weather(w, ','), 'x.csv') == w
    assert parse_weather(text.encode('utf-8')) == w


def test_dump_layout():
    w = Weather('Mini', {'WIND_SPEED': Curve((6, 18), (2.0, 5.5), 'SMOOTH'),
                         'SKY_HAZINESS': Curve((0, 6), (0.7, 0.8)),
                         'RAIN_PARTICLE_EMIT_RATE': Curve((5.5,), (1000,), 'STEP')}, 'A, "quoted" note')
    lines = dump_weather(w).split('\n')
    assert lines[0] == 'FIRMAMENT_WEATHER\t1'
    assert lines[1].startswith('# ')
    assert lines[2:5] == ['NAME\tMini', 'DESCRIPTION\t"A, ""quoted"" note"',
                          'TIME_OF_DAY\tINTERPOLATION\t0\t5.5\t6\t18']
    assert lines[5:] == ['# SKY', 'SKY_HAZINESS\tLINEAR\t0.7\t\t0.8',
                         '# RAIN', 'RAIN_PARTICLE_EMIT_RATE\tSTEP\t\t1000',
                         '# WIND', 'WIND_SPEED\tSMOOTH\t\t\t2\t5.5', '']


def test_dump_uses_shortest_round_trip_numbers():
    w = Weather('N', {'SKY_HAZINESS': Curve((0.1, 23.999), (0.1 + 0.2, 5e-324))})
    text = dump_weather(w)
    assert '\t0.1\t23.999\n' in text and '0.30000000000000004' in text and '5e-324' in text
    assert parse_weather(text) == w


# ----------------------------------------------------------------------------- errors

def header(hours="0\t6\t12\t18"):
    return f"FIRMAMENT_WEATHER\t1\nNAME\tTest\nTIME_OF_DAY\tINTERPOLATION\t{hours}\n"


ERRORS = [
    # id, data, line, parameter, reason fragment
    ('unknown_parameter', header() + "SKY_HAZYNESS\tLINEAR\t0.5\n", 4, 'SKY_HAZYNESS',
     "unknown parameter (did you mean SKY_HAZINESS?)"),
    ('unknown_parameter_no_hint', header() + "BANANA\tLINEAR\t0.5\n", 4, 'BANANA', "unknown parameter"),
    ('out_of_range', header() + "SKY_HAZINESS\tLINEAR\t0.5\t1.5\n", 4, 'SKY_HAZINESS',
     "value '1.5' is outside the range [0, 1] (column 4, hour 6)"),
    ('out_of_range_negative', header() + "EXPOSURE_COMPENSATION\t\t-11\n", 4, 'EXPOSURE_COMPENSATION',
     "value '-11' is outside the range [-10, 10] (column 3, hour 0)"),
    ('unparseable_number', header() + "WETNESS\tLINEAR\t0.5\tabc\n", 4, 'WETNESS',
     "cannot read 'abc' as a number (column 4, hour 6)"),
    ('decimal_comma', header() + "WETNESS\tLINEAR\t0,5\n", 4, 'WETNESS',
     "cannot read '0,5' as a number (use '.' as the decimal separator)"),
    ('nan', header() + "WETNESS\tLINEAR\tNaN\n", 4, 'WETNESS',
     "'NaN' is not allowed: values must be finite numbers (no NaN or infinity)"),
    ('inf', header() + "WETNESS\tLINEAR\t-inf\n", 4, 'WETNESS', "'-inf' is not allowed"),
    ('overflow', header() + "WETNESS\tLINEAR\t1e999\n", 4, 'WETNESS', "'1e999' is too large"),
    ('duplicate_hours', header("0\t6\t6\t18"), 3, 'TIME_OF_DAY', "duplicate hour 6 in columns 4 and 5"),
    ('unordered_hours', header("0\t12\t6\t18"), 3, 'TIME_OF_DAY',
     "hours must increase from left to right: 6 in column 5 comes after 12"),
    ('hour_24', header("0\t12\t24"), 3, 'TIME_OF_DAY', "hour 24 in column 5 is outside [0, 24)"),
    ('hour_negative', header("-1\t12"), 3, 'TIME_OF_DAY', "hour -1 in column 3 is outside [0, 24)"),
    ('hour_unparseable', header("0\tnoon"), 3, 'TIME_OF_DAY', "column 4: cannot read 'noon' as a number"),
    ('hour_empty_column', header("0\t\t12"), 3, 'TIME_OF_DAY', "column 4 has no hour"),
    ('hours_too_close', header("0\t6\t6.0000001") + "WETNESS\t\t0\t0.5\t0.6\n", 4, 'WETNESS',
     "curve hours must increase by at least 1e-06 h (cyclically); got 6.0 then 6.0000001"),
    ('no_interpolation_heading', "FIRMAMENT_WEATHER\t1\nNAME\tTest\nTIME_OF_DAY\t0\t6\n", 3, 'TIME_OF_DAY',
     "the second cell must be INTERPOLATION"),
    ('missing_magic', "NAME\tTest\nTIME_OF_DAY\tINTERPOLATION\t0\n", 1, 'FIRMAMENT_WEATHER',
     "missing required row: the file must start with 'FIRMAMENT_WEATHER<TAB>1', found 'NAME'"),
    ('missing_name', "FIRMAMENT_WEATHER\t1\nTIME_OF_DAY\tINTERPOLATION\t0\n", None, 'NAME', "missing required row"),
    ('missing_time_of_day', "FIRMAMENT_WEATHER\t1\nNAME\tTest\n", None, 'TIME_OF_DAY', "missing required row"),
    ('empty_name', "FIRMAMENT_WEATHER\t1\nNAME\t\t\t\nTIME_OF_DAY\tINTERPOLATION\t0\n", 2, 'NAME',
     "the weather's name is empty"),
    ('name_two_cells', "FIRMAMENT_WEATHER,1\nNAME,Rain, light\nTIME_OF_DAY,INTERPOLATION,0\n", 2, 'NAME',
     "expected one cell after NAME, found 2 (quote text that contains the delimiter)"),
    ('duplicate_parameter', header() + "WETNESS\t\t0.5\n# x\nWETNESS\t\t0.6\n", 6, 'WETNESS',
     "duplicate row (already given on line 4)"),
    ('duplicate_header_row', "FIRMAMENT_WEATHER\t1\nNAME\tA\nNAME\tB\nTIME_OF_DAY\tINTERPOLATION\t0\n", 3, 'NAME',
     "duplicate row (already given on line 2)"),
    ('unknown_interpolation', header() + "WETNESS\tCUBIC\t0.5\n", 4, 'WETNESS',
     "unknown interpolation 'CUBIC' (expected STEP, LINEAR or SMOOTH; empty means LINEAR)"),
    ('more_values_than_hours', header() + "WETNESS\t\t0.5\t\t\t\t0.7\n", 4, 'WETNESS',
     "the value in column 7 has no hour: the TIME_OF_DAY row has 4 hours"),
    ('row_without_values', header() + "WETNESS\tLINEAR\t\t\t\n", 4, 'WETNESS',
     "no values: a parameter row needs at least one value"),
    ('row_without_name', header() + "\tLINEAR\t0.5\n", 4, None, "the row has no name in its first cell"),
    ('unsupported_version', "FIRMAMENT_WEATHER\t2\nNAME\tTest\nTIME_OF_DAY\tINTERPOLATION\t0\n", 1,
     'FIRMAMENT_WEATHER', "unsupported format version '2' (this Firmament reads version 1)"),
    ('missing_version', "FIRMAMENT_WEATHER\nNAME\tTest\nTIME_OF_DAY\tINTERPOLATION\t0\n", 1,
     'FIRMAMENT_WEATHER', "missing format version"),
    ('int_not_whole', header() + "RAIN_PARTICLE_EMIT_RATE\tSTEP\t10.5\n", 4, 'RAIN_PARTICLE_EMIT_RATE',
     "INT parameter needs a whole number, found '10.5' (column 3, hour 0)"),
    ('bool_not_01', header() + "VOLLIGHT_FARFOG_PLAYER_RELATIVE\tSTEP\t0\t2\n", 4,
     'VOLLIGHT_FARFOG_PLAYER_RELATIVE', "BOOL value must be 0 or 1, found '2' (column 4, hour 6)"),
    ('latin1', (header() + "# Caf\xe9 m\xe9t\xe9o\nWETNESS\t\t0.5\n").encode('latin-1'), 4, None,
     "not valid UTF-8 (byte 0xe9); save the file as UTF-8"),
    ('utf16_bom', GOOD.encode('utf-16'), None, None, "the file is UTF-16 (or UTF-32) encoded; save it as UTF-8"),
    ('utf16_no_bom', GOOD.encode('utf-16-le'), 1, None, "NUL byte: this is binary data, not a text file"),
    ('empty_file', b'', None, None, "empty file: no rows"),
    ('only_comments', "# nothing\n\n   \n# here\n", None, None, "empty file: no rows"),
    ('nul_bytes', header().encode() + b'WETNESS\t\t0.5\x00\x00\n', 4, None, "NUL byte"),
    ('control_character', header() + "WETNESS\t\t0.5\x07\n", 4, None,
     "control character U+0007: this is not a text file"),
    ('binary_junk', b'\x7fELF\x02\x01\x01' + bytes(range(256)) * 4, 1, None, "control character U+007F"),
    ('binary_junk_later', GOOD.encode() + bytes(range(1, 256)), 6, None, "control character U+0001"),
    ('high_bytes_junk', GOOD.encode() + bytes(range(128, 256)), 6, None, "not valid UTF-8 (byte 0x80)"),
    ('c1_control_in_text', header() + "# \x85\n", 4, None, "control character U+0085"),
    # a tab is a control character to a weather's name and description, quoted or not (issue 13)
    ('tab_in_quoted_name', 'FIRMAMENT_WEATHER\t1\nNAME\t"Rain\tlight"\nTIME_OF_DAY\tINTERPOLATION\t0\n', 2, 'NAME',
     "the name contains a tab"),
    ('tab_in_csv_name', 'FIRMAMENT_WEATHER,1\n# c\nNAME,Rain\tlight\nTIME_OF_DAY,INTERPOLATION,0\n', 3, 'NAME',
     "the name contains a tab"),
    ('tab_in_quoted_description', 'FIRMAMENT_WEATHER\t1\nNAME\tRain\nDESCRIPTION\t"a\tb"\n'
     'TIME_OF_DAY\tINTERPOLATION\t0\n', 3, 'DESCRIPTION', "the description contains a tab"),
    # a cell longer than the csv module's field limit: a plain message with the line and row (issue 13)
    ('huge_quoted_name', 'FIRMAMENT_WEATHER\t1\nNAME\t"' + 'x' * 200_000 + '"\nTIME_OF_DAY\tINTERPOLATION\t0\n',
     2, 'NAME', "a cell is longer than 131072 characters"),
    ('huge_quoted_value', header() + 'WETNESS\t\t"' + '5' * 140_000 + '"\n', 4, 'WETNESS',
     "a cell is longer than 131072 characters"),
    ('huge_cell_unknown_row', header() + '"' + 'Q' * 140_000 + '"\n', 4, None,
     "a cell is longer than 131072 characters"),
]


@pytest.mark.parametrize('data, line, parameter, reason', [e[1:] for e in ERRORS], ids=[e[0] for e in ERRORS])
def test_parse_errors(data, line, parameter, reason):
    with pytest.raises(WeatherFileError) as info:
        parse_weather(data, 'w.tsv')
    e = info.value
    assert reason in e.reason
    assert (e.path, e.line, e.parameter) == ('w.tsv', line, parameter)
    where = 'w.tsv' if line is None else f'w.tsv:{line}'
    assert str(e) == (f"{where}: {parameter}: {e.reason}" if parameter else f"{where}: {e.reason}")


def test_error_messages_are_plain_words():
    """No wording of the csv module reaches the user: the field-size error names the line, the row
    and the limit in words (issue 13)."""
    for case in ('huge_quoted_name', 'huge_quoted_value', 'huge_cell_unknown_row'):
        data = next(e[1] for e in ERRORS if e[0] == case)
        with pytest.raises(WeatherFileError) as info:
            parse_weather(data, 'w.tsv')
        message = str(info.value)
        assert 'field limit' not in message and 'field larger' not in message, message
        assert len(message) < 300, message


def test_long_cells_below_the_limit_still_read():
    name = 'N' * 100_000
    w = parse_weather(f'FIRMAMENT_WEATHER\t1\nNAME\t"{name}"\nTIME_OF_DAY\tINTERPOLATION\t0\n')
    assert w.name == name


def test_error_is_a_value_error_and_pickles():
    e = WeatherFileError('a.tsv', 3, 'WETNESS', 'bad')
    assert isinstance(e, ValueError) and str(e) == 'a.tsv:3: WETNESS: bad'
    assert str(WeatherFileError('a.tsv', None, None, 'gone')) == 'a.tsv: gone'
    assert str(WeatherFileError('a.tsv', 7, None, 'junk')) == 'a.tsv:7: junk'
    back = pickle.loads(pickle.dumps(e))
    assert (back.path, back.line, back.parameter, back.reason) == ('a.tsv', 3, 'WETNESS', 'bad')


def test_load_missing_file(tmp_path):
    path = tmp_path / 'nope.tsv'
    with pytest.raises(WeatherFileError) as info:
        load_weather(path)
    assert (info.value.path, info.value.line, info.value.parameter) == (str(path), None, None)
    assert info.value.reason == "file not found"


def test_load_directory(tmp_path):
    with pytest.raises(WeatherFileError, match='is a directory'):
        load_weather(tmp_path)


def test_load_unreadable_file(tmp_path):
    """Files the OS refuses to open, for any user (root reads a chmod 0 file, so that case is only
    added for other users): a path through a regular file, a name longer than the system allows."""
    plain = tmp_path / 'plain.tsv'
    plain.write_text(GOOD)
    unreadable = [(plain / 'inside.tsv', 'Not a directory'), (tmp_path / ('x' * 300 + '.tsv'), 'too long')]
    if hasattr(os, 'geteuid') and os.geteuid() != 0:
        locked = tmp_path / 'locked.tsv'
        locked.write_text(GOOD)
        locked.chmod(0)
        unreadable.append((locked, 'Permission denied'))
    for path, why in unreadable:
        with pytest.raises(WeatherFileError, match=f'cannot read the file: .*{why}') as info:
            load_weather(path)
        assert info.value.path == str(path) and info.value.line is None


def test_load_reports_path_and_line(tmp_path):
    path = tmp_path / 'bad.tsv'
    path.write_text(header() + "WETNESS\t\t2\n", encoding='utf-8')
    with pytest.raises(WeatherFileError) as info:
        load_weather(path)
    assert str(info.value).startswith(f"{path}:4: WETNESS: value '2' is outside the range [0, 1]")


# ----------------------------------------------------------------------------- saving

def test_save_and_load(tmp_path):
    w = _preset('storm')
    for name in ('storm.tsv', 'storm.csv'):
        path = tmp_path / name
        save_weather(w, path)
        assert load_weather(path) == w
    assert '\t' in (tmp_path / 'storm.tsv').read_text() and '\t' not in (tmp_path / 'storm.csv').read_text()
    assert sorted(p.name for p in tmp_path.iterdir()) == ['storm.csv', 'storm.tsv']


def test_save_replaces_atomically_and_keeps_mode(tmp_path, monkeypatch):
    path = tmp_path / 'w.tsv'
    path.write_text(GOOD)
    path.chmod(0o640)
    save_weather(_preset('fog'), path)
    assert load_weather(path) == _preset('fog')
    assert path.stat().st_mode & 0o777 == 0o640

    def broken_replace(src, dst):
        raise OSError('disk on fire')
    monkeypatch.setattr(os, 'replace', broken_replace)
    with pytest.raises(OSError, match='disk on fire'):
        save_weather(_preset('clear'), path)
    assert load_weather(path) == _preset('fog')                  # the old file is untouched
    assert [p.name for p in tmp_path.iterdir()] == ['w.tsv']     # and no temporary file is left


# ----------------------------------------------------------------------------- fuzzing

def _check_parse(data):
    try:
        w = parse_weather(data, 'fuzz.tsv')
    except WeatherFileError as e:
        assert e.reason and str(e).startswith('fuzz.tsv')
    else:
        assert isinstance(w, Weather)


@settings(max_examples=300, deadline=None)
@given(st.binary(max_size=400))
def test_fuzz_random_bytes(data):
    _check_parse(data)


@settings(max_examples=200, deadline=None)
@given(st.text(st.characters(codec='utf-8'), max_size=300))
def test_fuzz_random_text(text):
    _check_parse(text)


_VALID = (PRESETS / 'partly_cloudy.tsv').read_bytes()
_TOKENS = [b'\t', b',', b'\n', b'"', b'#', b'-', b'.', b'e', b'0', b'24', b'1e999', b'nan', b'\r', b'\x00',
           b'\xff', b'\xc3', b'SMOOTH', b'NAME', b'TIME_OF_DAY', b'WETNESS', b'FIRMAMENT_WEATHER\t1\n']


@st.composite
def mutations(draw):
    data = bytearray(_VALID)
    for _ in range(draw(st.integers(1, 6))):
        pos = draw(st.integers(0, len(data)))
        op = draw(st.sampled_from(['insert', 'delete', 'replace', 'swap_lines', 'duplicate_line']))
        if op == 'insert':
            data[pos:pos] = draw(st.one_of(st.sampled_from(_TOKENS), st.binary(min_size=1, max_size=4)))
        elif op == 'delete':
            del data[pos:pos + draw(st.integers(1, 20))]
        elif op == 'replace' and pos < len(data):
            data[pos] = draw(st.integers(0, 255))
        else:
            lines = bytes(data).split(b'\n')
            i, j = draw(st.integers(0, len(lines) - 1)), draw(st.integers(0, len(lines) - 1))
            if op == 'swap_lines':
                lines[i], lines[j] = lines[j], lines[i]
            else:
                lines.insert(j, lines[i])
            data = bytearray(b'\n'.join(lines))
    return bytes(data)


@settings(max_examples=300, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(mutations())
def test_fuzz_mutated_valid_file(data):
    _check_parse(data)
