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

import json
import math
import os
import re
import signal
import subprocess
import sys
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Iterator

import vswt_bag as bagmod
from vswt_common import topics
from vswt_common.config import ConfigError
from vswt_common.exit_codes import ExitCode

from . import children

HANDSHAKE_PREFIX = '/vswt/'
#: Control-side topics a re-run node may read (the measurement, the wind, the commands
#: and the estimates): never ground truth.
CONTROL_INPUTS = (topics.ROTOR_SPEED, topics.WIND, topics.COMMAND, topics.STATE_ESTIMATE,
                  topics.DISTURBANCE_ESTIMATE)
OBSERVER_OUTPUTS = {'smo': (topics.STATE_ESTIMATE,), 'nfdo': (topics.DISTURBANCE_ESTIMATE,)}
RECORDER_NAME = 'recorder'
EXIT_BAD_INPUT = ExitCode.BAD_INPUT


class ReplayError(Exception):
    """Bad input for a replay: one line naming the problem and the fix."""


# ------------------------------------------------------------------------------- planning
@dataclass
class Plan:
    """What to play: the topics (from the bag), the time window and the clock."""

    bag_dir: Path
    summary: 'bagmod.BagSummary'
    types: dict[str, str]
    offers: dict[str, list]
    clock: str | None = None           # None, 'stamps', 'hz'
    clock_hz: float = 0.0
    clock_offers: list = field(default_factory=list)
    start_ns: int = 0
    end_ns: int | None = None          # exclusive
    period_ns: int | None = None
    warnings: list[str] = field(default_factory=list)
    notes: list[str] = field(default_factory=list)

    def groups(self) -> Iterator[tuple[int, list]]:
        """``(log_ns, [(topic, cdr), ...])`` per log time in the window, in recorded order.

        A bag recorded before ``Wind.hub_wind_speed`` existed has its Wind payloads
        brought to today's layout (:func:`upgrade_wind_payload`).
        """
        old_wind = older_wind_topics(self.bag_dir)
        cur_t, cur = None, []
        for topic, _type, log_ns, data in bagmod.iter_messages(self.bag_dir, list(self.types)):
            if log_ns < self.start_ns:
                continue
            if self.end_ns is not None and log_ns >= self.end_ns:
                break
            if topic in old_wind:
                data = upgrade_wind_payload(data)
            if log_ns != cur_t:
                if cur:
                    yield cur_t, cur
                cur_t, cur = log_ns, []
            cur.append((topic, data))
        if cur:
            yield cur_t, cur


#: The message type whose layout grew a field (``hub_wind_speed``, after ``wind_speed``).
WIND_TYPE = 'vswt_interfaces/msg/Wind'


def older_wind_topics(bag_dir) -> set[str]:
    """Topics of ``bag_dir`` whose stored Wind definition has no ``hub_wind_speed``."""
    return {topic for topic, (name, text) in bagmod.topic_schemas(bag_dir).items()
            if name == WIND_TYPE and not re.search(r'^\s*float64\s+hub_wind_speed\b', text,
                                                   re.MULTILINE)}


def upgrade_wind_payload(data: bytes) -> bytes:
    """Return a Wind payload of the older layout (header, wind_speed) in today's layout.

    The older bags were recorded when the plant felt the hub point's wind, so the hub
    field is ``wind_speed`` itself: its 8 bytes appended (the float64 ends the CDR body
    on an 8-byte boundary, so no padding sits between or after them).
    """
    if len(data) < 12 or (len(data) - 4) % 8:
        return data                 # not the layout written by the recorder: as stored
    return bytes(data) + bytes(data[-8:])


def resolve_bag(path: str) -> Path:
    """Return the bag path of ``path`` (see :func:`vswt_bag.resolve_bag_arg`)."""
    return bagmod.resolve_bag_arg(path)


def _match_any(patterns: list[str], name: str) -> bool:
    return any(re.search(p, name) for p in patterns)


def select_topics(summary, *, include=None, exclude=(), regex='', exclude_regex='',
                  clock=False, rerun_outputs=(), rerun=False) -> tuple[list[str], list[str]]:
    """Return the topics to replay (with messages) and notes; raises ReplayError on a bad filter.

    ``include`` (``--topics``) and ``exclude`` must name topics of the bag. The lockstep
    handshake topics (``/vswt/...``) are replayed only when named in ``include``; with
    ``clock`` the bag's ``/clock`` is not replayed; a re-run replays the control-side
    inputs only, and never the re-run nodes' outputs or ground truth.
    """
    names = sorted(summary.topics)
    listing = ', '.join(names) or '(none)'
    for flag, given in (('--topics', include or []), ('--exclude', exclude or [])):
        for t in given:
            if t not in summary.topics:
                raise ReplayError(f'{flag}: topic {t} is not in {summary.path} (its topics: '
                                  f'{listing})')
    for flag, pattern in (('--regex', regex), ('--exclude-regex', exclude_regex)):
        if pattern:
            try:
                re.compile(pattern)
            except re.error as exc:
                raise ReplayError(f'{flag} {pattern!r} is not a valid regular expression '
                                  f'({exc})') from None
    notes = []
    if include:
        chosen = list(dict.fromkeys(include))
        if rerun:
            bad = [t for t in chosen if t.startswith(topics.GROUND_TRUTH_PREFIX)
                   or t not in CONTROL_INPUTS]
            if bad:
                raise ReplayError(f'--topics {" ".join(bad)}: a re-run feeds the nodes only '
                                  f'the control-side inputs ({", ".join(CONTROL_INPUTS)})')
    elif rerun:
        chosen = [t for t in CONTROL_INPUTS if t in summary.topics]
    else:
        chosen = [t for t in names if not t.startswith(HANDSHAKE_PREFIX)]
    if regex:
        chosen = [t for t in chosen if re.search(regex, t)]
        if not chosen:
            raise ReplayError(f'--regex {regex!r} matches no topic of {summary.path} (its '
                              f'topics: {listing})')
    chosen = [t for t in chosen if t not in set(exclude or ())]
    if exclude_regex:
        chosen = [t for t in chosen if not re.search(exclude_regex, t)]
    if clock and topics.CLOCK in chosen:
        chosen.remove(topics.CLOCK)
        notes.append('/clock is published by the player (--clock), not replayed from the bag')
    outs = [t for t in chosen if t in rerun_outputs]
    if outs:
        chosen = [t for t in chosen if t not in outs]
        notes.append(f'not replaying {", ".join(outs)}: the node(s) stepped here publish it')
    empty = [t for t in chosen if summary.topics[t].message_count == 0]
    chosen = [t for t in chosen if summary.topics[t].message_count > 0]
    if empty and include:
        notes.append(f'{", ".join(empty)}: no messages in the bag')
    return chosen, notes


def detect_period_ns(bag_dir: Path, summary, limit: int = 200) -> int | None:
    """Return the step of the recorded grid.

    The median difference of the first distinct log times of a step topic (/clock, else
    /rotor_speed, ...).
    """
    for topic in (topics.CLOCK, topics.ROTOR_SPEED, topics.WIND, topics.COMMAND,
                  topics.PLANT_STATE):
        t = summary.topics.get(topic)
        if t is None or t.message_count < 2:
            continue
        stamps = []
        for _topic, _type, log_ns, _data in bagmod.iter_messages(bag_dir, [topic]):
            if not stamps or log_ns != stamps[-1]:
                stamps.append(log_ns)
            if len(stamps) >= limit:
                break
        diffs = sorted(b - a for a, b in zip(stamps, stamps[1:]) if b > a)
        if diffs:
            return diffs[len(diffs) // 2]
    return None


def build_plan(args, rerun_outputs=()) -> Plan:
    """Check the bag and the filters and decide what to play (ROS-free)."""
    bag_dir = resolve_bag(args.bag)
    summary = bagmod.read_bag_summary(bag_dir)
    warnings = []
    if summary.truncated:
        warnings.append('the bag is truncated; replaying the messages of its complete chunks '
                        f'({summary.message_count}): ' + '; '.join(summary.notes[:1]))
    rerun = bool(getattr(args, 'rerun', None))
    clock_mode = None
    if args.clock is not None or rerun or args.expect:
        clock_mode = 'hz' if (args.clock or 0) > 0 and not (rerun or args.expect) else 'stamps'
    chosen, notes = select_topics(summary, include=args.topics, exclude=args.exclude,
                                  regex=args.regex, exclude_regex=args.exclude_regex,
                                  clock=clock_mode is not None, rerun_outputs=rerun_outputs,
                                  rerun=rerun)
    if not chosen:
        raise ReplayError(f'nothing to replay: no selected topic of {bag_dir} has messages')
    for name, value in (('--start-offset', args.start_offset), ('--duration', args.duration),
                        ('--delay', args.delay), ('--rate', args.rate)):
        if value is not None and (not math.isfinite(value) or value < 0):
            raise ReplayError(f'{name} {value:g} is invalid; give a finite value >= 0')
    if args.duration is not None and args.duration == 0:
        raise ReplayError('--duration 0 plays nothing; give a positive duration')
    begin = summary.start_ns or 0
    start = begin + int(round(args.start_offset * 1e9))
    end = start + int(round(args.duration * 1e9)) if args.duration is not None else None
    if summary.end_ns is not None and start > summary.end_ns:
        raise ReplayError(f'--start-offset {args.start_offset:g} s is past the end of the bag '
                          f'({(summary.end_ns - begin) * 1e-9:.3f} s long)')
    clock_offers = []
    if topics.CLOCK in summary.topics:
        try:
            clock_offers = bagmod.parse_qos_profiles_yaml(
                summary.topics[topics.CLOCK].offered_qos_profiles)
        except ValueError:
            clock_offers = []
    offers = {}
    for t in chosen:
        try:
            offers[t] = bagmod.parse_qos_profiles_yaml(summary.topics[t].offered_qos_profiles)
        except ValueError as exc:
            warnings.append(f'{t}: recorded QoS unreadable ({exc}); offering the default')
            offers[t] = []
    plan = Plan(bag_dir=bag_dir, summary=summary,
                types={t: summary.topics[t].type for t in chosen}, offers=offers,
                clock=clock_mode, clock_hz=float(args.clock or 0.0), clock_offers=clock_offers,
                start_ns=start, end_ns=end, warnings=warnings, notes=notes)
    for t, typ in plan.types.items():
        if not typ:
            raise ReplayError(f'{t} has no message type in the bag; exclude it with '
                              f'--exclude {t}')
    if rerun or args.expect:
        plan.period_ns = detect_period_ns(bag_dir, summary)
        if not plan.period_ns:
            raise ReplayError(f'{bag_dir} has no step topic (/clock, /rotor_speed, ...) to '
                              'take the step period from; lockstep needs one')
    return plan


# -------------------------------------------------------------------------- comparison
def same_cdr(x: bytes, y: bytes) -> bool:
    """Tell whether two payloads are equal, or equal up to trailing alignment padding.

    The padding: the <= 3 zero bytes that Fast DDS adds to a sample sent between processes (and not
    to one delivered within a process).
    """
    if x == y:
        return True
    short, long_ = sorted((x, y), key=len)
    tail = long_[len(short):]
    return long_.startswith(short) and len(tail) <= 3 and not any(tail)


def compare_topics(new_bag, old_bag, names, end_ns=None) -> dict:
    """Per topic: how many recorded messages the new bag reproduces, by log time.

    ``identical`` counts equal bytes, ``padding_only`` those equal up to trailing alignment
    padding, ``different`` the others; ``missing`` recorded messages (before ``end_ns``)
    the new bag lacks and ``extra`` new ones the recording lacks.
    """
    def load(path):
        out: dict[str, dict[int, list[bytes]]] = {n: {} for n in names}
        for topic, _t, log_ns, data in bagmod.iter_messages(path, list(names)):
            if end_ns is None or log_ns < end_ns:
                out[topic].setdefault(log_ns, []).append(data)
        return out

    new, old = load(new_bag), load(old_bag)
    result = {}
    for name in names:
        a, b = new[name], old[name]
        r = {'recorded': sum(len(v) for v in b.values()),
             'rerun': sum(len(v) for v in a.values()),
             'identical': 0, 'padding_only': 0, 'different': 0, 'missing': 0, 'extra': 0,
             'first_difference_s': None}
        for stamp in sorted(set(a) | set(b)):
            xs, ys = a.get(stamp, []), b.get(stamp, [])
            for x, y in zip(xs, ys):
                if x == y:
                    r['identical'] += 1
                elif same_cdr(x, y):
                    r['padding_only'] += 1
                else:
                    r['different'] += 1
                    if r['first_difference_s'] is None:
                        r['first_difference_s'] = stamp * 1e-9
            r['missing'] += max(0, len(ys) - len(xs))
            r['extra'] += max(0, len(xs) - len(ys))
        r['reproduced'] = (r['different'] == 0 and r['missing'] == 0 and r['extra'] == 0
                           and r['recorded'] > 0)
        result[name] = r
    return result


def comparison_lines(cmp: dict) -> list[str]:
    """Return the comparison of re-run and recorded payloads as text lines."""
    lines = []
    for name, r in cmp.items():
        if r['reproduced']:
            how = 'bit for bit' if r['padding_only'] == 0 else (
                f'({r["identical"]} bit for bit, {r["padding_only"]} equal but for the trailing '
                'alignment padding a sample delivered within one process lacks)')
            lines.append(f'  {name}: {r["identical"] + r["padding_only"]} of {r["recorded"]} '
                         f'recorded messages reproduced {how}')
        else:
            first = (f', first difference at t = {r["first_difference_s"]:.3f} s'
                     if r['first_difference_s'] is not None else '')
            lines.append(f'  {name}: DIFFERS from the recording: {r["different"]} different, '
                         f'{r["missing"]} missing, {r["extra"]} extra of {r["recorded"]} '
                         f'recorded{first}')
    return lines


# --------------------------------------------------------------------------- ROS set-up
def _ros_env(domain_id: int) -> None:
    from .launch import ros_environment
    os.environ.update(ros_environment(domain_id))


def _init_rclpy():
    import rclpy
    from rclpy.signals import SignalHandlerOptions
    rclpy.init(args=['vswt-replay'], signal_handler_options=SignalHandlerOptions.NO)
    return rclpy


def _player(plan: Plan, args, *, expect=(), expect_topics=(), recorder='', watch=None,
            live=None):
    from .replay_node import Player
    try:
        return Player(plan.types, plan.offers, clock=plan.clock, clock_hz=plan.clock_hz,
                      clock_offers=plan.clock_offers, rate=args.rate, expect=expect,
                      expect_topics=expect_topics, live=live,
                      recorder=recorder, period_ns=plan.period_ns,
                      step_timeout=args.step_timeout, discovery_timeout=args.discovery_timeout,
                      wait_for_subscribers=args.wait_for_subscribers,
                      progress=not args.no_progress,
                      span_ns=(plan.start_ns, plan.end_ns if plan.end_ns is not None
                               else (plan.summary.end_ns or 0)), watch=watch)
    except (ImportError, AttributeError, ValueError) as exc:
        raise ReplayError(f'cannot create the publishers: {exc}; install the message '
                          'packages of the bag or exclude their topics') from None


# ---------------------------------------------------------------------------- playback
def _print_notes(plan: Plan) -> None:
    for note in plan.notes:
        print(f'vswt replay: {note}', file=sys.stderr)
    for w in plan.warnings:
        print(f'vswt replay: warning: {w}', file=sys.stderr)


def play(args) -> int:
    """Play a bag back (``vswt replay``); return the exit code."""
    rerun_outputs = []
    for name in args.expect:
        rerun_outputs += list(_outputs_of(name))
    plan = build_plan(args, rerun_outputs=rerun_outputs)
    if args.expect and args.loop:
        raise ReplayError('--loop cannot be combined with --expect (lockstep steps once)')
    _print_notes(plan)
    domain = args.domain_id
    if domain is None:
        text = os.environ.get('ROS_DOMAIN_ID', '') or '0'
        if not text.isdigit():
            raise ReplayError(f'ROS_DOMAIN_ID={text!r} is not a number; set it to 0..232 or '
                              'pass --domain-id')
        domain = int(text)
    if not 0 <= domain <= 232:
        raise ReplayError(f'ROS domain {domain} is out of range; use 0..232')
    _ros_env(domain)
    live = _start_live(plan, args)
    rclpy = _init_rclpy()
    player = None
    try:
        player = _player(plan, args, expect=args.expect, live=live)
        mode = ('lockstep with ' + ', '.join(args.expect)) if args.expect else (
            'as fast as acknowledged' if args.rate == 0 else f'rate {args.rate:g}')
        print(f'vswt replay: {len(plan.types)} topic(s) of {plan.bag_dir} ({mode}, '
              f'ROS_DOMAIN_ID {domain})', file=sys.stderr, flush=True)
        result = player.play(plan.groups, loop=args.loop, delay=args.delay)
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
    return _finish(result, args)


def _start_live(plan: Plan, args):
    """Return the live Foxglove view of the replayed topics (``--live``), or None."""
    if not getattr(args, 'live', False):
        return None
    from . import live as livemod
    try:
        server = livemod.LiveServer(port=args.live_port, rate_hz=args.live_rate)
    except livemod.LiveError as exc:
        raise ReplayError(str(exc)) from None
    schemas = bagmod.topic_schemas(plan.bag_dir)
    for topic in plan.types:
        if topic in schemas:
            server.advertise(topic, *schemas[topic])
    print(f'vswt replay: live view on {server.url} (Foxglove: Open connection)',
          file=sys.stderr, flush=True)
    return server


def _finish(result, args, extra_lines=()) -> int:
    if result.exit_code != 0:
        print(f'vswt replay: {result.message}', file=sys.stderr, flush=True)
    if result.steps:
        span = ((result.last_ns or 0) - (result.first_ns or 0)) * 1e-9
        rate = result.steps / result.wall_time if result.wall_time > 0 else 0.0
        print(f'vswt replay: published {result.messages} messages in {result.steps} steps '
              f'(sim {(result.first_ns or 0) * 1e-9:.3f}..{(result.last_ns or 0) * 1e-9:.3f} s) '
              f'in {result.wall_time:.2f} s wall: {rate:.0f} steps/s'
              + (f', sim/wall {span / result.wall_time:.2f}' if result.wall_time > 0 and span > 0
                 else ''))
    for line in extra_lines:
        print(line)
    return result.exit_code


# ------------------------------------------------------------------------------ re-run
def _outputs_of(name: str) -> tuple[str, ...]:
    from vswt_common import schemas
    if name in OBSERVER_OUTPUTS:
        return OBSERVER_OUTPUTS[name]
    if name in schemas.CONTROLLERS:
        return (topics.COMMAND,)
    return ()


def _rerun_nodes(text: str) -> list[str]:
    from vswt_common import schemas

    from .launch import NODE_CLASSES
    names = [n for n in re.split(r'[,\s]+', text.strip()) if n]
    known = [n for n in list(schemas.OBSERVERS) + list(schemas.CONTROLLERS) if n in NODE_CLASSES]
    if not names:
        raise ReplayError('--rerun needs a node name, e.g. --rerun smo')
    for n in names:
        if n not in known:
            raise ReplayError(f'--rerun {n}: not an observer or controller node; choose '
                              f'from {", ".join(known)}')
    if sum(1 for n in names if _outputs_of(n) == (topics.COMMAND,)) > 1:
        raise ReplayError('--rerun: at most one controller (they all publish /command)')
    return list(dict.fromkeys(names))


def _run_dir_summary(bag_dir: Path) -> dict:
    from vswt_analysis.report import read_run_summary
    return read_run_summary(bag_dir)


def _find_file(given: str | None, recorded: str | None, what: str, flag: str,
               fallback: str | None = None) -> str:
    from .launch import find_config
    for candidate in (given, recorded):
        if candidate:
            if os.path.isfile(candidate):
                return os.path.abspath(candidate)
            if candidate is given:
                raise ReplayError(f'{flag} {given}: no such file')
    if fallback:
        try:
            return find_config(fallback)
        except ConfigError:
            pass
    raise ReplayError(f'no {what} for the re-run: the bag\'s run directory names none (or it '
                      f'was moved); pass {flag} FILE')


def _complete_steps(plan: Plan) -> list:
    """Return every step of the window.

    A truncated bag may end in a step whose inputs are only partly there: it is dropped (with a
    warning).
    """
    steps = list(plan.groups())
    wanted = set().union(*({t for t, _ in msgs} for _, msgs in steps)) if steps else set()
    dropped = 0
    while steps and {t for t, _ in steps[-1][1]} != wanted:
        steps.pop()
        dropped += 1
    if dropped:
        print(f'vswt replay: warning: dropped the last {dropped} step(s): they lack some of '
              f'the inputs (truncated bag)', file=sys.stderr)
    if not steps:
        raise ReplayError('no step of the bag holds all of its inputs')
    return steps


def _recorded_parameter_files(bag_dir: Path, recorded: dict) -> list[str]:
    """Return the parameter files of the recorded run after its scenario.

    The extra files its summary names (a re-run's summary: the files it was run with), if they still
    exist, and its launch.yaml (the launcher's overrides).
    """
    from vswt_analysis.report import run_dir_of
    files = []
    named = [*(recorded.get('extra_files') or []), *(recorded.get('recorded_params_files') or []),
             *(recorded.get('params_files') or [])]
    for f in dict.fromkeys(named):
        if not os.path.isfile(f):
            raise ReplayError(f'the recorded run used the parameter file {f}, which is gone; '
                              'restore it or pass the parameters with --params-file')
        files.append(os.path.abspath(f))
    rd = run_dir_of(bag_dir)
    if rd is not None and (rd / 'launch.yaml').is_file():
        files.append(str((rd / 'launch.yaml').resolve()))
    return files


def rerun(args) -> int:
    """Re-run nodes on the recorded inputs (``vswt replay --rerun``); return the exit code."""
    from vswt_common.config import load_params_file, params_from_data
    from vswt_common.lockstep import NodeSetup, period_to_ns

    from . import launch

    nodes = _rerun_nodes(args.rerun)
    if args.start_offset:
        raise ReplayError('--start-offset cannot be combined with --rerun: a re-run starts '
                          'at the first step, where the node\'s initial state belongs')
    if args.loop:
        raise ReplayError('--loop cannot be combined with --rerun')
    if args.clock is not None and args.clock > 0:
        raise ReplayError('--clock HZ cannot be combined with --rerun: a re-run publishes '
                          '/clock at every recorded step')
    outputs = [t for n in nodes for t in _outputs_of(n)]
    plan = build_plan(args, rerun_outputs=outputs)
    first = next(plan.groups(), None)
    if first is None:
        raise ReplayError(f'no input messages to re-run on in {plan.bag_dir}')
    if first[0] % plan.period_ns or first[0] // plan.period_ns != 0:
        raise ReplayError(f'the bag\'s inputs start at t = {first[0] * 1e-9:.3f} s, not at '
                          'step 0; a re-run needs the bag of a whole run')
    _print_notes(plan)

    recorded = _run_dir_summary(plan.bag_dir)
    turbine_file = _find_file(args.turbine, recorded.get('turbine_file'), 'turbine file',
                              '--turbine', fallback='turbine.yaml')
    scenario_file = _find_file(args.scenario, recorded.get('scenario_file'), 'scenario',
                               '--scenario')
    extra = [os.path.abspath(p) for p in (args.params_file or [])]
    for p in extra:
        if not os.path.isfile(p):
            raise ReplayError(f'--params-file {p}: no such file')
    # The recorded run's own parameter files, in the order vswt run gave them: the scenario's
    # extra files and the launcher's overrides (launch.yaml: e.g. `/** uncertainty` of a
    # table1 case); the re-run's --params-file files come after them and win.
    recorded_files = _recorded_parameter_files(plan.bag_dir, recorded)
    out = args.out or os.path.join('runs', f'rerun-{"-".join(nodes)}-'
                                           f'{time.strftime("%Y%m%d-%H%M%S")}')
    out = os.path.abspath(out)
    bag_out = os.path.join(out, 'bag')
    required = list(dict.fromkeys([topics.CLOCK] + list(plan.types) + outputs))
    launch_params = {
        RECORDER_NAME: {'ros__parameters': {
            'bag_dir': bag_out, 'topics': required, 'step_topics': required}},
    }
    launch_file = os.path.join(out, 'launch.yaml')
    node_files = [turbine_file, scenario_file] + recorded_files + extra
    recorder_files = [turbine_file, scenario_file]
    launch_pf = params_from_data(launch_params, launch_file)
    loaded = {f: load_params_file(f) for f in node_files}
    setups = {n: NodeSetup(n, [loaded[f] for f in node_files] + [launch_pf]) for n in nodes}
    setups[RECORDER_NAME] = NodeSetup(RECORDER_NAME,
                                      [loaded[f] for f in recorder_files] + [launch_pf])
    for n in nodes + [RECORDER_NAME]:
        cp = setups[n].values['control_period']
        if period_to_ns(cp) != plan.period_ns:
            raise ReplayError(f'{n}: control_period {cp:g} s does not match the bag\'s step '
                              f'{plan.period_ns * 1e-9:g} s; pass the scenario of the recorded '
                              'run with --scenario')
    programs = {n: launch._program(n) for n in nodes + [RECORDER_NAME]}
    launch._prepare_out(out)
    import yaml
    with open(launch_file, 'w', encoding='utf-8') as f:
        yaml.dump(launch_params, f, Dumper=launch._NoAliasDumper, sort_keys=False)

    reservation = launch.DomainReservation(args.domain_id)
    domain = reservation.domain_id
    env = launch.ros_environment(domain)
    os.environ.update(env)
    param_args = {}
    for name in [RECORDER_NAME] + nodes:
        files = (recorder_files if name == RECORDER_NAME else node_files) + [launch_file]
        param_args[name] = ['--ros-args'] + [a for f in files for a in ('--params-file', f)]
    procs: dict[str, subprocess.Popen] = {}
    logs = {}
    result = None
    t0 = time.monotonic()
    rclpy = None
    player = None
    try:
        for name in [RECORDER_NAME] + nodes:
            logs[name] = os.path.join(out, 'logs', f'{name}.log')
            with open(logs[name], 'w', encoding='utf-8') as log:
                death = signal.SIGTERM if name == RECORDER_NAME else signal.SIGKILL
                procs[name] = children.popen([programs[name]] + param_args[name],
                                             death_signal=death, keep_fds=reservation.fds,
                                             stdout=log, stderr=subprocess.STDOUT,
                                             stdin=subprocess.DEVNULL, env=env)

        def watch():
            for name, p in procs.items():
                rc = p.poll()
                if rc is not None:
                    return (f'node {name!r} {launch._exit_text(rc)}: '
                            f'{launch._last_line(logs[name]) or "(no output)"} '
                            f'(log: {logs[name]})')
            return None

        steps = _complete_steps(plan)          # while the nodes start
        rclpy = _init_rclpy()
        player = _player(plan, args, expect=nodes, expect_topics=outputs,
                         recorder=RECORDER_NAME, watch=watch)
        print(f'vswt replay: re-running {", ".join(nodes)} on {len(steps)} steps of '
              f'{plan.bag_dir} (inputs {", ".join(plan.types)}; ROS_DOMAIN_ID {domain})',
              file=sys.stderr, flush=True)
        result = player.play(lambda: iter(steps))
        player.end_run()
        deadline = time.monotonic() + 5.0     # the nodes end with the run by themselves
        while time.monotonic() < deadline and any(p.poll() is None for p in procs.values()):
            time.sleep(0.05)
    finally:
        if player is not None:
            player.close()
        if rclpy is not None and rclpy.ok():
            rclpy.shutdown()
        launch._stop(procs)
        reservation.release()
    wall = time.monotonic() - t0
    cmp = {}
    lines = []
    if os.path.isdir(bag_out) and result.steps:
        try:
            end_ns = (result.last_ns or 0) + 1
            cmp = compare_topics(bag_out, plan.bag_dir, outputs, end_ns=end_ns)
            lines = comparison_lines(cmp)
        except bagmod.BagError as exc:
            lines = [f'  the new bag is not readable: {exc}']
    region = setups[nodes[0]].values.get('region')
    summary = {
        'mode': 'rerun', 'rerun': nodes, 'source_bag': str(plan.bag_dir),
        'scenario_file': scenario_file, 'turbine_file': turbine_file,
        'recorded_params_files': recorded_files, 'params_files': extra,
        'region': region, 'control_period': plan.period_ns * 1e-9, 'domain_id': domain,
        'exit_code': result.exit_code,
        'status': 'completed' if result.exit_code == 0 else f'FAILED ({result.message})',
        'steps': result.steps, 'steps_total': len(steps), 'wall_time_s': wall,
        'stepping_time_s': result.wall_time,
        'steps_per_second': result.steps / result.wall_time if result.wall_time > 0 else 0.0,
        'inputs': list(plan.types), 'outputs': outputs, 'comparison': cmp,
        'bag': bag_out, 'logs': os.path.join(out, 'logs'),
    }
    with open(os.path.join(out, 'summary.json'), 'w', encoding='utf-8') as f:
        json.dump(summary, f, indent=2)
    lines.append(f'  bag {bag_out}   logs {os.path.join(out, "logs")}')
    lines.append(f'  compare with the ground truth: vswt report {out} --truth {plan.bag_dir}')
    code = _finish(result, args, lines)
    if code == 0 and args.check_identical and not all(r['reproduced'] for r in cmp.values()):
        print('vswt replay: the re-run outputs differ from the recorded ones', file=sys.stderr)
        code = 1
    return code


# -------------------------------------------------------------------------------- CLI

