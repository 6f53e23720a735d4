"""A killed recorder: the run stops, and the bag is readable up to its last chunk."""

import json
import os
import signal
import time

import pytest
from helpers import scenario_copy, start_vswt

#: Steps on disk before the recorder is killed (the recorder flushes a chunk per simulated
#: second, 100 steps of the Region II scenario).
STEPS_BEFORE_KILL = 300
#: The clock's step timeout (wall s). After the kill the graph still finishes the steps
#: the clock gave it before the clock waits for the recorder; a busy machine can stall one
#: of those steps for seconds, and then the clock would blame that node instead.
STEP_TIMEOUT = 10.0


def _start_run(tmp_path, step_timeout):
    """Start a long Region II run (its own process group) in the background."""
    scenario = scenario_copy(tmp_path, clock={'horizon': 600.0, 'step_timeout': step_timeout})
    out = tmp_path / 'run'
    return start_vswt(['run', '--scenario', scenario, '--out', out, '--no-progress']), out


def recorded_clock_steps(bag_dir):
    """Count the ``/clock`` messages in the complete chunks of a bag being written (0 if none).

    Parameters
    ----------
    bag_dir : pathlib.Path
        The run's bag directory (it may not exist yet).

    Returns
    -------
    int
        ``/clock`` messages the file holds so far; one per step from step 0.
    """
    import vswt_bag as bag
    if not any(bag_dir.glob('*.mcap')):
        return 0
    try:
        summary = bag.read_bag_summary(bag_dir)
    except bag.BagError:          # not even the MCAP header written yet
        return 0
    clock = summary.topics.get('/clock')
    return clock.message_count if clock is not None else 0


def wait_for_recorded_steps(out, proc, steps, timeout=180.0, poll=0.2):
    """Wait until the run's bag holds ``steps`` steps on disk; return processes.json.

    Load-independent: it waits for the recorded data itself, however slowly the machine
    steps.

    Parameters
    ----------
    out : pathlib.Path
        The run directory (``--out``).
    proc : subprocess.Popen
        The ``vswt run`` process (it must still run).
    steps : int
        ``/clock`` messages that must be in the file's complete chunks.
    timeout : float
        Wall seconds before the test fails.
    poll : float
        Wall seconds between two looks at the file.

    Returns
    -------
    dict
        Node name -> process id of the run.
    """
    deadline = time.monotonic() + timeout
    seen = 0
    while time.monotonic() < deadline:
        assert proc.poll() is None, proc.communicate()
        seen = recorded_clock_steps(out / 'bag')
        if seen >= steps and (out / 'processes.json').exists():
            return json.loads((out / 'processes.json').read_text())
        time.sleep(poll)
    pytest.fail(f'the bag held {seen} of {steps} steps after {timeout:g} s')


def test_killed_recorder_leaves_a_readable_bag(tmp_path):
    from mcap.records import Message
    from mcap.stream_reader import StreamReader

    import vswt_bag as bag

    proc, out = _start_run(tmp_path, step_timeout=STEP_TIMEOUT)
    try:
        pids = wait_for_recorded_steps(out, proc, STEPS_BEFORE_KILL)
        os.kill(pids['recorder'], signal.SIGKILL)
        stdout, stderr = proc.communicate(timeout=STEP_TIMEOUT + 60)
    finally:
        if proc.poll() is None:
            os.killpg(proc.pid, signal.SIGKILL)
            proc.communicate()
    assert proc.returncode == 4, stdout + stderr
    assert "recorder 'recorder' did not record step" in stderr
    assert "node 'recorder' died (killed by SIGKILL)" in stderr
    last_step = json.loads((out / 'clock_stats.json').read_text())['steps'] - 1

    (mcap_file,) = (out / 'bag').glob('*.mcap')
    # the mcap library's non-seeking reader reads every complete chunk, then stops
    log_times = []
    with open(mcap_file, 'rb') as f:
        try:
            for record in StreamReader(f, skip_magic=False).records:
                if isinstance(record, Message):
                    log_times.append(record.log_time)
        except Exception:
            pass                  # the cut: the chunk being written when it was killed
    assert log_times, 'nothing readable'
    # at most about one simulated second (plus the recorder's window) is lost
    assert max(log_times) * 1e-9 >= last_step * 0.01 - 1.0 - 0.1 - 0.05

    summary = bag.read_bag_summary(out / 'bag')
    assert summary.truncated
    counts = {name: t.message_count for name, t in summary.topics.items()}
    # what was on disk before the kill is still there
    assert counts['/clock'] >= STEPS_BEFORE_KILL
