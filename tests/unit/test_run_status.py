"""A run is "completed" only with exit code 0 and its whole horizon done."""

import signal

import pytest

from vswt_bringup.children import Stopped, signal_name
from vswt_bringup.launch import run_status


def test_a_run_that_reached_its_horizon_is_completed():
    assert run_status(0, '', 600, 600) == (0, 'completed', '')


@pytest.mark.parametrize('done', [0, 1, 805, 59_999])
def test_a_run_that_ended_early_without_a_reason_is_never_completed(done):
    code, status, reason = run_status(0, '', done, 60_000)
    assert code == 1
    assert status.startswith('FAILED') and 'completed' not in status
    assert f'after {done} of 60000 steps' in reason


def test_unknown_steps_are_not_judged():
    """A part of a split run (--only without the clock) knows no step count."""
    assert run_status(0, '', None, 600) == (0, 'completed', '')


@pytest.mark.parametrize('code, message', [(143, 'clock stopped by SIGTERM'),
                                           (137, 'clock killed by SIGKILL'),
                                           (4, 'node(s) did not finish'), (3, '')])
def test_a_failed_run_keeps_its_code_and_reason(code, message):
    got, status, reason = run_status(code, message, 10, 600)
    assert got == code
    assert reason == (message or f'exit code {code}')
    assert status == f'FAILED ({reason})'


def test_stopped_exit_code_is_128_plus_the_signal():
    exc = Stopped(signal.SIGHUP)
    assert isinstance(exc, KeyboardInterrupt)
    assert exc.exit_code == 129
    assert signal_name(signal.SIGTERM) == 'SIGTERM' and signal_name(99) == 'signal 99'
