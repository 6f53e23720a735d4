"""A killed recorder: the run stops, and the bag is readable up to its last chunk."""

import json
import os
import signal
import time

from test_node_death import _start_run, _wait_for_steps


def test_killed_recorder_leaves_a_readable_bag(tmp_path):
    from mcap.stream_reader import StreamReader
    from mcap.records import Message
    import sys
    from conftest import ROOT
    sys.path.insert(0, str(ROOT / 'src' / 'vswt_bringup'))
    from vswt_bringup import bag

    proc, out = _start_run(tmp_path)
    try:
        pids = _wait_for_steps(out, proc)
        time.sleep(2.0)           # a few simulated seconds into the run
        os.kill(pids['recorder'], signal.SIGKILL)
        stdout, stderr = proc.communicate(timeout=60)
    finally:
        if proc.poll() is None:
            proc.kill()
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
    assert counts['/clock'] > 100
