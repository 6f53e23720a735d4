"""The chaos driver's own checks (tools/chaos.py) on bags and lines, without a graph."""

import sys
from pathlib import Path
from types import SimpleNamespace

import pytest

sys.path.insert(0, str(Path(__file__).resolve().parents[2] / 'tools'))
import chaos  # noqa: E402

PERIOD_NS = 10_000_000


def _fake_bag(monkeypatch, tmp_path, messages, truncated=False):
    """Return a run directory whose bag reader yields ``messages`` ((topic, step) pairs)."""
    import vswt_bag
    bag = tmp_path / 'run' / 'bag'
    bag.mkdir(parents=True)
    (bag / 'bag_0.mcap').write_bytes(b'')
    monkeypatch.setattr(vswt_bag, 'read_bag_summary',
                        lambda _d: SimpleNamespace(truncated=truncated))
    monkeypatch.setattr(vswt_bag, 'iter_messages', lambda _d: iter(
        [(t, 'x/msg/Y', k * PERIOD_NS, b'') for t, k in messages]))
    return tmp_path / 'run'


def _plan(kind='launcher', signal='SIGTERM', target=None):
    return chaos.Plan(1, 'region2-swtc', kind, target or kind, signal, 0.0)


def test_topics_of_the_run_end_and_events_are_not_step_topics(monkeypatch, tmp_path):
    """A run stopped by a signal records one /vswt/run_end: not a step topic (seed 1071)."""
    steps = [(t, k) for k in range(10) for t in ('/clock', '/command')]
    run = _fake_bag(monkeypatch, tmp_path, steps + [('/vswt/run_end', 9), ('/rosout', 3)])
    failures, complete = chaos.check_bag(run, _plan(), 800, PERIOD_NS,
                                         {'steps_completed': 10})
    assert failures == [] and complete == 10


@pytest.mark.parametrize('messages, summary, text', [
    ([('/clock', k) for k in (0, 1, 3)], None, 'steps not 0..2 once each'),
    ([('/clock', k) for k in (0, 1, 1)], None, '1 repeated'),
    ([('/clock', k) for k in range(5)], {'steps_completed': 7},
     'the summary says 7 steps completed'),
])
def test_a_gap_a_repeat_or_a_short_bag_fails(monkeypatch, tmp_path, messages, summary, text):
    run = _fake_bag(monkeypatch, tmp_path, messages)
    failures, _complete = chaos.check_bag(run, _plan(), 800, PERIOD_NS, summary)
    assert any(text in f for f in failures), failures


def test_a_truncated_bag_fails_unless_the_recorder_or_the_launcher_was_killed(
        monkeypatch, tmp_path):
    run = _fake_bag(monkeypatch, tmp_path, [('/clock', 0)], truncated=True)
    assert chaos.check_bag(run, _plan('node', 'SIGKILL', 'plant'), 800, PERIOD_NS, None)[0]
    assert not chaos.check_bag(run, _plan('recorder', 'SIGKILL'), 800, PERIOD_NS, None)[0]


def test_expected_words_name_the_process_and_what_happened():
    assert chaos.expected_words(_plan('node', 'SIGKILL', 'plant')) == \
        ["node 'plant' died (killed by SIGKILL)"]
    assert chaos.expected_words(_plan('node', 'SIGSTOP', 'swtc')) == \
        ['swtc is frozen (state T, stopped)']
    assert chaos.expected_words(_plan('launcher', 'SIGKILL')) is None
    assert chaos.end_bound_s(2.0, 3.0, 40.0) == chaos.FAULT_CONFIRM_S + 43.0
