"""How closely ``vswt replay --rate R`` follows its rate, seen by an independent subscriber.

tests/integration/test_replay.py checks only what load cannot break (the replay is never
faster than the rate); this prints the accuracy figures, which depend on the machine:

* the player's own account (``sim/wall`` of its last line);
* the slope of sim time against wall time of the ``/clock`` messages a separate process
  receives (least squares over the last three quarters, so that late discovery does not
  count), ideally R;
* the wall span of those messages over their sim span, ideally 1/R;
* the 1-minute load average before each repeat.

Each figure as min / median / max over ``--repeats``. One short table1 recording is made
first (or ``--run DIR`` is replayed).

    python bench/replay_pacing.py [--rate 1] [--horizon 3] [--repeats 3] [--run DIR]
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import subprocess
import sys
import tempfile

import proc as children_of_bench  # bench/proc.py: children die with the bench

HERE = os.path.dirname(os.path.abspath(__file__))
ROOT = os.path.dirname(HERE)
BIN = os.path.dirname(sys.executable)
sys.path.insert(0, HERE)

from graph import loadavg  # noqa: E402

LISTENER = r'''
import json, sys, time
import rclpy
from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy
from rosgraph_msgs.msg import Clock
from vswt_interfaces.msg import Wind
rclpy.init()
node = rclpy.create_node('pacing_listener')
qos = QoSProfile(depth=1000, reliability=ReliabilityPolicy.RELIABLE,
                 durability=DurabilityPolicy.VOLATILE)
clock = []
node.create_subscription(
    Clock, '/clock',
    lambda m: clock.append((time.monotonic(), m.clock.sec * 10**9 + m.clock.nanosec)), qos)
node.create_subscription(Wind, '/wind', lambda m: None, qos)   # what --wait-for-subscribers awaits
last, deadline = int(sys.argv[1]), time.monotonic() + float(sys.argv[2])
while not (clock and clock[-1][1] >= last) and time.monotonic() < deadline:
    rclpy.spin_once(node, timeout_sec=0.05)
print(json.dumps(clock), flush=True)
'''


def environment(domain_id: int) -> dict:
    """Return the environment: loopback discovery on ``domain_id``, Fast DDS, the ament index."""
    env = dict(os.environ)
    env.update(ROS_AUTOMATIC_DISCOVERY_RANGE='LOCALHOST', ROS_DOMAIN_ID=str(domain_id),
               RMW_IMPLEMENTATION=env.get('RMW_IMPLEMENTATION', 'rmw_fastrtps_cpp'),
               AMENT_PREFIX_PATH=env.get('AMENT_PREFIX_PATH', sys.prefix))
    env.pop('ROS_LOCALHOST_ONLY', None)
    return env


def record(horizon: float, out: str) -> str:
    """Record ``horizon`` seconds of the table1 scenario into ``out``; return ``out``."""
    proc = children_of_bench.run([os.path.join(BIN, 'vswt'), 'run', '--scenario',
                           os.path.join(ROOT, 'config', 'scenarios', 'table1.yaml'),
                           '--horizon', str(horizon), '--out', out, '--no-progress'],
                          capture_output=True, text=True, stdin=subprocess.DEVNULL)
    if proc.returncode != 0:
        raise SystemExit(f'replay_pacing: recording failed: {proc.stderr.strip()}')
    return out


def last_clock_ns(run: str) -> int:
    """Log time of the last /wind message of the run's bag (the replay's last /clock)."""
    import vswt_bag as bag
    return max(t for _, _, t, _ in bag.iter_messages(os.path.join(run, 'bag'), '/wind'))


def fit(samples: list[tuple[float, int]]) -> tuple[float, float]:
    """Least-squares slope of sim against wall seconds, and wall span / sim span.

    Parameters
    ----------
    samples : list of (float, int)
        ``(wall monotonic seconds, sim nanoseconds)`` of the received ``/clock``.

    Returns
    -------
    tuple of float
        The slope (sim s per wall s) and the wall span per sim span.
    """
    samples = samples[len(samples) // 4:]
    wall = [w for w, _ in samples]
    sim = [s * 1e-9 for _, s in samples]
    mw, ms = statistics.fmean(wall), statistics.fmean(sim)
    slope = sum((w - mw) * (s - ms) for w, s in zip(wall, sim, strict=False)) / \
        sum((w - mw) ** 2 for w in wall)
    return slope, (wall[-1] - wall[0]) / (sim[-1] - sim[0])


def once(run: str, rate: float, last_ns: int, timeout: float = 120.0) -> dict:
    """One replay of ``run`` at ``rate`` with a listener; its figures."""
    from vswt_bringup.launch import DomainReservation
    reservation = DomainReservation()
    try:
        env = environment(reservation.domain_id)
        load = loadavg()
        listener = children_of_bench.popen(
            [sys.executable, '-c', LISTENER, str(last_ns), str(timeout)], env=env,
            stdout=subprocess.PIPE, text=True, stdin=subprocess.DEVNULL)
        try:
            proc = children_of_bench.run([os.path.join(BIN, 'vswt'), 'replay', run, '--rate',
                                          str(rate),
                                   '--clock', '--topics', '/wind', '--wait-for-subscribers',
                                   '--delay', '2', '--domain-id', str(reservation.domain_id),
                                   '--no-progress'], env=env, capture_output=True, text=True,
                                  timeout=timeout, stdin=subprocess.DEVNULL)
            out, _ = listener.communicate(timeout=60)
        finally:
            if listener.poll() is None:
                listener.kill()
                listener.wait()
    finally:
        reservation.release()
    if proc.returncode != 0:
        raise SystemExit(f'replay_pacing: replay failed: {proc.stderr.strip()}')
    own = float(proc.stdout.rsplit('sim/wall ', 1)[1].split()[0])
    slope, span = fit(json.loads(out))
    return {'load': load, 'own_sim_per_wall': own, 'listener_slope': slope,
            'listener_wall_per_sim': span}


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split('\n\n')[0])
    parser.add_argument('--rate', type=float, default=1.0)
    parser.add_argument('--horizon', type=float, default=3.0, help='sim seconds recorded')
    parser.add_argument('--repeats', type=int, default=3)
    parser.add_argument('--run', help='replay this run directory instead of recording one')
    args = parser.parse_args(argv)
    with tempfile.TemporaryDirectory(prefix='vswt-pacing-') as tmp:
        run = args.run or record(args.horizon, os.path.join(tmp, 'run'))
        last_ns = last_clock_ns(run)
        results = []
        for i in range(args.repeats):
            r = once(run, args.rate, last_ns)
            results.append(r)
            print(f'repeat {i + 1}: load {r["load"]:.2f}  own sim/wall '
                  f'{r["own_sim_per_wall"]:.3f}  listener slope {r["listener_slope"]:.3f}  '
                  f'listener wall/sim {r["listener_wall_per_sim"]:.3f}', flush=True)
    print(f'rate {args.rate:g}, {args.repeats} repeats (min / median / max):')
    for key in ('own_sim_per_wall', 'listener_slope', 'listener_wall_per_sim'):
        values = [r[key] for r in results]
        print(f'  {key:22s} {min(values):.3f} / {statistics.median(values):.3f} / '
              f'{max(values):.3f}')
    return 0


if __name__ == '__main__':
    raise SystemExit(main())
