"""What ``vswt replay`` plays: the bag, its topics, the time window (ROS-free).

Everything that can be checked without ROS (the bag, the topic filters, the time window)
is checked here, before rclpy is imported; bad input is a :class:`ReplayError`, one line.
The helpers that set up the player (:func:`init_rclpy`, :func:`make_player`) and report
its result (:func:`finish`) are shared by playback (:mod:`.replay`) and re-run
(:mod:`.replay_rerun`).
"""

from __future__ import annotations

import math
import re
import sys
from collections.abc import Iterator
from dataclasses import dataclass, field
from pathlib import Path

import vswt_bag as bagmod
from vswt_common import topics
from vswt_common.exit_codes import ExitCode
from vswt_common.nodes import NODES, names_of

HANDSHAKE_PREFIX = '/vswt/'
#: Control-side topics a re-run node may read (the measurement, the wind, the commands
#: and the estimates): never ground truth.
CONTROL_INPUTS = (topics.ROTOR_SPEED, topics.WIND, topics.COMMAND, topics.STATE_ESTIMATE,
                  topics.DISTURBANCE_ESTIMATE)
#: Observer -> the step topics it publishes (the node table's).
OBSERVER_OUTPUTS = {n: tuple(NODES[n].endpoints()[0]) for n in names_of('observer')}
RECORDER_NAME = 'recorder'
EXIT_BAD_INPUT = ExitCode.BAD_INPUT


class ReplayError(Exception):
    """Bad input for a replay: one line naming the problem and the fix."""


@dataclass(frozen=True)
class ReplayOptions:
    """Options of one ``vswt replay`` (built by :mod:`.commands.replay` from its CLI).

    Times are in seconds (``start_offset``, ``duration``, ``delay``: sim, sim, wall;
    ``step_timeout``, ``discovery_timeout``: wall); ``rate`` is sim seconds per wall second
    (0: as fast as acknowledged) and ``clock`` the ``/clock`` rate [Hz, wall] (None: no
    ``/clock``; 0: at every recorded stamp).
    """

    bag: str
    rate: float = 1.0
    topics: tuple[str, ...] | None = None       # --topics (None: every topic)
    exclude: tuple[str, ...] = ()
    regex: str = ''
    exclude_regex: str = ''
    start_offset: float = 0.0
    duration: float | None = None
    loop: bool = False
    clock: float | None = None
    delay: float = 0.0
    wait_for_subscribers: bool = False
    expect: tuple[str, ...] = ()               # lockstep with these running nodes
    rerun: str | None = None                   # NODE[,NODE] to re-run (None: playback)
    scenario: str | None = None                # re-run: the nodes' scenario file
    turbine: str | None = None                 # re-run: the turbine file
    params_files: tuple[str, ...] = ()         # re-run: extra parameter files (later win)
    out: str | None = None                     # re-run: run directory to create
    check_identical: bool = False              # re-run: exit 1 unless reproduced
    domain_id: int | None = None
    step_timeout: float = 10.0
    discovery_timeout: float = 60.0
    progress: bool = True
    live_port: int | None = None               # serve the live view here (None: no view)
    live_rate: float = 20.0                    # its highest rate per topic [Hz, sim time]


# ------------------------------------------------------------------------------- planning
@dataclass
class Plan:
    """What to play: the topics (from the bag), the time window and the clock."""

    bag_dir: Path
    summary: bagmod.BagSummary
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
        cur_t = -1                      # no log time yet (a bag's times are >= 0)
        cur: list[tuple[str, bytes]] = []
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
        stamps: list[int] = []
        for _topic, _type, log_ns, _data in bagmod.iter_messages(bag_dir, [topic]):
            if not stamps or log_ns != stamps[-1]:
                stamps.append(log_ns)
            if len(stamps) >= limit:
                break
        diffs = sorted(b - a for a, b in zip(stamps, stamps[1:], strict=False) if b > a)
        if diffs:
            return diffs[len(diffs) // 2]
    return None


def build_plan(options: ReplayOptions, rerun_outputs=()) -> Plan:
    """Check the bag and the filters and decide what to play (ROS-free)."""
    bag_dir = resolve_bag(options.bag)
    summary = bagmod.read_bag_summary(bag_dir)
    warnings = []
    if summary.truncated:
        warnings.append('the bag is truncated; replaying the messages of its complete chunks '
                        f'({summary.message_count}): ' + '; '.join(summary.notes[:1]))
    rerun = bool(options.rerun)
    clock_mode = None
    if options.clock is not None or rerun or options.expect:
        lockstep = rerun or bool(options.expect)
        clock_mode = 'hz' if (options.clock or 0) > 0 and not lockstep else 'stamps'
    chosen, notes = select_topics(summary, include=options.topics, exclude=options.exclude,
                                  regex=options.regex, exclude_regex=options.exclude_regex,
                                  clock=clock_mode is not None, rerun_outputs=rerun_outputs,
                                  rerun=rerun)
    if not chosen:
        raise ReplayError(f'nothing to replay: no selected topic of {bag_dir} has messages')
    for name, value in (('--start-offset', options.start_offset), ('--duration', options.duration),
                        ('--delay', options.delay), ('--rate', options.rate)):
        if value is not None and (not math.isfinite(value) or value < 0):
            raise ReplayError(f'{name} {value:g} is invalid; give a finite value >= 0')
    if options.duration is not None and options.duration == 0:
        raise ReplayError('--duration 0 plays nothing; give a positive duration')
    begin = summary.start_ns or 0
    start = begin + int(round(options.start_offset * 1e9))
    end = start + int(round(options.duration * 1e9)) if options.duration is not None else None
    if summary.end_ns is not None and start > summary.end_ns:
        raise ReplayError(f'--start-offset {options.start_offset:g} s is past the end of the bag '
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
                clock=clock_mode, clock_hz=float(options.clock or 0.0), clock_offers=clock_offers,
                start_ns=start, end_ns=end, warnings=warnings, notes=notes)
    for t, typ in plan.types.items():
        if not typ:
            raise ReplayError(f'{t} has no message type in the bag; exclude it with '
                              f'--exclude {t}')
    if rerun or options.expect:
        plan.period_ns = detect_period_ns(bag_dir, summary)
        if not plan.period_ns:
            raise ReplayError(f'{bag_dir} has no step topic (/clock, /rotor_speed, ...) to '
                              'take the step period from; lockstep needs one')
    return plan


def init_rclpy():
    """Initialise rclpy for the player (the launcher handles the stop signals)."""
    import rclpy
    from rclpy.signals import SignalHandlerOptions
    rclpy.init(args=['vswt-replay'], signal_handler_options=SignalHandlerOptions.NO)
    return rclpy


def make_player(plan: Plan, options: ReplayOptions, *, expect=(), expect_topics=(),
                recorder='', watch=None, live=None):
    """Return the player of ``plan`` (:class:`.replay_node.Player`) with the CLI's options."""
    from .replay_node import Player
    try:
        return Player(plan.types, plan.offers, clock=plan.clock, clock_hz=plan.clock_hz,
                      clock_offers=plan.clock_offers, rate=options.rate, expect=expect,
                      expect_topics=expect_topics, live=live,
                      recorder=recorder, period_ns=plan.period_ns,
                      step_timeout=options.step_timeout,
                      discovery_timeout=options.discovery_timeout,
                      wait_for_subscribers=options.wait_for_subscribers,
                      progress=options.progress,
                      span_ns=(plan.start_ns, plan.end_ns if plan.end_ns is not None
                               else (plan.summary.end_ns or 0)), watch=watch)
    except (ImportError, AttributeError, ValueError) as exc:
        raise ReplayError(f'cannot create the publishers: {exc}; install the message '
                          'packages of the bag or exclude their topics') from None


def print_notes(plan: Plan) -> None:
    """Print the plan's notes and warnings (stderr)."""
    for note in plan.notes:
        print(f'vswt replay: {note}', file=sys.stderr)
    for w in plan.warnings:
        print(f'vswt replay: warning: {w}', file=sys.stderr)


def finish(result, extra_lines=()) -> int:
    """Print the player's result (and ``extra_lines``); return its exit code."""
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

