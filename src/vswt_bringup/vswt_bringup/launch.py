"""The launcher behind ``vswt run``: one scenario, one node graph, one bag.

The launcher checks every parameter of every node against its schema before anything
starts, reserves a ROS domain for the run (so parallel runs never cross-talk), keeps DDS
discovery on this machine's loopback (``ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST``), starts
the nodes, waits for the clock to finish the horizon, stops every process and computes the
summary from the recorded bag.

Exit codes of ``vswt run``: the clock's (0 done, 3 fault, 4 step timeout, 5 discovery
timeout), 1 a run that ended short of its horizon without a reason, 2 bad input, 7 a
process of the run froze (the clock or the recorder made no progress;
:data:`vswt_bringup.progress.EXIT_FROZEN`), 128 + N stopped by signal N.
"""

from __future__ import annotations

import json
import os
import signal
import sys
import tempfile
import time

from vswt_common.config import ConfigError, find_config, load_params_file, params_from_data
from vswt_common.lockstep import period_to_ns

from . import children
from .children import signal_name
from .graph import (
    BAG_CHOICES,
    CONTROLLER_PROCESS,
    ENGINES,
    NODE_CLASSES,
    RECORDED_TOPICS,
    Graph,
    NoAliasDumper,
    RunOptions,
    node_class,
    node_endpoints,
    topic_of,
    write_params_file,
)
from .progress import EXIT_FROZEN, ProgressLimits, ProgressWatch, progress_limits, progress_path
from .run_summary import RunResult, run_status, summarise, summary_from_output
from .supervisor import (
    DOMAIN_RANGE,
    END_GRACE_S,
    DomainReservation,
    Supervisor,
    ended,
    exit_text,
    last_line,
    program,
    ros_environment,
    stop_processes,
)

#: The names other modules import from here (the graph, the processes, the summary).
__all__ = ['BAG_CHOICES', 'CONTROLLER_PROCESS', 'DOMAIN_RANGE', 'DomainReservation',
           'END_GRACE_S', 'ENGINES', 'Graph', 'NODE_CLASSES', 'NoAliasDumper',
           'RECORDED_TOPICS', 'RunOptions', 'RunResult', 'Supervisor', 'exit_text',
           'find_config', 'last_line', 'make_output_dir', 'node_class', 'node_endpoints',
           'prepare_out', 'program', 'ros_environment', 'run_scenario', 'run_status',
           'stop_processes', 'summary_from_output', 'topic_of', 'write_params_file']


def default_out(name: str) -> str:
    """Return the default run directory of scenario ``name``: ``runs/<name>-<time>``."""
    return os.path.join('runs', f'{name}-{time.strftime("%Y%m%d-%H%M%S")}')


def prepare_out(out: str) -> None:
    """Create the run directory ``out`` and its ``logs``; it must not hold anything yet."""
    check_not_a_file(out)
    if os.path.exists(out) and os.listdir(out):
        raise ConfigError(f'run directory {out} exists and is not empty; choose another --out '
                          f'or remove it')
    make_output_dir(os.path.join(out, 'logs'), out)


def check_not_a_file(out: str) -> None:
    """Refuse an ``--out`` that names a file (one line; the file is left as it is)."""
    if os.path.exists(out) and not os.path.isdir(out):
        raise ConfigError(f'--out {out} is a file, not a directory; choose another --out')


def make_output_dir(path: str, named: str | None = None) -> None:
    """``os.makedirs(path)``, or one line naming the directory and why it cannot be made.

    Raises
    ------
    ConfigError
        If the directory cannot be created or written (``--out`` under /proc, a read-only
        file system, no permission, a file in the way).
    """
    named = named or path
    try:
        os.makedirs(path, exist_ok=True)
        with tempfile.NamedTemporaryFile(dir=path, prefix='.vswt-write-test-'):
            pass                        # created and removed: the directory is writable
    except OSError as exc:
        raise ConfigError(f'cannot write to {named}: {exc.strerror or exc}; choose another '
                          f'--out') from None
    except ValueError:                  # a NUL byte in the path
        raise ConfigError(f'cannot write to {named!r}: the path holds a NUL byte; choose '
                          f'another --out') from None


def _run_distributed(graph: Graph, launch_file: str, out: str, env: dict,
                     only: list | None, keep_fds=(),
                     limits: ProgressLimits | None = None) -> tuple[int, str]:
    """Start the run's processes, wait for the clock to end the run, stop every process.

    ``limits`` (:func:`vswt_bringup.progress.progress_limits`): how long the progress files
    of the clock and the recorder may stand still before the run is stopped as frozen.
    """
    names = graph.control_nodes + ['recorder', 'clock']
    if graph.controller_cmd:
        names.insert(len(graph.control_nodes), CONTROLLER_PROCESS)
    if only:
        unknown = [n for n in only if n not in names]
        if unknown:
            raise ConfigError(f'--only: unknown node(s) {", ".join(unknown)}; the graph has '
                              f'{", ".join(names)}')
        names = [n for n in names if n in only]
    args = graph.param_args(launch_file)
    sup = Supervisor(os.path.join(out, 'logs'), env, keep_fds, graph.rt_priority)
    procs = sup.procs
    with children.supervising():
        try:
            for name in names:
                if children.stop_requested():
                    break
                command = graph.controller_cmd if name == CONTROLLER_PROCESS else None
                sup.start(name, args, command)
            sup.write_pids(os.path.join(out, 'processes.json'))
            # the clock names a node that misses a step; nobody else names the clock or the
            # recorder: their progress files (no DDS) are watched here
            watch = None
            if limits is not None and 'clock' in procs:   # a part without the clock
                # (--only) cannot know when the run starts elsewhere: it waits for it
                watch = ProgressWatch(limits)
                for name in ('clock', 'recorder'):
                    if name in procs:
                        watch.add(name, procs[name].pid, progress_path(out, name))
            # without the clock here (it runs elsewhere), the nodes end with the run
            lead = 'clock' if 'clock' in procs else None
            dead: dict[str, int] = {}
            code = 0
            while True:
                if children.stop_requested():
                    sup.stop()
                    return (children.stop_exit_code(),
                            f'stopped by {signal_name(children.stop_signum())}')
                if lead is None:
                    codes = [c for p in procs.values() if (c := p.poll()) is not None]
                    if len(codes) == len(procs):
                        code = max(codes, key=abs)
                        break
                else:
                    lead_code = procs[lead].poll()
                    if lead_code is not None:
                        code = lead_code
                        break
                for name, p in procs.items():
                    rc = p.poll()
                    if name == lead or not rc or name in dead:   # 0: ended with the run
                        continue
                    dead[name] = rc
                    if rc == 2:   # a parameter error: no point in waiting for the clock
                        sup.stop()
                        return 2, f'node {name!r} exited: {sup.log_line(name)}'
                if watch is not None:
                    watch.poll()
                    frozen = [line for name in ('clock', 'recorder')
                              if procs.get(name) is not None and procs[name].poll() is None
                              and (line := watch.frozen(name))]
                    if frozen:
                        return EXIT_FROZEN, sup.stop_frozen(frozen)
                children.wait_for_stop(0.05)
            message = ''
            if code != 0:
                message = f'clock {ended(code)}' if lead else f'a node exited with code {code}'
                if code < 0:          # the clock died by a signal: report it like a shell
                    code = 128 - code
            if dead:
                message = '; '.join(f'node {n!r} {exit_text(rc)}' for n, rc in dead.items())
            if code != 0 and watch is not None:
                code, message = sup.name_frozen(watch, code, message)
            return code, message
        finally:
            sup.stop()


def _run_composed(graph: Graph, launch_file: str, env: dict, out: str,
                  keep_fds=()) -> tuple[int, str, dict]:
    os.environ.update(env)
    import rclpy
    from rclpy.executors import ExternalShutdownException
    from rclpy.signals import SignalHandlerOptions

    from vswt_common.executor import make_executor, spin_until_finished
    from vswt_common.runner import close_nodes
    setups = graph.setups(load_params_file(launch_file))
    policy = (os.sched_getscheduler(0), os.sched_getparam(0))
    if graph.rt_priority:      # before rclpy starts its threads: they inherit it
        from .pacing import set_rt_priority
        set_rt_priority(graph.rt_priority)
    rclpy.init(args=['vswt'] + graph.param_args(launch_file),
               signal_handler_options=SignalHandlerOptions.NO)
    nodes = []
    user = None
    with children.supervising():
        try:
            if graph.controller_cmd:     # the user's controller: its own process
                user = Supervisor(os.path.join(out, 'logs'), env, keep_fds, graph.rt_priority)
                user.start(CONTROLLER_PROCESS, graph.param_args(launch_file),
                           graph.controller_cmd)
            for name in ['recorder'] + graph.control_nodes + ['clock']:
                nodes.append(node_class(name)(setups[name]))
            clock = nodes[-1]
            executor = make_executor(nodes)
            try:
                spin_until_finished(executor, [clock], should_stop=children.stop_requested)
            except (KeyboardInterrupt, ExternalShutdownException):
                pass
            if not clock.finished:
                signum = children.stop_signal() or signal.SIGINT
                clock.interrupted(signum)
                return clock.exit_code, f'stopped by {signal_name(signum)}', clock.stats()
            return clock.exit_code, clock.message, clock.stats()
        finally:
            close_nodes(reversed(nodes))
            if rclpy.ok():
                rclpy.shutdown()
            if user is not None:
                user.stop()
            if graph.rt_priority:
                os.sched_setscheduler(0, *policy)


def run_scenario(options: RunOptions) -> RunResult:
    """Run one scenario end to end and return its summary (computed from the bag).

    A stop signal (SIGINT, SIGTERM, SIGHUP; :mod:`vswt_bringup.children`) during the run
    stops every process of it in order, the bag is closed, the domain is released last,
    and the result has exit code ``128 + signal number``.
    """
    if options.bag not in BAG_CHOICES:
        raise ConfigError(f'--bag {options.bag!r}: choose one of {", ".join(BAG_CHOICES)}')
    if options.engine not in ENGINES:
        raise ConfigError(f'unknown engine {options.engine!r}; choose one of '
                          f'{", ".join(ENGINES)}')
    graph = Graph(options)
    core = options.engine == 'core'
    if core:
        from .engine import check_core
        check_core(graph, options)
    out = options.out or default_out(graph.name)
    bag_dir = os.path.join(out, 'bag')
    stats_file = os.path.join(out, 'clock_stats.json')
    launch_file = os.path.join(out, 'launch.yaml')
    launch = graph.launch_params(bag_dir, options.progress, stats_file, options.live_rate)
    setups = graph.setups(params_from_data(launch, launch_file))   # all checked before start
    clock = setups['clock'].values
    period_ns = period_to_ns(clock['control_period'])
    steps_expected = max(1, int(round(clock['horizon'] * 1e9 / period_ns)))
    if children.stop_requested():           # a batch being stopped starts nothing more
        raise children.Stopped(children.stop_signum())
    prepare_out(out)
    write_params_file(launch_file, launch)
    if core:
        return _run_core(options, graph, setups, out, steps_expected)
    with children.supervising():
        reservation = DomainReservation(options.domain_id)
        env = ros_environment(reservation.domain_id)
        t0 = time.monotonic()
        try:
            if graph.external and not graph.controller_cmd:
                print(f'vswt run: waiting up to {clock["discovery_timeout"]:g} s for your '
                      f'controller: a node publishing {", ".join(graph.external_topics)} on '
                      f'ROS_DOMAIN_ID {reservation.domain_id} (ROS_AUTOMATIC_DISCOVERY_RANGE='
                      f'LOCALHOST); its parameters: {" ".join(graph.param_args(launch_file))}',
                      file=sys.stderr, flush=True)
            if options.composed:
                code, message, stats = _run_composed(graph, launch_file, env, out,
                                                     reservation.fds)
            else:
                limits = progress_limits(clock['step_timeout'], clock['discovery_timeout'],
                                         graph.launcher['progress_margin'],
                                         clock['control_period'], clock['realtime_factor'])
                code, message = _run_distributed(graph, launch_file, out, env, options.only,
                                                 reservation.fds, limits)
                stats = {}
                if os.path.exists(stats_file):
                    with open(stats_file, encoding='utf-8') as f:
                        stats = json.load(f)
        finally:
            reservation.release()      # last: every process of the run has exited
        wall = time.monotonic() - t0
        return summarise(options, graph, setups, out, code, message, stats, wall,
                          reservation.domain_id, steps_expected)


def _run_core(options, graph, setups, out, steps_expected) -> RunResult:
    """Run the graph's nodes in the core engine (:mod:`.engine`) and summarise the run."""
    from .engine import run_core
    with children.supervising():
        t0 = time.monotonic()
        code, message, stats, recording = run_core(graph, setups, options.progress)
        wall = time.monotonic() - t0
        fault = stats.pop('fault', None)
        if fault:                       # the node's log line, as a graph run leaves it
            node, reason = fault
            with open(os.path.join(out, 'logs', f'{node}.log'), 'a', encoding='utf-8') as f:
                f.write(f'[ERROR] [core] [{node}]: {reason}\n')
        series = recording.series(period_ns=period_to_ns(setups['clock'].values[
            'control_period']))
        if options.bag == 'always' or (options.bag == 'failed' and code != 0):
            from .engine_bag import write_bag
            write_bag(os.path.join(out, 'bag'), recording, setups, graph.controller)
        return summarise(options, graph, setups, out, code, message, stats, wall, None,
                          steps_expected, series=series)


