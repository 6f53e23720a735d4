"""The clock's account of the steps, without ROS: when the next step may start, who is late."""

import io

from vswt_bringup.clock_lockstep import (
    REOFFERED_STEPS,
    Move,
    StepLedger,
    late_publishers,
    parse_endpoints,
)
from vswt_bringup.progress_bar import BAR_WIDTH, ProgressBar, progress_line

TOPICS = [('/wind', 1), ('/rotor_speed', 1), ('/command', 1), ('/slow', 10)]


def _ledger(**kw):
    args = dict(n_steps=100, gate='/command', recorder='recorder', window=10,
                step_periods=TOPICS)
    args.update(kw)
    return StepLedger(**args)


def test_parse_endpoints_names_any_node_when_none_is_given():
    assert parse_endpoints(['/wind=plant', '/command', '/x=']) == [
        ('/wind', 'plant'), ('/command', '*'), ('/x', '*')]


def test_nothing_moves_before_step_0_or_before_the_gate_of_the_step():
    ledger = _ledger()
    assert ledger.next_move() is Move.WAIT          # nothing published
    ledger.step = 0
    ledger.recorded_upto(0)
    assert ledger.next_move() is Move.WAIT          # /command of step 0 not in
    assert ledger.gate_reached(0)
    assert ledger.next_move() is Move.NEXT


def test_the_start_up_steps_wait_for_the_recorder_then_the_window_opens():
    ledger = _ledger()
    ledger.step = REOFFERED_STEPS - 1               # step 1 out, its gate in
    ledger.gate_reached(REOFFERED_STEPS - 1)
    assert ledger.next_move() is Move.WAIT          # strict lockstep: step 1 not recorded
    ledger.recorded_upto(REOFFERED_STEPS - 1)
    assert ledger.next_move() is Move.NEXT
    ledger.step = 20                                # later: within the window of 10
    ledger.gate_reached(20)
    ledger.recorded_upto(10)
    assert ledger.next_move() is Move.WAIT          # step 21 needs 21 - 10 = 11 recorded
    assert ledger.recorded_upto(11)
    assert ledger.next_move() is Move.NEXT
    assert not ledger.recorded_upto(9)              # not news: held stays at 11
    assert ledger.recorded == 11


def test_a_gate_message_of_a_step_not_published_is_not_news():
    ledger = _ledger()
    ledger.step = 3
    assert not ledger.gate_reached(4)
    assert ledger.gate_reached(3) and not ledger.gate_reached(3)


def test_the_run_finishes_only_with_the_last_step_recorded_and_the_last_word():
    ledger = _ledger(n_steps=5, last_step_node='plant')
    ledger.step = 4
    ledger.gate_reached(4)
    ledger.recorded_upto(4)
    assert ledger.done() == 3                       # the plant's word on step 4 missing
    assert ledger.next_move() is Move.WAIT
    assert ledger.waits_for_last_word_only(4, ledger.missing_topics(4)) is False  # no status
    ledger.status = {t: 5 for t, _every in TOPICS}
    assert ledger.waits_for_last_word_only(4, ledger.missing_topics(4))
    ledger.last_step_said = True
    assert ledger.done() == 4 and ledger.next_move() is Move.FINISH


def test_a_fault_caps_the_completed_steps():
    ledger = _ledger()
    ledger.step = 30
    ledger.gate_reached(30)
    ledger.recorded_upto(30)
    ledger.fault_at(12)
    ledger.fault_at(20)                             # a later one does not move it
    assert ledger.done() == 11


def test_missing_topics_respects_every_n_steps_and_the_gate():
    ledger = _ledger()
    ledger.step = 5
    ledger.status = {'/wind': 6, '/rotor_speed': 5, '/command': 5, '/slow': 1}
    assert ledger.missing_topics(5) == ['/rotor_speed', '/command']   # /slow: not step 5
    assert '/slow' in ledger.missing_topics(10)


def test_the_stall_line_names_the_late_publisher_or_the_one_that_left():
    ledger = _ledger()
    ledger.step = 5
    for k in range(5):
        ledger.gate_reached(k)
    ledger.recorded_upto(4)
    ledger.status = {'/wind': 6, '/rotor_speed': 6, '/command': 5, '/slow': 1}
    line = ledger.stall_line(recorder_gone=False, publishers_now=lambda t: ['swtc'],
                             seen={}, period_ns=10_000_000, step_timeout_s=20.0)
    assert line.startswith("node(s) 'swtc' did not finish step 5 (t = 0.050 s) within 20 s")
    assert 'last completed step: 4' in line and "no /command (published by 'swtc')" in line
    gone = ledger.stall_line(recorder_gone=False, publishers_now=lambda t: [],
                             seen={'/command': {'mine'}}, period_ns=10_000_000,
                             step_timeout_s=20.0)
    assert "no node publishes /command any more (it was 'mine')" in gone
    rec = ledger.stall_line(recorder_gone=True, publishers_now=lambda t: ['swtc'], seen={},
                            period_ns=10_000_000, step_timeout_s=20.0)
    assert rec.startswith("recorder 'recorder' did not record step 5")


def test_late_publishers_skips_the_clock_and_lists_each_node_once():
    late, clause = late_publishers(['/clock', '/a', '/b'], lambda t: ['n1'], {})
    assert late == ['n1'] and clause == "no /a (published by 'n1'); no /b (published by 'n1')"


def test_progress_line_clips_its_bar():
    assert progress_line(2.0, 1.0, 1.0, 10.0).startswith('[' + '#' * BAR_WIDTH + ']')
    assert progress_line(-1.0, 0.0, 1.0, 10.0).startswith('[' + '-' * BAR_WIDTH + ']')
    assert progress_line(0.5, 5.0, 10.0, 1234.0).endswith('5.00/10.00 s sim     1234 steps/s')


def test_progress_bar_writes_nothing_before_its_start_or_when_disabled():
    out = io.StringIO()
    bar = ProgressBar(True, out)
    bar.show(0.5, 1.0, 2.0, 10)
    assert out.getvalue() == ''
    bar.start()
    bar.show(0.5, 1.0, 2.0, 10)
    bar.show(0.6, 1.2, 2.0, 12)                     # throttled: not a terminal, < 10 s
    assert out.getvalue().count('\n') == 1 and '1.00/2.00 s sim' in out.getvalue()
    bar.show(1.0, 2.0, 2.0, 20, force=True)
    assert out.getvalue().count('\n') == 2
    silent = io.StringIO()
    off = ProgressBar(False, silent)
    off.start()
    off.show(1.0, 2.0, 2.0, 20, force=True)
    off.end_line()
    assert silent.getvalue() == ''
