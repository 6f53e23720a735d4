"""``vswt replay`` / ``vswt report`` / ``vswt info`` on a recorded bag, end to end.

One short recording of the paper's SMO/NFDO case (table1: open loop, SMO and NFDO) is
shared by these tests and by test_readers.py. The observer re-run must reproduce the
recorded estimates bit for bit; ``--rate 1`` must never advance sim time faster than wall
time (seen by an independent subscriber; how close to the rate it gets is a figure of
``bench/replay_pacing.py``, not a test: it depends on the machine's load); bad input is
one line, exit code 2 and no traceback.
"""

import json
import os
import shutil
import signal
import subprocess
import sys
import time

import pytest
from helpers import BIN, ROOT, default_stop_signals, ros_env, run_cli, timed_payloads

N_STEPS = 150                    # 1.5 s at 0.01 s
ESTIMATES = ('/state_estimate', '/disturbance_estimate')
INPUTS = ('/rotor_speed', '/wind', '/command')
#: Exit code of bad input (docs/replay.md).
EXIT_BAD_INPUT = 2

@pytest.fixture
def domain():
    from vswt_bringup.launch import DomainReservation
    reservation = DomainReservation()
    yield reservation.domain_id
    reservation.release()


def one_line_error(proc, *needles):
    assert proc.returncode == EXIT_BAD_INPUT, proc.stdout + proc.stderr
    assert 'Traceback' not in proc.stdout + proc.stderr
    err = proc.stderr.strip()
    assert len(err.splitlines()) == 1, err
    for needle in needles:
        assert needle in err, err


# ----------------------------------------------------------------------------- re-run
def test_observer_rerun_reproduces_the_recorded_estimates(recorded, tmp_path):
    out = tmp_path / 'rerun'
    # what is checked is the values, not the pace: a loaded machine (the suite's own
    # workers beside it) must not fail it on the default 10 s a step
    proc = run_cli(['replay', recorded, '--rerun', 'smo,nfdo', '--out', out,
                    '--check-identical', '--no-progress', '--step-timeout', '60'])
    assert proc.returncode == 0, proc.stdout + proc.stderr
    assert 'Traceback' not in proc.stderr
    for topic in ESTIMATES:
        assert f'{topic}: {N_STEPS} of {N_STEPS} recorded messages reproduced bit for bit' \
            in proc.stdout, proc.stdout
    old, new = timed_payloads(recorded / 'bag'), timed_payloads(out / 'bag')
    for topic in ESTIMATES + INPUTS:
        assert len(old[topic]) == N_STEPS, topic
        assert new[topic] == old[topic], f'{topic}: re-run differs from the recording'
    assert not any(t.startswith('/truth/') for t in new)     # never fed ground truth
    summary = json.loads((out / 'summary.json').read_text())
    assert summary['exit_code'] == 0 and summary['steps'] == N_STEPS
    assert all(summary['comparison'][t]['reproduced'] for t in ESTIMATES)

    # the new estimates against the recorded ground truth (source bag found by itself)
    rep = run_cli(['report', out, '--out', tmp_path / 'report', '--no-plots'])
    assert rep.returncode == 0, rep.stdout + rep.stderr
    m = json.loads((tmp_path / 'report' / 'metrics.json').read_text())['metrics']
    orig = run_cli(['report', recorded, '--out', tmp_path / 'report0', '--no-plots'])
    assert orig.returncode == 0, orig.stderr
    m0 = json.loads((tmp_path / 'report0' / 'metrics.json').read_text())['metrics']
    assert m['state_estimation_matched_steps'] == N_STEPS
    assert m['rms_state_estimation_error'] == m0['rms_state_estimation_error']
    assert m['rms_disturbance_estimation_error'] == m0['rms_disturbance_estimation_error']
    assert m['state_estimate_max_abs_difference_from_truth_bag'] == 0.0
    assert m['disturbance_estimate_max_abs_difference_from_truth_bag'] == 0.0


def test_controller_rerun_of_a_composed_run_differs_only_by_padding(tmp_path):
    """Reproduce a composed run's commands but for the trailing alignment padding.

    The one exception: a composed run's samples (one process) lack the trailing alignment
    padding that samples between processes, as the re-run's, carry.
    """
    run = tmp_path / 'composed'
    proc = run_cli(['run', '--composed', '--horizon', N_STEPS * 0.01, '--out', run,
                    '--no-progress'])
    assert proc.returncode == 0, proc.stdout + proc.stderr
    out = tmp_path / 'rerun'
    proc = run_cli(['replay', run, '--rerun', 'swtc', '--out', out, '--check-identical',
                    '--no-progress'])
    assert proc.returncode == 0, proc.stdout + proc.stderr
    assert f'/command: {N_STEPS} of {N_STEPS} recorded messages reproduced' in proc.stdout
    old, new = timed_payloads(run / 'bag'), timed_payloads(out / 'bag')
    assert len(new['/command']) == len(old['/command']) == N_STEPS
    padded = 0
    for (t_old, x), (t_new, y) in zip(old['/command'], new['/command'], strict=False):
        assert t_old == t_new
        tail = y[len(x):]
        assert y.startswith(x) and len(tail) <= 3 and not any(tail)   # content identical
        padded += len(tail) > 0
    assert padded == N_STEPS        # 45 bytes in one process, 48 between processes
    cmp = json.loads((out / 'summary.json').read_text())['comparison']['/command']
    assert cmp['reproduced'] and cmp['padding_only'] == N_STEPS


# ----------------------------------------------------------------------------- timing
LISTENER = r'''
import json, sys, time
import rclpy
from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy
from rosgraph_msgs.msg import Clock
from vswt_interfaces.msg import Wind
rclpy.init()
node = rclpy.create_node('timing_listener')
qos = QoSProfile(depth=1000, reliability=ReliabilityPolicy.RELIABLE,
                 durability=DurabilityPolicy.VOLATILE)       # no history burst on matching
clock, wind = [], []
ns = lambda t: t.sec * 10**9 + t.nanosec
node.create_subscription(Clock, '/clock',
                         lambda m: clock.append((time.monotonic(), ns(m.clock))), qos)
node.create_subscription(Wind, '/wind', lambda m: wind.append(ns(m.header.stamp)), qos)
last, deadline = int(sys.argv[1]), time.monotonic() + float(sys.argv[2])
while not (clock and clock[-1][1] >= last) and time.monotonic() < deadline:
    rclpy.spin_once(node, timeout_sec=0.05)
end = time.monotonic() + 0.5
while not (wind and wind[-1] >= last) and time.monotonic() < end:
    rclpy.spin_once(node, timeout_sec=0.05)
print(json.dumps({'clock': clock, 'wind': wind}), flush=True)
'''


def test_rate_1_never_advances_sim_time_faster_than_wall_time(recorded, domain,
                                                              timeout=150.0):
    """Pacing, checked by bounds a busy machine cannot break: load only delays messages.

    The player publishes a message of sim time ``s`` no earlier than ``wall0 + (s - s0) /
    rate``, where ``wall0`` (the first message) comes after the ``--delay``; every time
    here is CLOCK_MONOTONIC, shared by the processes of this machine.
    """
    env = ros_env(domain)
    last = (N_STEPS - 1) * 10_000_000
    rate, delay = 1.0, 2.0
    listener = subprocess.Popen([sys.executable, '-c', LISTENER, str(last), str(timeout)],
                                env=env, stdout=subprocess.PIPE, text=True,
                                stdin=subprocess.DEVNULL)
    try:
        t_launch = time.monotonic()
        proc = subprocess.run([str(BIN / 'vswt'), 'replay', str(recorded), '--rate', str(rate),
                               '--clock', '--topics', '/wind', '--wait-for-subscribers',
                               '--delay', str(delay), '--domain-id', str(domain),
                               '--no-progress'],
                              env=env, cwd=ROOT, capture_output=True, text=True, timeout=timeout,
                              stdin=subprocess.DEVNULL)
        t_done = time.monotonic()
        assert proc.returncode == 0, proc.stdout + proc.stderr
        out, _ = listener.communicate(timeout=60)
    finally:
        if listener.poll() is None:
            listener.kill()
    # the player's own account: sim span / wall span, never above the rate (2 decimals)
    own = float(proc.stdout.rsplit('sim/wall ', 1)[1].split()[0])
    sim0, sim1 = (float(x) for x in
                  proc.stdout.rsplit('(sim ', 1)[1].split(' s)', 1)[0].split('..'))
    assert 0 < own <= rate + 0.005, proc.stdout
    # the whole replay took at least the delay and the sim span at that rate
    assert t_done - t_launch >= delay + (sim1 - sim0) / rate, (t_done - t_launch, proc.stdout)
    got = json.loads(out)
    # The replay waits for the subscriptions (--wait-for-subscribers sees the publisher's
    # side of each match) and then --delay 2 s for the listener's side; should discovery
    # still be late, the first samples are lost or come at once, so the fit takes the
    # later ones.
    expected = [k * 10_000_000 for k in range(N_STEPS)]
    stamps = [s for _, s in got['clock']]
    assert stamps and stamps[-1] == expected[-1]
    assert stamps == expected[expected.index(stamps[0]):]      # in order, none missing after
    assert got['wind'] == expected[expected.index(got['wind'][0]):]
    assert len(stamps) >= N_STEPS // 2, len(stamps)
    # every /clock the listener got came no earlier than its schedule allows
    early = [(w - t_launch, s * 1e-9) for w, s in got['clock']
             if w < t_launch + delay + (s * 1e-9 - sim0) / rate - 1e-3]
    assert not early, early[:5]


# ----------------------------------------------------------------------------- Ctrl-C
@pytest.mark.parametrize('sig', [signal.SIGINT, signal.SIGTERM, signal.SIGHUP],
                         ids=lambda s: s.name)
def test_ctrl_c_stops_a_replay_cleanly(recorded, domain, tmp_path, sig):
    err_path = tmp_path / 'stderr'
    with open(err_path, 'w') as err:
        proc = subprocess.Popen([str(BIN / 'vswt'), 'replay', str(recorded), '--loop',
                                 '--domain-id', str(domain), '--no-progress'],
                                env=ros_env(domain), cwd=ROOT, stdout=subprocess.PIPE,
                                stderr=err, text=True, stdin=subprocess.DEVNULL,
                                preexec_fn=default_stop_signals)
    try:
        deadline = time.monotonic() + 90
        while 'topic(s) of' not in err_path.read_text() and time.monotonic() < deadline:
            assert proc.poll() is None, err_path.read_text()
            time.sleep(0.1)
        time.sleep(1.0)
        proc.send_signal(sig)
        out, _ = proc.communicate(timeout=30)
    finally:
        if proc.poll() is None:
            proc.kill()
    err = err_path.read_text()
    assert proc.returncode == 128 + sig, err
    assert 'Traceback' not in err + out
    last = err.strip().splitlines()[-1]
    assert last.startswith(f'vswt replay: stopped by {sig.name} at t = '), err
    assert 'published' in out


# ---------------------------------------------------------------------------- bad input
@pytest.fixture
def bad_bags(tmp_path):
    (tmp_path / 'empty').mkdir()
    text = tmp_path / 'text.mcap'
    text.write_text('not an mcap file\n')
    return {'missing': (tmp_path / 'nope', 'does not exist'),
            'empty': (tmp_path / 'empty', 'neither metadata.yaml nor any .mcap'),
            'not_mcap': (text, 'not an MCAP file')}


@pytest.mark.parametrize('command', ['replay', 'report', 'info'])
@pytest.mark.parametrize('which', ['missing', 'empty', 'not_mcap'])
def test_bad_bags_are_one_line_errors(bad_bags, tmp_path, command, which):
    path, needle = bad_bags[which]
    extra = ['--out', tmp_path / 'r'] if command == 'report' else []
    one_line_error(run_cli([command, path, *extra], timeout=60), needle)


@pytest.mark.parametrize('flag', ['--topics', '--exclude'])
def test_unknown_topic_filter_is_a_one_line_error(recorded, flag):
    proc = run_cli(['replay', recorded, flag, '/no_such_topic'], timeout=60)
    one_line_error(proc, '/no_such_topic', 'is not in', '/rotor_speed')
    assert proc.returncode == 2


def _complete_chunk_messages(mcap_file):
    """Messages an independent sequential reader gets from a cut file before it fails."""
    from mcap.records import Message
    from mcap.stream_reader import StreamReader
    count = 0
    with open(mcap_file, 'rb') as f:
        try:
            for record in StreamReader(f).records:
                count += isinstance(record, Message)
        except Exception:      # the cut-off chunk
            pass
    return count


#: Uncompressed bytes per chunk of the truncated bag's source: the 150 recorded steps make
#: a dozen chunks whatever the recorder's own chunking (time-based) was on a loaded machine.
CHUNK_BYTES = 16 * 1024


def _rechunked(src, dst, chunk_size):
    """Write the messages of bag ``src`` to a new bag ``dst`` in chunks of ``chunk_size``."""
    import vswt_bag as bagmod
    summary = bagmod.read_bag_summary(src)
    schemas = bagmod.topic_schemas(src)
    with bagmod.BagWriter(dst, chunk_size=chunk_size, flush_interval_s=None) as w:
        for name, t in summary.topics.items():
            w.add_topic(name, t.type, schemas[name][1], t.offered_qos_profiles,
                        t.type_description_hash)
        for topic, _type, log_ns, data in bagmod.iter_messages(src, list(summary.topics)):
            w.write(topic, log_ns, data)
    return summary.message_count


def test_truncated_bag_is_read_up_to_its_last_complete_chunk(recorded, tmp_path, domain):
    from mcap.reader import make_reader
    src = tmp_path / 'src'
    total = _rechunked(recorded / 'bag', src, CHUNK_BYTES)
    (mcap_file,) = src.glob('*.mcap')
    with open(mcap_file, 'rb') as f:
        chunks = sorted(make_reader(f).get_summary().chunk_indexes,
                        key=lambda c: c.chunk_start_offset)
    assert len(chunks) >= 4, len(chunks)
    big = chunks[-2]             # a full chunk, with complete ones before it and one after
    cut = tmp_path / 'bag'
    cut.mkdir()
    shutil.copy(src / 'metadata.yaml', cut / 'metadata.yaml')
    (cut / mcap_file.name).write_bytes(
        mcap_file.read_bytes()[:big.chunk_start_offset + big.chunk_length // 2])
    expected = _complete_chunk_messages(cut / mcap_file.name)
    # the complete chunks hold some of the messages, the cut-off one and the last the rest
    assert 0 < expected < total, (expected, total)

    proc = run_cli(['info', cut, '--json'], timeout=60)
    assert proc.returncode == 0, proc.stderr
    assert 'Traceback' not in proc.stderr
    assert 'truncated' in proc.stderr and 1 <= len(proc.stderr.strip().splitlines()) <= 2
    data = json.loads(proc.stdout)
    assert data['truncated'] is True and data['message_count'] == expected
    text = run_cli(['info', cut], timeout=60)
    assert text.returncode == 0 and 'Status:            truncated' in text.stdout

    rep = run_cli(['report', cut, '--out', tmp_path / 'rep', '--region', '2', '--no-plots'],
                  timeout=60)
    assert rep.returncode == 0, rep.stderr
    assert 'warning' in rep.stderr and 'truncated' in rep.stderr
    assert json.loads((tmp_path / 'rep' / 'metrics.json').read_text())['truncated'] is True

    play = subprocess.run([str(BIN / 'vswt'), 'replay', str(cut), '--rate', '0',
                           '--domain-id', str(domain), '--no-progress'],
                          env=ros_env(domain), cwd=ROOT, capture_output=True, text=True,
                          timeout=90, stdin=subprocess.DEVNULL)
    assert play.returncode == 0, play.stderr
    assert 'warning: the bag is truncated' in play.stderr
    assert 'Traceback' not in play.stderr
    assert 'published' in play.stdout


# ----------------------------------------------------------------------- ROS-free report
def test_report_of_a_copied_bag_needs_no_ros(recorded, tmp_path):
    """The bag copied elsewhere (no run directory) and rclpy made unimportable."""
    copy = tmp_path / 'elsewhere' / 'bag'
    shutil.copytree(recorded / 'bag', copy)
    fake = tmp_path / 'no_ros'
    (fake / 'rclpy').mkdir(parents=True)
    (fake / 'rclpy' / '__init__.py').write_text('raise ImportError("no ROS on this machine")\n')
    env = {k: v for k, v in os.environ.items()
           if not k.startswith(('ROS_', 'AMENT_', 'RMW_'))}
    env['PYTHONPATH'] = str(fake)
    proc = subprocess.run([sys.executable, '-X', 'importtime', '-m', 'vswt_bringup.cli',
                           'report', str(copy), '--region', '2',
                           '--turbine', str(ROOT / 'config' / 'turbine.yaml')],
                          env=env, cwd=tmp_path, capture_output=True, text=True, timeout=120)
    assert proc.returncode == 0, proc.stderr[-3000:]
    assert not [ln for ln in proc.stderr.splitlines()
                if ln.startswith('import time:') and ln.split('|')[-1].strip()
                .split('.')[0] == 'rclpy']
    doc = json.loads((tmp_path / 'elsewhere' / 'bag-report' / 'metrics.json').read_text())
    recorded_summary = json.loads((recorded / 'summary.json').read_text())['metrics']
    assert doc['metrics']['steps'] == N_STEPS
    assert doc['metrics']['rms_tracking_error'] == pytest.approx(
        recorded_summary['rms_tracking_error'], rel=1e-12)
    assert doc['metrics']['mean_electrical_power'] == pytest.approx(
        recorded_summary['mean_electrical_power'], rel=1e-12)
    assert 'rms_state_estimation_error' in doc['metrics']
    assert set(doc['plots']) >= {'tracking.png', 'state_estimate.png',
                                 'disturbance_estimate.png'}
