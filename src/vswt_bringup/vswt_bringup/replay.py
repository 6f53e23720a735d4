"""``vswt replay BAG``: play a recorded bag back into a live graph, or re-run a node on it.

Playback (like ``ros2 bag play``): the recorded messages are republished on their topics,
in recorded (log-time) order, with the QoS their publishers offered, paced by their sim
time at ``--rate``. ``--clock`` publishes ``/clock`` from the recorded stamps (the bag's
own ``/clock`` is then not replayed). ``--rate 0`` (or ``--lockstep``) plays as fast as
the subscribers acknowledge: the DDS acknowledgements of every reliable sample, or, with
``--expect NODE ...``, the project's lockstep handshake, in which the player takes the
part of the clock and of the upstream nodes and waits for each node's outputs of the step
of every step.

Re-run: ``--rerun NODE[,NODE]`` starts fresh observer/controller nodes (``vswt-NODE``)
and a recorder on a private ROS domain, feeds the nodes the recorded control-side inputs
(``/rotor_speed``, ``/wind``, ``/command``, the estimates; never ``/truth/*``, never the
nodes' own outputs) in lockstep, records everything into a new run directory and
compares the new outputs with the recorded ones, message by message. With the recorded
parameters the outputs are reproduced bit for bit (see docs/replay.md for the one
exception). ``vswt report OUT`` then compares them with the recorded ground truth.

Everything that can be checked without ROS (the bag, the topic filters, the parameters)
is checked before rclpy is imported; bad input is one line and exit code 2.
"""

from __future__ import annotations

import os
import sys

import vswt_bag as bagmod

from .replay_plan import (
    CONTROL_INPUTS,
    EXIT_BAD_INPUT,
    HANDSHAKE_PREFIX,
    OBSERVER_OUTPUTS,
    RECORDER_NAME,
    WIND_TYPE,
    Plan,
    ReplayError,
    ReplayOptions,
    build_plan,
    detect_period_ns,
    finish,
    init_rclpy,
    make_player,
    older_wind_topics,
    print_notes,
    resolve_bag,
    select_topics,
    upgrade_wind_payload,
)
from .replay_rerun import compare_topics, comparison_lines, outputs_of, rerun, same_cdr

__all__ = ['CONTROL_INPUTS', 'EXIT_BAD_INPUT', 'HANDSHAKE_PREFIX', 'OBSERVER_OUTPUTS',
           'RECORDER_NAME', 'WIND_TYPE', 'Plan', 'ReplayError', 'ReplayOptions', 'build_plan',
           'compare_topics', 'comparison_lines', 'detect_period_ns', 'older_wind_topics', 'play',
           'rerun', 'resolve_bag', 'same_cdr', 'select_topics', 'upgrade_wind_payload']


def _ros_env(domain_id: int) -> None:
    from .supervisor import ros_environment
    os.environ.update(ros_environment(domain_id))


def play(options: ReplayOptions) -> int:
    """Play a bag back (``vswt replay``); return the exit code."""
    rerun_outputs = []
    for name in options.expect:
        rerun_outputs += list(outputs_of(name))
    plan = build_plan(options, rerun_outputs=rerun_outputs)
    if options.expect and options.loop:
        raise ReplayError('--loop cannot be combined with --expect (lockstep steps once)')
    print_notes(plan)
    domain = options.domain_id
    if domain is None:
        text = os.environ.get('ROS_DOMAIN_ID', '') or '0'
        if not text.isdigit():
            raise ReplayError(f'ROS_DOMAIN_ID={text!r} is not a number; set it to 0..232 or '
                              'pass --domain-id')
        domain = int(text)
    if not 0 <= domain <= 232:
        raise ReplayError(f'ROS domain {domain} is out of range; use 0..232')
    _ros_env(domain)
    live = _start_live(plan, options)
    rclpy = init_rclpy()
    player = None
    try:
        player = make_player(plan, options, expect=options.expect, live=live)
        mode = ('lockstep with ' + ', '.join(options.expect)) if options.expect else (
            'as fast as acknowledged' if options.rate == 0 else f'rate {options.rate:g}')
        print(f'vswt replay: {len(plan.types)} topic(s) of {plan.bag_dir} ({mode}, '
              f'ROS_DOMAIN_ID {domain})', file=sys.stderr, flush=True)
        result = player.play(plan.groups, loop=options.loop, delay=options.delay)
        player.end_run()             # lockstep: the run is over for the nodes, as the clock says
    finally:
        if player is not None:
            player.close()
        if rclpy.ok():
            rclpy.shutdown()
        if live is not None:
            live.close()
            s = live.stats()
            print(f'vswt replay: live view {s["url"]}: {s["streamed"]} messages streamed, '
                  f'{s["decimated"]} decimated at {s["rate_hz"]:g} Hz, {s["unwatched"]} with '
                  f'no client', file=sys.stderr, flush=True)
    return finish(result)


def _start_live(plan: Plan, options: ReplayOptions):
    """Return the live Foxglove view of the replayed topics (``--live``), or None."""
    if options.live_port is None:
        return None
    from . import live as livemod
    try:
        server = livemod.LiveServer(port=options.live_port, rate_hz=options.live_rate)
    except livemod.LiveError as exc:
        raise ReplayError(str(exc)) from None
    schemas = bagmod.topic_schemas(plan.bag_dir)
    for topic in plan.types:
        if topic in schemas:
            server.advertise(topic, *schemas[topic])
    print(f'vswt replay: live view on {server.url} (Foxglove: Open connection)',
          file=sys.stderr, flush=True)
    return server
