"""Fuzz of the bag readers: ``vswt info``, ``vswt report`` and ``vswt replay`` (up to play).

Each input is the bag of a real run (2 s in the core engine, written as a graph run
writes it) damaged: the .mcap truncated, bit-flipped, cut inside a record, a record with
a huge or zero declared length, an empty chunk inserted, a record dropped, another
schema or message encoding; metadata.yaml mutated like the config files, or missing.
Each command must succeed or exit 2 with one line on stderr; ``replay`` is followed to
its player: the bag checked, planned and every message to play read.
"""

from __future__ import annotations

import argparse

import yaml
from hypothesis import given
from hypothesis import strategies as st

import vswt_bag as bagmod
from vswt_bringup.commands import info, report
from vswt_bringup.replay import ReplayError
from vswt_common.config import ConfigError

from fuzz_readers import replay_args, replay_plan
from fuzzlib import FUZZ, check_command, check_outcome, damaged_mcap, hostile_yaml, reset_dir


@st.composite
def damaged_bag(draw, files: dict[str, bytes]):
    """File name -> bytes (None: the file is missing) of a damaged copy of the bag."""
    mcap = next(n for n in files if n.endswith('.mcap'))
    out = dict(files)
    what = draw(st.sampled_from(['mcap'] * 6 + ['metadata', 'both', 'missing']))
    if what in ('mcap', 'both'):
        out[mcap] = draw(damaged_mcap(files[mcap]))
    if what in ('metadata', 'both'):
        text = files['metadata.yaml']
        out['metadata.yaml'] = draw(hostile_yaml(yaml.safe_load(text), text))
    if what == 'missing':
        out[draw(st.sampled_from(sorted(files)))] = None
    return out


def _write_bag(scratch, files):
    bag = reset_dir(scratch / 'bag')
    for name, data in files.items():
        if data is not None:
            (bag / name).write_bytes(data)
    return bag


def _what(files, original):
    parts = []
    for name, data in files.items():
        if data is None:
            parts.append(f'{name}: missing')
        elif data != original[name]:
            diff = next((i for i, (a, b) in enumerate(zip(data, original[name],
                                                          strict=False)) if a != b),
                        min(len(data), len(original[name])))
            parts.append(f'{name}: {len(data)} bytes (original {len(original[name])}), first '
                         f'difference at {diff}: {data[max(0, diff - 16):diff + 48]!r}')
    return 'damaged bag: ' + '; '.join(parts)


def _target(bag, form):
    """Return the BAG argument: the directory, or the .mcap file in it."""
    if form == 'mcap':
        found = sorted(bag.glob('*.mcap'))
        if found:
            return str(found[0])
    return str(bag)



@FUZZ
@given(data=st.data(), form=st.sampled_from(['dir', 'dir', 'mcap']),
       as_json=st.booleans(), sort=st.sampled_from(['name', 'type', 'count']))
def test_info_of_damaged_bags(scratch, bag_files, data, form, as_json, sort):
    files = data.draw(damaged_bag(bag_files))
    bag = _write_bag(scratch, files)
    args = argparse.Namespace(bag=_target(bag, form), json=as_json, sort=sort)
    check_command('bag: vswt info', lambda: info.run(args), _what(files, bag_files))


@FUZZ
@given(data=st.data(), form=st.sampled_from(['dir', 'dir', 'mcap']),
       region=st.sampled_from([None, 2, 3]))
def test_report_of_damaged_bags(scratch, bag_files, data, form, region):
    files = data.draw(damaged_bag(bag_files))
    bag = _write_bag(scratch, files)
    args = argparse.Namespace(bag=_target(bag, form), out=str(scratch / 'report'),
                              region=region, transient=0.5, truth=None, turbine=None,
                              no_plots=True, json=True)
    check_command('bag: vswt report', lambda: report.run(args), _what(files, bag_files))


@FUZZ
@given(data=st.data(), form=st.sampled_from(['dir', 'dir', 'mcap']),
       extra=st.sampled_from([(), ('--clock',), ('--start-offset', '1'),
                              ('--duration', '0.5'), ('--expect', 'smo'),
                              ('--topics', '/wind', '/clock'), ('-e', 'wind')]))
def test_replay_of_damaged_bags(scratch, bag_files, data, form, extra):
    files = data.draw(damaged_bag(bag_files))
    bag = _write_bag(scratch, files)
    args = replay_args(_target(bag, form), *extra)
    check_outcome('bag: vswt replay', lambda: replay_plan(args),
                  (ReplayError, bagmod.BagError, ConfigError), _what(files, bag_files))


def test_the_undamaged_bag_is_read(scratch, bag_files):
    """The fuzz starts from a bag that every reader accepts, with messages to replay."""
    bag = _write_bag(scratch, dict(bag_files))
    assert replay_plan(replay_args(str(bag))) > 100
    summary = bagmod.read_bag_summary(bag)
    assert not summary.truncated and summary.message_count > 100
