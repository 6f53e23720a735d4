"""Bare rclpy lockstep ring: N processes pass one stamped message around, nothing else.

The reference for the distributed graph: each member subscribes to ``/ring/h<i>`` and, on
each message, fills its own preallocated ``std_msgs/Header`` with the received stamp and
publishes it on ``/ring/h<i+1 mod N>``; member 0 starts round trip ``k + 1`` when round
trip ``k`` comes back. One round trip is one lockstep step of a graph whose critical path
has N hops. The members use vswt's own executor (:func:`vswt_common.executor.make_executor`,
``VSWT_EXECUTOR``), its spin loop and its step QoS unless told otherwise.

    python bench/ring.py --n 5 --steps 5000 [--qos step|volatile[:D]|transient_local[:D]]

prints one JSON line per repeat: {"n", "steps", "wall", "steps_per_second", ...}.
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import time

import proc as children_of_bench  # bench/proc.py: children die with the bench

HERE = os.path.dirname(os.path.abspath(__file__))


def qos_profile(kind: str):
    from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy

    from vswt_common import topics
    if kind == 'step':
        return topics.step_qos()
    name, _, depth = kind.partition(':')
    durability = {'volatile': DurabilityPolicy.VOLATILE,
                  'transient_local': DurabilityPolicy.TRANSIENT_LOCAL}.get(name)
    if durability is None or (depth and not depth.isdigit()):
        raise SystemExit(f'ring.py: unknown --qos {kind!r}; use step, volatile[:DEPTH] or '
                         f'transient_local[:DEPTH]')
    return QoSProfile(history=HistoryPolicy.KEEP_LAST,
                      depth=int(depth) if depth else topics.STEP_HISTORY_DEPTH,
                      reliability=ReliabilityPolicy.RELIABLE, durability=durability)


def member(index: int, n: int, steps: int, warmup: int, qos_kind: str, result: str) -> int:
    import rclpy
    from rclpy.node import Node
    from std_msgs.msg import Header

    from vswt_common.executor import make_executor, spin_loop_once

    rclpy.init()
    node = Node(f'ring{index}')
    qos = qos_profile(qos_kind)
    pub = node.create_publisher(Header, f'/ring/h{(index + 1) % n}', qos)
    out = Header()
    state = {'done': False, 'k': -1, 't0': None, 't1': None}
    total = warmup + steps

    def forward(msg):
        stamp = msg.stamp
        out.stamp.sec = stamp.sec
        out.stamp.nanosec = stamp.nanosec
        if index == 0:
            k = stamp.nanosec
            if k != state['k']:
                return            # a duplicate from a resend
            if k == warmup:
                state['t0'] = time.perf_counter()
            if k + 1 >= total:
                state['t1'] = time.perf_counter()
                out.stamp.sec = 1         # tells the others to stop
                pub.publish(out)
                state['done'] = True
                return
            state['k'] = k + 1
            out.stamp.nanosec = k + 1
        elif stamp.sec == 1:
            state['done'] = True
        pub.publish(out)

    sub = node.create_subscription(Header, f'/ring/h{index}', forward, qos)
    executor = make_executor([node])
    if index == 0:
        # every hop of the ring has both ends in the graph, then k = 0 goes round
        deadline = time.monotonic() + 60.0
        while time.monotonic() < deadline:
            executor.spin_once(timeout_sec=0.05)
            if all(node.count_publishers(f'/ring/h{j}') and node.count_subscribers(f'/ring/h{j}')
                   for j in range(n)) and pub.get_subscription_count() \
                    and sub.get_publisher_count():
                break
        time.sleep(0.5)
        state['k'] = 0
        out.stamp.nanosec = 0
        pub.publish(out)
        last = time.monotonic()
        seen = -1
    while not state['done'] and rclpy.ok():
        spin_loop_once(executor)
        if index == 0 and state['k'] < 5:       # a volatile start may lose k = 0..4: resend
            if state['k'] != seen:
                seen, last = state['k'], time.monotonic()
            elif time.monotonic() - last > 1.0:
                out.stamp.sec, out.stamp.nanosec = 0, state['k']
                pub.publish(out)
                last = time.monotonic()
    if index == 0:
        # let the stop token go round before leaving
        end = time.monotonic() + 0.5
        while time.monotonic() < end:
            executor.spin_once(timeout_sec=0.05)
        wall = state['t1'] - state['t0']
        with open(result, 'w', encoding='utf-8') as f:
            json.dump({'n': n, 'steps': steps - 1, 'wall': wall,
                       'steps_per_second': (steps - 1) / wall, 'qos': qos_kind,
                       'executor': os.environ.get('VSWT_EXECUTOR', 'events')}, f)
    node.destroy_node()
    rclpy.shutdown()
    return 0


def run_ring(n: int, steps: int, warmup: int = 300, qos: str = 'step', env: dict | None = None,
             timeout: float = 300.0) -> dict:
    """Start the N members on a reserved domain, wait, return member 0's figures."""
    import tempfile

    from vswt_bringup.launch import DomainReservation, ros_environment
    reservation = DomainReservation()
    try:
        base = dict(os.environ if env is None else env)
        penv = ros_environment(reservation.domain_id, base)
        with tempfile.TemporaryDirectory(prefix='vswt-ring-') as tmp:
            result = os.path.join(tmp, 'ring.json')
            procs = [children_of_bench.popen([sys.executable, os.path.abspath(__file__),
                                       '--member', str(i),
                                       '--n', str(n), '--steps', str(steps), '--warmup',
                                       str(warmup), '--qos', qos, '--result', result],
                                      env=penv, stdin=subprocess.DEVNULL)
                     for i in range(n)]
            try:
                procs[0].wait(timeout=timeout)
            finally:
                for p in procs[1:]:
                    try:
                        p.wait(timeout=5)
                    except subprocess.TimeoutExpired:
                        p.kill()
                        p.wait()
                if procs[0].poll() is None:
                    procs[0].kill()
                    procs[0].wait()
            with open(result, encoding='utf-8') as f:
                return json.load(f)
    finally:
        reservation.release()


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument('--n', type=int, default=5)
    ap.add_argument('--steps', type=int, default=5000)
    ap.add_argument('--warmup', type=int, default=300)
    ap.add_argument('--qos', default='step')
    ap.add_argument('--repeats', type=int, default=1)
    ap.add_argument('--member', type=int, default=None)
    ap.add_argument('--result', default='')
    a = ap.parse_args(argv)
    if a.member is not None:
        return member(a.member, a.n, a.steps, a.warmup, a.qos, a.result)
    for _ in range(a.repeats):
        print(json.dumps(run_ring(a.n, a.steps, a.warmup, a.qos)), flush=True)
    return 0


if __name__ == '__main__':
    raise SystemExit(main())
