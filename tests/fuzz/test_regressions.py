"""The crashes the fuzz found, each with its minimal input: now one line, exit code 2.

Plain tests (no hypothesis): each input is the smallest the fuzz shrank it to, or the
pattern of it, and each test checks the reader's error type, its one line and what it
names.
"""

from __future__ import annotations

import argparse
import contextlib
import io
import struct
import time

import pytest

import vswt_bag as bagmod
from vswt_bringup.commands import report
from vswt_common.config import MAX_YAML_DEPTH, ConfigError, load_params_file

from fuzz_readers import (
    CONFIG,
    campaign_cases,
    load_turbine,
    prepare_run,
    replay_args,
    replay_plan,
    tuning_cases,
)
from fuzzlib import mcap_records, one_line


def _refused(call, *needles):
    with pytest.raises(ConfigError) as info:
        call()
    text = str(info.value)
    assert one_line(text), text
    for needle in needles:
        assert needle in text, text
    return text


# ------------------------------------------------------------------- YAML files
@pytest.mark.parametrize('reader', [campaign_cases, tuning_cases, load_turbine,
                                    load_params_file])
def test_a_file_that_is_not_utf8_is_one_line(tmp_path, reader):
    # fuzz: b'\xa3 `vswt tune qsmc`: ...' (a flipped first byte) -> UnicodeDecodeError
    path = tmp_path / 'file.yaml'
    path.write_bytes(b'\xa3 comment\nname: x\n')
    _refused(lambda: reader(path), str(path), 'not UTF-8', '0xa3', 'offset 0')


def test_deep_nesting_is_one_line(tmp_path):
    # fuzz: 5000 nested flow lists -> RecursionError inside PyYAML
    path = tmp_path / 'deep.yaml'
    path.write_bytes(b'a: ' + b'[' * 5000 + b']' * 5000 + b'\n')
    _refused(lambda: load_params_file(path), str(path), 'nested')
    path.write_bytes(b'/**:\n  ros__parameters:\n    a: ' + b'[' * (MAX_YAML_DEPTH + 1)
                     + b']' * (MAX_YAML_DEPTH + 1) + b'\n')
    _refused(lambda: prepare_run(tmp_path / 'run', scenario=str(path)), str(path),
             f'deeper than {MAX_YAML_DEPTH}')


def test_an_alias_bomb_is_refused_quickly(tmp_path):
    # fuzz: 8 levels of 10 aliases each (10^8 values when walked) grew the RSS by 7 GB
    lines = ['a0: &a0 [x, x, x, x, x, x, x, x, x, x]']
    lines += [f'a{i}: &a{i} [' + ', '.join([f'*a{i - 1}'] * 10) + ']' for i in range(1, 9)]
    path = tmp_path / 'bomb.yaml'
    path.write_text('\n'.join(lines) + '\n')
    t0 = time.monotonic()
    for reader in (load_params_file, campaign_cases, load_turbine):
        _refused(lambda reader=reader: reader(path), str(path), 'values')
    assert time.monotonic() - t0 < 5.0


def test_a_bad_turbine_value_is_a_config_error(tmp_path):
    # fuzz: turbine.air_density = -1.225 -> ValueError (a traceback in vswt rosco-tune)
    text = (CONFIG / 'turbine.yaml').read_text().replace('air_density: 1.225',
                                                         'air_density: -1.225')
    path = tmp_path / 'turbine.yaml'
    path.write_text(text)
    _refused(lambda: load_turbine(path), str(path), 'air_density', '> 0')
    path.write_text('/**:\n  ros__parameters:\n    turbine:\n')
    _refused(lambda: load_turbine(path), str(path), 'mapping')


def test_campaign_keys_and_controllers_of_other_types(tmp_path):
    # fuzz: b"? ''\n: null\n0.0: null\n" -> sorted() of str and float keys (TypeError)
    path = tmp_path / 'campaign.yaml'
    path.write_bytes(b"? ''\n: null\n0.0: null\n")
    _refused(lambda: campaign_cases(path), 'unknown key(s)', '0.0')
    # fuzz: a list among the controllers -> unhashable type: 'list'
    text = (CONFIG / 'campaigns' / 'smoke.yaml').read_text().replace(
        'controllers: [rosco, qft]', 'controllers: [rosco, [qft]]')
    path.write_text(text)
    _refused(lambda: campaign_cases(path), "['qft']", 'not a controller name')


def test_a_campaign_too_large_to_expand(tmp_path):
    # fuzz: dlc11 with seeds_per_speed raised: expanding it outlived the deadline
    text = (CONFIG / 'campaigns' / 'smoke.yaml').read_text().replace(
        'seeds_per_speed: 1', 'seeds_per_speed: 1000000')
    path = tmp_path / 'campaign.yaml'
    path.write_text(text)
    t0 = time.monotonic()
    _refused(lambda: campaign_cases(path), 'cases', 'split the campaign')
    assert time.monotonic() - t0 < 5.0


# ------------------------------------------------------------------- command line
def _main(argv):
    from vswt_bringup.cli import main
    err = io.StringIO()
    with contextlib.redirect_stderr(err), contextlib.redirect_stdout(io.StringIO()), \
            pytest.raises(SystemExit) as info:
        main(argv)
    return info.value.code, err.getvalue()


@pytest.mark.parametrize('command', ['info', 'report'])
def test_a_bag_that_cannot_be_read_is_one_line(command):
    # fuzz: vswt report /proc/self/mem -> OSError (EIO) from the first read
    code, err = _main([command, '/proc/self/mem'])
    assert code == 2 and one_line(err), err
    assert '/proc/self/mem' in err, err


@pytest.mark.parametrize('argv, needle', [
    (['run', '--horizon', 'x'], "invalid float value: 'x'"),
    (['info'], 'the following arguments are required: bag'),
    (['nope'], "invalid choice: 'nope'"),
    (['info', 'a', 'b\nc'], 'unrecognized arguments: b\\nc'),
])
def test_a_usage_error_is_one_line(argv, needle):
    # fuzz: argparse printed its usage and the error on two or more lines
    code, err = _main(argv)
    assert code == 2
    assert one_line(err), err
    assert needle in err and '--help' in err, err


@pytest.mark.parametrize('argv', [
    ['run', '--engine', 'core', '--horizon', '0.1'],
    ['table1', '--horizon', '0.1'],
    ['compare', '--horizon', '0.1'],
    ['tune', 'qsmc', '--trials', '1'],
])
def test_a_file_as_the_output_directory_is_one_line(tmp_path, argv):
    # fuzz: vswt run / table1 --out=config/scenarios/region2.yaml -> NotADirectoryError
    target = tmp_path / 'a_file.yaml'
    target.write_text('x: 1\n')
    code, err = _main([*argv, f'--out={target}'])
    assert code == 2 and one_line(err), err
    assert 'is a file, not a directory' in err, err
    assert target.read_text() == 'x: 1\n'          # nothing written over it


def test_a_nul_byte_in_the_output_directory_is_one_line():
    # fuzz: vswt run --out='\x00' -> ValueError: embedded null byte from os.makedirs
    code, err = _main(['run', '--engine', 'core', '--horizon', '0.1', '--out=\x00'])
    assert code == 2 and one_line(err), err
    assert 'NUL byte' in err, err


# ------------------------------------------------------------------- bags
def _copy_bag(core_run, tmp_path, edit):
    bag = tmp_path / 'bag'
    bag.mkdir()
    for p in (core_run / 'bag').iterdir():
        data = p.read_bytes()
        (bag / p.name).write_bytes(edit(data) if p.suffix == '.mcap' else data)
    return bag


def _flip_in_first_chunk(data: bytes) -> bytes:
    offset, _op, length = next(r for r in mcap_records(data) if r[1] == 0x06)
    out = bytearray(data)
    out[offset + 9 + length - 20] ^= 0xFF      # inside the chunk's records
    return bytes(out)


def test_a_damaged_chunk_behind_a_valid_index_is_one_line(core_run, tmp_path):
    # fuzz: bit flips in a chunk -> KeyError / ZstdError / MemoryError from the mcap reader
    bag = _copy_bag(core_run, tmp_path, _flip_in_first_chunk)
    with pytest.raises(bagmod.BagError) as info:
        replay_plan(replay_args(str(bag)))
    assert one_line(str(info.value)) and 'damaged MCAP data' in str(info.value)


def test_a_huge_declared_chunk_length_is_one_line(core_run, tmp_path):
    def huge(data):
        offset, _op, _length = next(r for r in mcap_records(data) if r[1] == 0x06)
        out = bytearray(data)
        out[offset + 1:offset + 9] = struct.pack('<Q', 2 ** 63)
        return bytes(out)
    bag = _copy_bag(core_run, tmp_path, huge)
    try:
        assert replay_plan(replay_args(str(bag))) >= 0
    except bagmod.BagError as exc:
        assert one_line(str(exc))


def test_a_schema_that_does_not_parse_is_one_line(core_run, tmp_path):
    # fuzz: 'float64 wind_speed' turned into 'string<=wind_speed' -> InvalidFieldDefinition
    bag = _copy_bag(core_run, tmp_path,
                    lambda d: d.replace(b'float64 wind_speed', b'string<=wind_speed'))
    args = argparse.Namespace(bag=str(bag), out=str(tmp_path / 'report'), region=None,
                              transient=0.5, truth=None, turbine=None, no_plots=True,
                              json=True)
    err = io.StringIO()
    with contextlib.redirect_stderr(err), contextlib.redirect_stdout(io.StringIO()):
        code = report.run(args)
    assert code == 2 and one_line(err.getvalue()), err.getvalue()
    assert 'not a valid ros2msg definition' in err.getvalue()


def test_none_keys_beside_text_keys_are_one_line(tmp_path):
    # fuzz: b"? ''\n: null\nnull: null\n" -> sorted() of str and None keys (TypeError), in a
    # tuning file and in a campaign's user-controller entry
    path = tmp_path / 'tuning.yaml'
    path.write_bytes(b"? ''\n: null\nnull: null\n")
    _refused(lambda: tuning_cases(path), 'None')
    text = (CONFIG / 'campaigns' / 'smoke.yaml').read_text().replace(
        'controllers: [rosco, qft]', "controllers: [rosco, {'': null, null: null}]")
    path = tmp_path / 'campaign.yaml'
    path.write_text(text)
    _refused(lambda: campaign_cases(path), 'a user controller is')


def test_an_empty_qft_polynomial_is_a_config_error(tmp_path):
    # fuzz: region2.numerator: [] in a --params file -> a ValueError from the law's step
    path = tmp_path / 'qft.yaml'
    path.write_text('qft:\n  ros__parameters:\n    region2.numerator: []\n')
    _refused(lambda: prepare_run(tmp_path / 'run', scenario=str(CONFIG / 'scenarios' /
                                                              'region2.yaml'),
                                 controller='qft', extra_files=[str(path)], horizon=0.1),
             'region2.numerator', 'coefficients')


def test_a_schema_that_is_not_utf8_is_one_line(core_run, tmp_path):
    # fuzz: b'\nfloat64 wind_speed' turned into b'\n\xfflo...' -> UnicodeDecodeError in replay
    bag = _copy_bag(core_run, tmp_path, lambda d: d.replace(b'\nfloat64 wind_speed',
                                                            b'\n\xffloat64 wind_speed', 1))
    with pytest.raises(bagmod.BagError) as info:
        replay_plan(replay_args(str(bag)))
    assert one_line(str(info.value)) and 'not UTF-8' in str(info.value), info.value


@pytest.mark.parametrize('key, value', [('gear_ratio', '5.0e-324'), ('gear_ratio', '1.0e+308'),
                                        ('rotor_radius', '1.0e+308')])
def test_a_turbine_value_beyond_physical_size_is_a_config_error(tmp_path, key, value):
    # fuzz: turbine.gear_ratio = 5e-324 -> ZeroDivisionError, = 1e308 or rotor_radius = 1e308
    # -> OverflowError (34, 'Numerical result out of range') when the plant was built
    text = (CONFIG / 'turbine.yaml').read_text()
    line = next(ln for ln in text.splitlines() if ln.strip().startswith(f'{key}:'))
    path = tmp_path / 'turbine.yaml'
    path.write_text(text.replace(line, f'      {key}: {value}'))
    for reader in (lambda: load_turbine(path),
                   lambda: prepare_run(tmp_path / 'run', turbine=str(path))):
        _refused(reader, str(path), f'turbine.{key}', 'must be between 1e-06 and 1e+12',
                 'physical size')


@pytest.mark.parametrize('params, needles', [
    # fuzz: region2.numerator left out (the default, degree 2) over a denominator of degree 1
    # -> ValueError "the transfer function must be proper" from the law's filter
    ('region2.denominator: [1.468, 0.0]',
     ('region2.numerator', 'region2.denominator', 'must be proper', 'degree <= 1')),
    ('region2.denominator: [0.0, 0.0]', ('region2.denominator', 'denominator is zero')),
    ('region2.denominator: [5.0e-324, 1.0, 0.0]', ('region2.denominator', 'overflow')),
])
def test_a_qft_transfer_function_that_is_not_proper_is_a_config_error(tmp_path, params,
                                                                       needles):
    path = tmp_path / 'qft.yaml'
    path.write_text(f'qft:\n  ros__parameters:\n    {params}\n')
    _refused(lambda: prepare_run(tmp_path / 'run', scenario=str(CONFIG / 'scenarios' /
                                                              'region2.yaml'),
                                 controller='qft', extra_files=[str(path)], horizon=0.1),
             *needles)


def _at_stack_depth(depth, call):
    """Return ``call()`` made ``depth`` frames deeper than here."""
    return call() if depth <= 0 else _at_stack_depth(depth - 1, call)


@pytest.mark.parametrize('text', [b'a: ' + b'{b: ' * 50000 + b'1' + b'}' * 50000 + b'\n',
                                  b'a: ' + b'[' * 5000 + b']' * 5000 + b'\n',
                                  b''.join(b'  ' * i + b'k:\n' for i in range(1000)) + b'v\n'])
def test_a_deeply_nested_metadata_yaml_is_the_same_bag_error_at_any_stack_depth(
        core_run, tmp_path, text):
    # fuzz: metadata.yaml b'a: {b: {b: ...' 50000 deep (and 5000 nested lists) -> PyYAML's
    # RecursionError in vswt info, report and replay, at a depth that depended on the stack
    bag = _copy_bag(core_run, tmp_path, lambda d: d)
    (bag / 'metadata.yaml').write_bytes(text)
    messages = set()
    for depth in (0, 600):
        with pytest.raises(bagmod.BagError) as info:
            _at_stack_depth(depth, lambda: bagmod.read_bag_summary(bag))
        messages.add(str(info.value))
        with pytest.raises(bagmod.BagError) as info:
            _at_stack_depth(depth, lambda: replay_plan(replay_args(str(bag))))
        messages.add(str(info.value))
    (message,) = messages
    assert one_line(message) and 'nested deeper than 64 levels' in message, message
    assert 'metadata.yaml' in message and 'restore it or delete it' in message, message
    for command in ('info', 'report'):
        code, err = _main([command, str(bag)])
        assert code == 2 and one_line(err) and 'nested deeper than 64 levels' in err, err


@pytest.mark.parametrize('line, value, needles', [
    # fuzz: scenario: null -> TypeError from os.path.join in find_config
    ('scenario', 'null', ('scenario is null', 'give scenario')),
    # fuzz: horizon: null -> TypeError: '>=' not supported between 'float' and 'NoneType'
    ('horizon', 'null', ('horizon is null', 'give horizon')),
])
def test_a_required_campaign_key_given_as_null_is_a_config_error(tmp_path, line, value,
                                                                  needles):
    text = (CONFIG / 'campaigns' / 'smoke.yaml').read_text()
    old = next(ln for ln in text.splitlines() if ln.startswith(f'{line}:'))
    path = tmp_path / 'campaign.yaml'
    path.write_text(text.replace(old, f'{line}: {value}'))
    _refused(lambda: campaign_cases(path), str(path), *needles)


def test_an_optional_campaign_key_given_as_null_takes_its_default(tmp_path):
    text = (CONFIG / 'campaigns' / 'smoke.yaml').read_text()
    old = next(ln for ln in text.splitlines() if ln.startswith('transient:'))
    path = tmp_path / 'campaign.yaml'
    path.write_text(text.replace(old, 'transient: null'))
    assert {case.transient for case in campaign_cases(path)} == {10.0}


@pytest.mark.parametrize('wind, needles', [
    # fuzz: overrides: {wind: {'': null, null: null}} -> TypeError: '<' not supported
    # between 'NoneType' and 'str' (json.dumps(sort_keys=True) of the case's identity)
    ("\n    ? ''\n    : null\n    null: null", ('overrides.wind', 'None is not a string')),
    ('\n    a: 2001-12-14', ('overrides.wind.a', 'date is no parameter value')),
    ('\n    a: [[1.0]]', ('overrides.wind.a', "a parameter's list holds")),
])
def test_campaign_overrides_of_other_types_are_a_config_error(tmp_path, wind, needles):
    text = (CONFIG / 'campaigns' / 'dlc11.yaml').read_text()
    path = tmp_path / 'campaign.yaml'
    path.write_text(text.replace('  wind: {turbulence.duration: 720.0}', f'  wind:{wind}'))
    assert path.read_text() != text
    _refused(lambda: campaign_cases(path), str(path), *needles)


def test_tuning_cases_that_are_not_lists_are_a_config_error(tmp_path):
    # fuzz: cases.seeds: null in a tuning file -> TypeError: 'NoneType' object is not iterable
    text = (CONFIG / 'tuning' / 'qsmc.yaml').read_text()
    path = tmp_path / 'tuning.yaml'
    for line, value in (('seeds', 'null'), ('seeds', '3'), ('mean_speeds', 'null')):
        old = next(ln for ln in text.splitlines() if ln.strip().startswith(f'{line}:'))
        path.write_text(text.replace(old, f'  {line}: {value}'))
        _refused(lambda: tuning_cases(path), str(path), f'cases.{line} = ', 'must be a list')


def test_null_keys_beside_ros_parameters_are_one_line(tmp_path):
    # fuzz: b'pi:\n  ros__parameters: {...}\n  null: null\n  unknown: null\n' (a --params
    # file) -> sorted() of None and str keys (TypeError) in the section's key check
    path = tmp_path / 'pi.yaml'
    path.write_bytes(b'pi:\n  ros__parameters:\n    kp: 1.0\n  null: null\n  unknown: null\n')
    _refused(lambda: load_params_file(path), str(path), "unexpected key(s) ['None', 'unknown']",
             'ros__parameters')


def test_unknown_qos_keys_of_other_types_are_one_line():
    # the same sort in a bag's offered QoS profiles: {null: 1, x: 2} (replay warns, no crash)
    with pytest.raises(ValueError, match=r"unknown QoS keys \['None', 'x'\]"):
        bagmod.parse_qos_profiles_yaml('- {null: 1, x: 2}')


def test_a_qft_realisation_that_overflows_is_a_config_error(tmp_path):
    # the coefficients pass the normalisation but scipy's tf2ss overflows (1e300 * 1e300)
    path = tmp_path / 'qft.yaml'
    path.write_text('qft:\n  ros__parameters:\n    region2.numerator: [1.0e+300, 1.0, 1.0]\n'
                    '    region2.denominator: [1.0, 1.0e+300, 0.0]\n')
    _refused(lambda: prepare_run(tmp_path / 'run', scenario=str(CONFIG / 'scenarios' /
                                                              'region2.yaml'),
                                 controller='qft', extra_files=[str(path)], horizon=0.1),
             'region2.numerator', 'region2.denominator', 'scale them')


@pytest.mark.parametrize('reader, text, needle', [
    # fuzz: b"? '\n\n  '\n: null\n" (a campaign: the key is a line break) -> "unknown key(s)"
    # and the rest of the message on the next line
    (campaign_cases, b"? '\n\n  '\n: null\n", "unknown key(s) '\\n'"),
    (tuning_cases, b"? '\n\n  '\n: null\n", "unknown key(s) '\\n'"),
    (load_turbine, b"/**:\n  ros__parameters:\n    turbine:\n      ? 'a\n\n  b'\n      : 1.0\n",
     "unknown turbine parameter(s) 'a\\nb'"),
])
def test_a_key_with_a_line_break_is_named_on_one_line(tmp_path, reader, text, needle):
    path = tmp_path / 'file.yaml'
    path.write_bytes(text)
    _refused(lambda: reader(path), str(path), needle)


def test_names_with_a_line_break_in_campaign_and_tuning_entries_are_one_line(tmp_path):
    text = (CONFIG / 'campaigns' / 'smoke.yaml').read_text()
    path = tmp_path / 'campaign.yaml'
    path.write_text(text.replace('controllers: [rosco, qft]', 'controllers: [rosco, "a\\nb"]'))
    _refused(lambda: campaign_cases(path), "unknown controller(s) 'a\\nb'")
    path.write_text(text + 'wind_measurements: [true, "a\\nb"]\n')
    _refused(lambda: campaign_cases(path), "unknown 'a\\nb'")
    text = (CONFIG / 'tuning' / 'qsmc.yaml').read_text()
    path = tmp_path / 'tuning.yaml'
    old = next(ln for ln in text.splitlines() if ln.startswith('parameters:'))
    path.write_text(text.replace(old, 'parameters:\n  "a\\nb": {low: 1, high: 2}'))
    _refused(lambda: tuning_cases(path), "parameters.'a\\nb': not a numeric parameter")


def test_relative_file_paths_that_are_not_a_list_are_one_line(core_run, tmp_path):
    # fuzz: metadata.yaml's relative_file_paths turned into a number -> TypeError: 'int'
    # object is not iterable in vswt report
    bag = _copy_bag(core_run, tmp_path, lambda d: d)
    text = (bag / 'metadata.yaml').read_text()
    start = text.index('relative_file_paths:')
    end = text.index('\n', text.index('.mcap', start))
    (bag / 'metadata.yaml').write_text(text[:start] + 'relative_file_paths: 7' + text[end:])
    with pytest.raises(bagmod.BagError) as info:
        bagmod.read_bag_summary(bag)
    assert one_line(str(info.value)) and 'not a list of file names' in str(info.value)
