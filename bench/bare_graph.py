"""A bare rclpy graph of the same topology as vswt's Region II graph, with no vswt code.

The same processes, publishers, subscribers and message types: ``clock`` publishes
``/clock`` and waits for ``/command``; ``wind`` answers ``/clock`` with ``/wind``;
``plant`` answers ``/wind`` with ``/rotor_speed`` and ``/truth/plant_state`` once it has
the ``/command`` of the step before; ``swtc`` answers ``/rotor_speed`` with ``/command``;
``recorder`` subscribes (raw) to all five. Each node publishes its outputs when its inputs
of the step are in, matched by stamp; nothing is computed, nothing written. Publishers
reliable, transient-local, depth 100, subscriptions reliable, volatile, depth 100 (vswt's
QoS), rclpy's EventsExecutor turned by ``spin_once``. Like vswt's clock it offers
``/clock`` of steps 0 and 1 again when the start makes no progress for 1 s (a volatile
reader loses what was written before its match completed); wind and swtc answer every
input, the plant answers a repeated ``/wind``. Deliveries per step: 10.

    python bench/bare_graph.py --steps 5000 [--repeats 3]
"""

from __future__ import annotations

import argparse
import json
import os
import shutil
import subprocess
import sys
import tempfile
import time

import proc as children_of_bench  # bench/proc.py: children die with the bench

#: node -> (its subscriptions, its publications); /clock and /command: the clock's.
TOPOLOGY = {
    'clock': (['/command'], ['/clock']),
    'wind': (['/clock'], ['/wind']),
    'plant': (['/wind', '/command'], ['/rotor_speed', '/truth/plant_state']),
    'swtc': (['/rotor_speed'], ['/command']),
    'recorder': (['/clock', '/wind', '/rotor_speed', '/truth/plant_state', '/command'], []),
}

#: Deliveries per step: one per (topic, subscription) pair.
DELIVERIES = sum(len(subs) for subs, _pubs in TOPOLOGY.values())

PERIOD_NS = 10_000_000


def _types():
    from rosgraph_msgs.msg import Clock

    from vswt_interfaces.msg import Command, PlantState, RotorSpeed, Wind
    return {'/clock': Clock, '/wind': Wind, '/rotor_speed': RotorSpeed,
            '/truth/plant_state': PlantState, '/command': Command}


def member(role: str, steps: int, result: str) -> int:
    """Run one node of the bare graph until ``steps`` steps are done (the clock times them)."""
    import rclpy
    from rclpy.experimental import EventsExecutor
    from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy

    rclpy.init()
    node = rclpy.create_node(f'bare_{role}')
    pub_qos = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=100,
                         reliability=ReliabilityPolicy.RELIABLE,
                         durability=DurabilityPolicy.TRANSIENT_LOCAL)
    sub_qos = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=100,
                         reliability=ReliabilityPolicy.RELIABLE,
                         durability=DurabilityPolicy.VOLATILE)
    types = _types()
    subs_of, pubs_of = TOPOLOGY[role]
    pubs = {t: node.create_publisher(types[t], t, pub_qos) for t in pubs_of}
    msgs = {t: types[t]() for t in pubs_of}
    state = {'k': 0, 'done': False, 'wind': {}, 'cmd': -1, 't0': None, 't1': None}

    def stamp_of(msg):
        s = msg.clock if hasattr(msg, 'clock') else msg.header.stamp
        return s.sec * 1_000_000_000 + s.nanosec

    def out(topic, ns):
        m = msgs[topic]
        s = m.clock if topic == '/clock' else m.header.stamp
        s.sec, s.nanosec = divmod(ns, 1_000_000_000)
        pubs[topic].publish(m)

    def plant_try():
        k = state['k']
        for j in [j for j in state['wind'] if j < k]:   # a repeated start step: again
            del state['wind'][j]
            out('/rotor_speed', j * PERIOD_NS)
            out('/truth/plant_state', j * PERIOD_NS)
        if k in state['wind'] and state['cmd'] >= k - 1:
            del state['wind'][k]
            out('/rotor_speed', k * PERIOD_NS)
            out('/truth/plant_state', k * PERIOD_NS)
            state['k'] = k + 1

    def on(topic):
        def cb(msg):
            ns = stamp_of(msg)
            if role == 'wind':
                out('/wind', ns)
            elif role == 'swtc':
                out('/command', ns)
            elif role == 'plant':
                if topic == '/wind':
                    state['wind'][ns // PERIOD_NS] = msg
                else:
                    state['cmd'] = max(state['cmd'], ns // PERIOD_NS)
                plant_try()
            elif role == 'clock':
                k = ns // PERIOD_NS
                if k != state['k']:
                    return
                if k + 1 >= steps:
                    state['t1'] = time.perf_counter()
                    state['done'] = True
                    return
                state['k'] = k + 1
                out('/clock', (k + 1) * PERIOD_NS)
            if role != 'clock' and ns // PERIOD_NS + 1 >= steps:
                state['done'] = True
        return cb

    subs = {t: node.create_subscription(types[t], t, on(t), sub_qos, raw=(role == 'recorder'))
            for t in subs_of}
    executor = EventsExecutor()
    executor.add_node(node)
    if role == 'clock':
        deadline = time.monotonic() + 60.0
        while time.monotonic() < deadline:
            executor.spin_once(timeout_sec=0.05)
            ready = all(node.count_subscribers(t) >= sum(t in s for s, _p in TOPOLOGY.values())
                        and node.count_publishers(t) >= 1 for t in types)
            if ready and pubs['/clock'].get_subscription_count() >= 2 \
                    and subs['/command'].get_publisher_count() >= 1:
                break
        time.sleep(1.0)                 # let every match complete on both sides
        state['t0'] = time.perf_counter()
        out('/clock', 0)
        last = time.monotonic()
        seen = 0
    while not state['done'] and rclpy.ok():
        executor.spin_once(timeout_sec=0.1)
        if role == 'clock':
            if state['k'] != seen:
                seen, last = state['k'], time.monotonic()
            elif state['k'] <= 1 and time.monotonic() - last > 1.0:
                for j in range(state['k'] + 1):   # a start-up sample lost: offer again
                    out('/clock', j * PERIOD_NS)
                last = time.monotonic()
            elif time.monotonic() - last > 30.0:
                break
    if role == 'clock':
        done = state['k'] + 1 if state['t1'] else state['k']
        wall = (state['t1'] or time.perf_counter()) - state['t0']
        with open(result, 'w', encoding='utf-8') as f:
            json.dump({'steps': done, 'wall_s': wall, 'steps_per_second': done / wall,
                       'rc': 0 if done >= steps else 1}, f)
    else:
        time.sleep(0.5)               # the last samples reach their readers
    node.destroy_node()
    rclpy.try_shutdown()
    return 0


def run_bare(steps: int, env: dict | None = None) -> dict:
    """Start the five processes (own ROS domain), return the clock's figures."""
    sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
    from vswt_bringup.launch import DomainReservation, ros_environment
    reservation = DomainReservation()
    penv = ros_environment(reservation.domain_id, env)
    tmp = tempfile.mkdtemp(prefix='vswt-bare-')
    result = os.path.join(tmp, 'clock.json')
    procs = []
    try:
        for role in ('recorder', 'wind', 'plant', 'swtc', 'clock'):
            procs.append(children_of_bench.popen(
                [sys.executable, os.path.abspath(__file__), '--member', role, '--steps',
                 str(steps), '--result', result], env=penv, stdin=subprocess.DEVNULL,
                stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL))
        procs[-1].wait(timeout=max(300.0, steps * 0.05))
    finally:
        for p in procs:
            if p.poll() is None:
                p.terminate()
        for p in procs:
            try:
                p.wait(timeout=5)
            except subprocess.TimeoutExpired:
                p.kill()
                p.wait()
        reservation.release()
    try:
        with open(result, encoding='utf-8') as f:
            return json.load(f)
    finally:
        shutil.rmtree(tmp, ignore_errors=True)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument('--steps', type=int, default=5000)
    ap.add_argument('--repeats', type=int, default=1)
    ap.add_argument('--member', default=None, help=argparse.SUPPRESS)
    ap.add_argument('--result', default=None, help=argparse.SUPPRESS)
    a = ap.parse_args(argv)
    if a.member:
        return member(a.member, a.steps, a.result)
    for _ in range(a.repeats):
        r = run_bare(a.steps)
        print(f'bare graph, {DELIVERIES} deliveries/step: {r["steps_per_second"]:.0f} steps/s '
              f'({r["steps"]} steps in {r["wall_s"]:.2f} s)', flush=True)
    return 0


if __name__ == '__main__':
    raise SystemExit(main())
