"""Fuzz of the command line: ``vswt`` through its main function, in-process.

Each input is an argument list for a subcommand, made from that subcommand's own options
(argparse's actions): values of the right kind, hostile values (NaN, huge, negative,
unicode, empty), unknown options, missing values, real and missing files, the bag of a
real run. ``vswt_bringup.cli.main`` must end in SystemExit 0, or 2 with one line on
stderr and no traceback -- or get to where it starts processes (:class:`readers.Ready`:
the ROS graph, a campaign's or a study's workers are never started). The working
directory is a scratch one, so default output directories land there.
"""

from __future__ import annotations

import argparse
import contextlib
import signal
from unittest import mock

from hypothesis import given
from hypothesis import strategies as st

from fuzz_readers import CONFIG, Ready, _core_ready, cli_parser, in_dir
from fuzzlib import EXAMPLES, FUZZ, HOSTILE_STRINGS, check_command

#: The subcommands fuzzed (rosco-tune runs ROSCO's tuning: minutes of scipy, left out).
COMMANDS = ('run', 'info', 'report', 'replay', 'campaign', 'tune', 'compare', 'table1')


def _ready(*_args, **_kwargs):
    raise Ready


#: Where each command would start processes or a long computation.
STARTS = ['vswt_bringup.launch.DomainReservation',            # run (graph), replay --rerun
          'vswt_bringup.replay.init_rclpy',                   # replay
          'vswt_bringup.replay_rerun.DomainReservation',  # replay --rerun
          'vswt_bringup.replay_rerun.init_rclpy',
          'vswt_bringup.commands.campaign.execute_campaign',   # campaign
          'vswt_bringup.compare_set.execute_campaign',         # compare --set
          'vswt_bringup.commands.compare.run_cases',           # compare
          'vswt_bringup.commands.table1.run_cases',            # table1
          'vswt_bringup.tune.run_study']                       # tune


@contextlib.contextmanager
def _nothing_starts():
    saved = {s: signal.getsignal(s) for s in (signal.SIGINT, signal.SIGTERM, signal.SIGHUP)}
    with contextlib.ExitStack() as stack:
        for target in STARTS:
            stack.enter_context(mock.patch(target, _ready))
        stack.enter_context(mock.patch('vswt_bringup.launch._run_core', _core_ready))
        try:
            yield
        finally:
            for s, handler in saved.items():
                signal.signal(s, handler)
            from vswt_bringup import children
            children.reset()


def _subparsers() -> dict[str, argparse.ArgumentParser]:
    parser = cli_parser()
    action = next(a for a in parser._actions if isinstance(a, argparse._SubParsersAction))
    return dict(action.choices)


SUBPARSERS = _subparsers()

NUMBERS = st.one_of(st.sampled_from(['0', '1', '-1', '0.5', '1e9', '1e309', 'nan', 'inf', '-inf',
                                     '2', '3', '65536', '232', '233', '99', '-0', '1e-9',
                                     '100000000000000000000']),
                    st.integers(-10 ** 6, 10 ** 6).map(str),
                    st.floats(allow_nan=True, allow_infinity=True).map(repr))


def _paths(run_dir):
    bag = run_dir / 'bag'
    return st.sampled_from([
        str(CONFIG / 'scenarios' / 'region2.yaml'), str(CONFIG / 'scenarios' / 'region3.yaml'),
        str(CONFIG / 'turbine.yaml'), str(CONFIG / 'campaigns' / 'smoke.yaml'),
        str(CONFIG / 'tuning' / 'qsmc.yaml'), str(CONFIG / 'variants' / 'corrected' / 'swtc.yaml'),
        str(CONFIG / 'scenarios' / 'through_rated.csv'), str(bag), str(run_dir),
        str(next(bag.glob('*.mcap'))), 'smoke', 'qsmc', 'missing.yaml', '/dev/null', '/etc',
        '/proc/self/mem', '', '-', 'out', 'runs/x', '/proc/x', '/dev/null/x', 'a' * 300,
        '\ufeffregion2.yaml', 'r\u00e9gion.yaml'])


def _value(action, paths):
    if action.choices:
        return st.one_of(st.sampled_from([str(c) for c in action.choices]),
                         st.sampled_from(['', 'x', '1']))
    if action.type in (int, float):
        return NUMBERS
    return st.one_of(paths, NUMBERS, st.sampled_from(HOSTILE_STRINGS),
                     st.sampled_from(['swtc', 'qsmc', 'smo', 'plant,wind', 'rosco',
                                      'external', '/wind', 'wind', 'vswt', 'a=1',
                                      '/clock /wind', '8.0', 'true', 'anemometer']))


@st.composite
def argv(draw, run_dir):
    """One ``vswt`` argument list."""
    paths = _paths(run_dir)
    command = draw(st.sampled_from(COMMANDS))
    parser = SUBPARSERS[command]
    out = [command]
    actions = [a for a in parser._actions if not isinstance(a, argparse._HelpAction)]
    positionals = [a for a in actions if not a.option_strings]
    optionals = [a for a in actions if a.option_strings]
    for action in positionals:
        if draw(st.integers(0, 9)) > 0 or action.nargs not in ('?', '*'):
            out.append(draw(_value(action, paths)))
    for action in draw(st.lists(st.sampled_from(optionals), max_size=5, unique_by=id)):
        flag = draw(st.sampled_from(action.option_strings))
        if action.nargs == 0:
            out.append(flag)
            continue
        if action.nargs in ('+', '*'):
            n = draw(st.integers(0 if action.nargs == '*' else 1, 3))
        elif action.nargs == '?':
            n = draw(st.integers(0, 1))
        else:
            n = 1
        items = [draw(_value(action, paths)) for _ in range(n)]
        if n == 1 and draw(st.integers(0, 4)) == 0:
            out.append(f'{flag}={items[0]}')
        else:
            out += [flag] + items
    noise = draw(st.sampled_from([None] * 8 + ['--nope', '-', '--', '-x', '--out', '-h',
                                               '\x00', '--ros-args']))
    if noise is not None:
        out.insert(draw(st.integers(1, len(out))), noise)
    if draw(st.integers(0, 9)) == 0:        # drop one argument
        del out[draw(st.integers(0, len(out) - 1))]
    return out


def _main(args):
    from vswt_bringup.cli import main
    with _nothing_starts():
        try:
            main(list(args))
        except Ready:
            return 0
    raise AssertionError('main returned without SystemExit')


@FUZZ
@given(data=st.data())
def test_cli_arguments(scratch, core_run, data):
    args = data.draw(argv(core_run))
    with in_dir(scratch / 'cwd'):
        check_command('cli', lambda: _main(args), f'vswt {args!r}')


def test_the_fuzz_covers_every_command():
    """Each fuzzed command exists in the parser, with options to draw from."""
    assert set(COMMANDS) <= set(SUBPARSERS)
    assert all(len(SUBPARSERS[c]._actions) > 1 for c in COMMANDS) and EXAMPLES >= 1
