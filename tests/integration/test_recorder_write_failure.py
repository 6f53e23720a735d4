"""A recorder that cannot write mid-run is a recorder fault: one line, a readable bag.

The whole ``vswt run`` process tree runs under a file size limit (RLIMIT_FSIZE, what
``ulimit -f`` sets; no privilege needed). Python ignores SIGXFSZ, so a write past the limit
fails with EFBIG, as a write to a full disk fails with ENOSPC: the same ``OSError`` path of
the bag writer (ENOSPC itself is covered by tests/unit/test_bag.py). The bag's file reaches
the limit after a few simulated seconds; every other file of the run (logs, Fast DDS
shared-memory segments of ~0.55 MB) stays below it.
"""

import json
import os
import re
import resource
import signal

import pytest
import yaml
from helpers import scenario_copy, start_vswt

#: File size limit of the run's processes (bytes). Uncompressed, the Region II bag grows by
#: ~110 kB per simulated second: it hits this after ~9 s (~900 steps).
FILE_SIZE_LIMIT = 1 << 20
#: Steps the recorder may lag behind the graph (the clock's recorder_window).
RECORDER_WINDOW = 10
#: Exit code of a run stopped by a fault (the clock's EXIT_FAULT).
EXIT_FAULT = 3
def _limit_file_size():
    resource.setrlimit(resource.RLIMIT_FSIZE, (FILE_SIZE_LIMIT, FILE_SIZE_LIMIT))
    signal.signal(signal.SIGXFSZ, signal.SIG_IGN)


def _start_limited_run(tmp_path):
    scenario = scenario_copy(tmp_path, clock={'horizon': 600.0,
                                              'recorder_window': RECORDER_WINDOW},
                             sections={'recorder': {'compression': 'none'}})
    out = tmp_path / 'run'
    return start_vswt(['run', '--scenario', scenario, '--out', out, '--no-progress'],
                      preexec_fn=_limit_file_size), out


def _step_of(topic, log_time_ns, period_ns):
    assert log_time_ns % period_ns == 0, (topic, log_time_ns)
    return log_time_ns // period_ns


def test_a_full_bag_file_stops_the_run_with_one_line_and_keeps_what_was_flushed(
        tmp_path, timeout=240.0):
    from rosbags.highlevel import AnyReader

    import vswt_bag as bag
    from vswt_common import topics

    proc, out = _start_limited_run(tmp_path)
    try:
        stdout, stderr = proc.communicate(timeout=timeout)
    finally:
        if proc.poll() is None:
            os.killpg(proc.pid, signal.SIGKILL)
            proc.communicate()
    assert proc.returncode == EXIT_FAULT, stdout + stderr
    assert 'Traceback' not in stderr

    # one line names the file, the cause and its errno, what the bag keeps and the fix
    mcap_path = out / 'bag' / 'bag_0.mcap'
    clock = [ln for ln in stderr.splitlines() if ln.startswith('vswt-clock:')]
    assert len(clock) == 1, stderr
    m = re.fullmatch(
        rf'vswt-clock: recorder failed at step (\d+): cannot write {re.escape(str(mcap_path))}: '
        r'File too large \(errno 27\); the bag keeps the (\d+) messages written before '
        rf'\(({"|".join(bag.BagWriteError.ENDINGS.values())}), (with|without) metadata.yaml\); '
        r'raise the file size limit \(ulimit -f\) or record a shorter run', clock[0])
    assert m, clock[0]
    fault_step, kept, ending, metadata = int(m[1]), int(m[2]), m[3], m[4]
    # the recorder said the same, once, and ended with its own exit code
    recorder_log = (out / 'logs' / 'recorder.log').read_text()
    assert recorder_log.count('vswt-recorder: cannot write') == 1, recorder_log
    assert 'Traceback' not in recorder_log
    assert clock[0].split(': ', 2)[2] in recorder_log
    # the launcher's line: the cause (the clock's word, whichever process ended first)
    # and the last completed step
    last_step = json.loads((out / 'clock_stats.json').read_text())['steps'] - 1
    launcher = [ln for ln in stderr.splitlines() if ln.startswith('vswt run:')]
    assert len(launcher) == 1, stderr
    assert launcher[0] == (f'vswt run: {clock[0].split(": ", 1)[1]}; the run stopped after '
                           f'step {last_step} (t = {last_step * 0.01:.3f} s)'), launcher
    # every process of the run is gone
    for pid in json.loads((out / 'processes.json').read_text()).values():
        with pytest.raises(ProcessLookupError):
            os.kill(pid, 0)

    # the bag: below the limit, and what it says it keeps is what every reader reads
    assert mcap_path.stat().st_size <= FILE_SIZE_LIMIT
    summary = bag.read_bag_summary(out / 'bag')
    assert summary.message_count == kept > 0
    assert summary.truncated is (ending.startswith('cut'))
    assert summary.has_metadata_yaml is (metadata == 'with')
    if metadata == 'with':
        info = yaml.safe_load((out / 'bag' / 'metadata.yaml').read_text())
        assert info['rosbag2_bagfile_information']['message_count'] == kept
    if ending in ('finished', 'finished with a chunk index only'):
        with AnyReader([out / 'bag']) as reader:          # an indexed file
            assert sum(1 for _ in reader.messages()) == kept
    messages = list(bag.iter_messages(out / 'bag'))
    assert len(messages) == kept

    # consistency. The file is a prefix of what the recorder received, and the clock
    # publishes step k only after the recorder has recorded every message of step
    # k - recorder_window; so if the bag holds /clock of steps 0..K, it holds every
    # step message (wind, rotor speed, command, plant state) of steps 0..K -
    # recorder_window, each once, and none of a step after K + recorder_window.
    launch = yaml.safe_load((out / 'launch.yaml').read_text())
    assert set(launch['recorder']['ros__parameters']['step_topics']) == {
        topics.CLOCK, topics.WIND, topics.ROTOR_SPEED, topics.COMMAND, topics.PLANT_STATE,
        topics.TRUE_WIND}
    window = RECORDER_WINDOW
    clock_times = [t for topic, _, t, _ in messages if topic == topics.CLOCK]
    period_ns = clock_times[1] - clock_times[0]
    step_topics = (topics.CLOCK, topics.WIND, topics.ROTOR_SPEED, topics.COMMAND,
                   topics.PLANT_STATE, topics.TRUE_WIND)
    steps = {}
    others = set()
    for topic, _, log_time, _data in messages:
        if topic in step_topics:
            steps.setdefault(topic, []).append(_step_of(topic, log_time, period_ns))
        else:
            others.add(topic)
    # besides the step topics, only the run's own rare messages and logs
    assert others <= {topics.EVENTS, topics.RUN_END, '/rosout', '/parameter_events'}, others
    clock_steps = steps[topics.CLOCK]
    last = clock_steps[-1]
    assert clock_steps == list(range(last + 1))
    assert last > 300          # several simulated seconds before the limit
    assert last <= fault_step
    complete = set(range(last - window + 1))
    for topic in (topics.WIND, topics.ROTOR_SPEED, topics.COMMAND, topics.PLANT_STATE,
                  topics.TRUE_WIND):
        got = steps[topic]
        assert len(got) == len(set(got)), f'{topic}: a step recorded twice'
        assert complete <= set(got), f'{topic}: steps {sorted(complete - set(got))[:5]} missing'
        assert max(got) <= last + window, topic
    # the clock stopped within the recorder's window of the failed step: it had started
    # step S >= fault_step only once the recorder held every message of S - window
    assert last <= fault_step
    assert fault_step - window <= last_step < fault_step
