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

import fcntl
import json
import os
import shutil
import signal
import subprocess
import sys
import tempfile
import time
from dataclasses import dataclass, field

import yaml

from vswt_common import nodes, schemas, topics
from vswt_common.config import (
    WILDCARD_SECTIONS,
    ConfigError,
    ParamsFile,
    find_config,
    load_params_file,
    params_from_data,
    validate_node_parameters,
)
from vswt_common.lockstep import NodeSetup, period_to_ns
from vswt_common.nodes import NODES

from . import children
from .children import signal_name
from .progress import (
    EXIT_FROZEN,
    ProgressLimits,
    ProgressWatch,
    progress_limits,
    progress_path,
)

#: Node name -> "module:Class" of its node (console script: ``vswt-<name>``), from the
#: node table (:mod:`vswt_common.nodes`).
NODE_CLASSES = {name: spec.node for name, spec in NODES.items()}


def node_class(name: str):
    """Import the node class of ``name`` (for composed runs)."""
    return nodes.node_class(name)

#: Topics every run records (and the recorder waits for before step 0).
RECORDED_TOPICS = [topics.CLOCK, topics.TRUE_WIND, topics.WIND, topics.ROTOR_SPEED,
                   topics.COMMAND, topics.PLANT_STATE]

#: Process name (and log name) of a controller started with ``--controller-cmd``.
CONTROLLER_PROCESS = 'controller'


def node_endpoints(name: str, values: dict) -> tuple[list[str], list[str]]:
    """Return the step topics vswt node ``name`` publishes and those it subscribes to.

    From the node classes (a controller's ``inputs``) and its parameters (the SMO's
    ``disturbance_feedback``): what the clock waits for in the ROS graph before step 0 and
    what the recorder counts at every step.
    """
    if name == 'wind':      # /wind too only with wind_measurement "true"
        return ([topics.TRUE_WIND] + ([topics.WIND] if values.get('publish_control_wind', True)
                                      else [])), [topics.CLOCK]
    if name == 'plant':
        return [topics.ROTOR_SPEED, topics.PLANT_STATE], [topics.TRUE_WIND, topics.COMMAND]
    if name == 'anemometer':
        return [topics.WIND], [topics.TRUE_WIND, topics.PLANT_STATE]
    if name == 'wind_estimator':
        return [topics.WIND], [topics.ROTOR_SPEED, topics.COMMAND]
    if name == 'smo':
        subs = [topics.ROTOR_SPEED, topics.WIND, topics.COMMAND]
        if values.get('disturbance_feedback'):
            subs.append(topics.DISTURBANCE_ESTIMATE)
        return [topics.STATE_ESTIMATE], subs
    if name == 'nfdo':
        return [topics.DISTURBANCE_ESTIMATE], [topics.STATE_ESTIMATE, topics.WIND,
                                               topics.COMMAND]
    from vswt_controller.steps import INPUT_TOPICS
    return [topics.COMMAND], [INPUT_TOPICS[i] for i in nodes.step_class(name).inputs]

DOMAIN_RANGE = range(1, 101)

#: The engines a run can take: the node graph (the product) or the ROS-free core engine.
ENGINES = ('graph', 'core')
#: When the core engine also writes the bag of a run (a graph run always does).
BAG_CHOICES = ('never', 'always', 'failed')


def ros_environment(domain_id: int, base=None) -> dict:
    """Return the environment every vswt process runs with: loopback discovery, its own domain."""
    env = dict(os.environ if base is None else base)
    env['ROS_AUTOMATIC_DISCOVERY_RANGE'] = 'LOCALHOST'
    env['ROS_DOMAIN_ID'] = str(domain_id)
    env.pop('ROS_LOCALHOST_ONLY', None)
    env.setdefault('RMW_IMPLEMENTATION', 'rmw_fastrtps_cpp')
    env.setdefault('AMENT_PREFIX_PATH', sys.prefix)
    env['PYTHONUNBUFFERED'] = '1'
    return env


class DomainReservation:
    """An exclusive ROS_DOMAIN_ID for the lifetime of a run (a lock file per domain).

    A domain given explicitly (``--domain-id``) is used as given, without a lock: that is
    how the parts of one graph spread over several hosts (or network namespaces sharing a
    file system) join the same domain.
    """

    def __init__(self, preferred: int | None = None):
        self._handle = None
        if preferred is not None:
            if not 0 <= preferred <= 232:
                raise ConfigError(f'--domain-id {preferred} is out of range; use 0..232')
            self.domain_id = preferred
            return
        lock_dir = os.path.join(tempfile.gettempdir(), 'vswt-domains')
        os.makedirs(lock_dir, exist_ok=True)
        start = os.getpid() % len(DOMAIN_RANGE)
        candidates = list(DOMAIN_RANGE)[start:] + list(DOMAIN_RANGE)[:start]
        for domain in candidates:
            handle = open(os.path.join(lock_dir, f'{domain}.lock'), 'w')
            try:
                fcntl.flock(handle, fcntl.LOCK_EX | fcntl.LOCK_NB)
            except OSError:
                handle.close()
                continue
            self.domain_id = domain
            self._handle = handle
            return
        raise ConfigError(f'no free ROS domain among {candidates[0]}..{candidates[-1]} '
                          f'(other vswt runs hold them); wait, or pass --domain-id')

    @property
    def fds(self) -> tuple[int, ...]:
        """The lock's file descriptor, for every child of the run to inherit.

        The lock is an ``flock`` on an open file description: it is released only when
        the last process holding a descriptor of it closes it, so a run whose launcher
        was killed keeps its domain until its last child has exited.
        """
        return () if self._handle is None else (self._handle.fileno(),)

    def release(self):
        """Release the domain: close and unlock its lock file."""
        if self._handle is not None:
            self._handle.close()
            self._handle = None


@dataclass
class RunOptions:
    """Options of one ``vswt run`` (None: the scenario's or the default value)."""

    scenario: str | None = None
    controller: str | None = None
    controller_cmd: str | None = None   # the user's controller: a command line to start
    controller_label: str | None = None  # its name in the summary (default: the controller)
    out: str | None = None
    composed: bool = False
    turbine: str | None = None
    horizon: float | None = None
    domain_id: int | None = None
    only: list | None = None
    progress: bool = True
    extra_params: dict = field(default_factory=dict)   # section -> {name: value}
    realtime: float | None = None        # pace at this real-time factor (None: unpaced)
    rt_priority: int | None = None       # SCHED_FIFO priority of every node (None: none)
    live_port: int | None = None         # serve the live Foxglove view here (None: no view)
    live_rate: float = 20.0              # highest streamed rate per topic [Hz, sim time]
    extra_files: list = field(default_factory=list)    # params files after the scenario
    wind_measurement: str | None = None                # overrides the scenario's
    series_out: str | None = None      # also write the decoded bag's series here (.npz)
    engine: str = 'graph'              # 'graph' (the node graph) or 'core' (vswt_bringup.engine)
    bag: str = 'never'                 # core engine: also write the bag: never, always, or
    #                                    failed (only of a run that did not complete)


@dataclass
class RunResult:
    """Exit code and summary (``summary.json``) of a run.

    ``series``: the bag's decoded series (:func:`vswt_analysis.series.load_series`) that the
    summary was computed from, None if the bag could not be analysed.
    """

    exit_code: int
    summary: dict
    series: dict | None = field(default=None, repr=False)

    def summary_text(self) -> str:
        """Return the summary as the lines ``vswt run`` prints."""
        s = self.summary
        lines = [f"vswt run: {s['scenario']} with {s['controller']}: {s['status']}"]
        wm = s.get('wind_measurement')
        if wm:
            lines.append(f"  control-side wind: {wm}"
                         + (' (an idealisation: the control side gets the true wind)'
                            if wm == 'true' else ''))
        m = s.get('metrics')
        if m:
            tr = m['transient_s']
            lines += [
                f"  simulated {m['horizon_s']:.2f} s in {m['steps']} steps of "
                f"{s['control_period']:g} s (region {m['region']})",
                f"  RMS(omega_r - omega_ref)  whole run {m['rms_tracking_error']:.4f} rad/s"
                f"   t > {tr:g} s {m['rms_tracking_error_after_transient']:.4f} rad/s",
                f"  mean electrical power     whole run {m['mean_electrical_power'] / 1e6:.4f} MW"
                f"   t > {tr:g} s {m['mean_electrical_power_after_transient'] / 1e6:.4f} MW",
                f"  time at limits            torque {m['time_at_torque_limit_s']:.2f} s"
                f"   pitch max {m['time_at_max_pitch_s']:.2f} s"
                f"   pitch min {m['time_at_min_pitch_s']:.2f} s",
            ]
        if s.get('steps_per_second'):
            rtf = s['steps_per_second'] * s['control_period']
            lines.append(f"  wall time {s['wall_time_s']:.2f} s (stepping "
                         f"{s['stepping_time_s']:.2f} s): {s['steps_per_second']:.0f} steps/s,"
                         f" real-time factor {rtf:.1f}, {s['mode']}"
                         + ('' if s.get('domain_id') is None
                            else f", ROS_DOMAIN_ID {s['domain_id']}"))
        rt = s.get('realtime')
        if rt and rt.get('steps'):
            from .pacing import TimingSummary
            lines += ['  ' + line for line in TimingSummary(**rt).lines()]
            if s.get('rt_priority'):
                lines.append(f"  every node under SCHED_FIFO priority {s['rt_priority']} "
                             f"(the clock ran under {s.get('clock_scheduling', '?')})")
        lv = s.get('live')
        if lv:
            lines.append(f"  live view {lv['url']}: {lv['streamed']} messages streamed, "
                         f"{lv['decimated']} decimated at {lv['rate_hz']:g} Hz, "
                         f"{lv['unwatched']} with no client, {lv['overflows']} client "
                         f"queue overflows")
        if s.get('bag'):
            lines.append(f"  bag {s['bag']}" + (f"   logs {s['logs']}" if s.get('logs') else ''))
        return '\n'.join(lines)


def summary_from_output(text: str) -> dict:
    """Return the summary ``vswt run --json`` printed in ``text`` ({} if there is none).

    The JSON object starts at the first line that opens one: a composed run's nodes may
    print before it (ROSCO's banner goes to stdout).
    """
    start = text.find('{\n')
    try:
        return json.loads(text[start:]) if start >= 0 else {}
    except json.JSONDecodeError:
        return {}


class Graph:
    """The nodes of one run and their validated parameters."""

    def __init__(self, options: RunOptions):
        self.turbine_file = options.turbine or find_config('turbine.yaml')
        self.scenario_file = options.scenario or find_config('scenarios/region2.yaml')
        self.extra_files = [os.fspath(f) for f in options.extra_files]
        # config/wind_measurement.yaml: the anemometer's and the estimator's values, before
        # the scenario so that a scenario may override them.
        self.wind_measurement_file = find_config('wind_measurement.yaml')
        sources = [load_params_file(self.turbine_file),
                   load_params_file(self.wind_measurement_file),
                   load_params_file(self.scenario_file)]
        sources += [load_params_file(f) for f in self.extra_files]
        overrides: dict[str, dict] = {k: dict(v) for k, v in options.extra_params.items()}
        if options.horizon is not None:
            overrides.setdefault('clock', {})['horizon'] = options.horizon
        self.realtime = None
        if options.realtime is not None:
            from .pacing import parse_factor
            try:
                self.realtime = parse_factor(options.realtime)
            except ValueError as exc:
                raise ConfigError(str(exc)) from None
            overrides.setdefault('clock', {})['realtime_factor'] = self.realtime
        self.rt_priority = 0
        if options.rt_priority is not None:
            if self.realtime is None:
                raise ConfigError('--rt-priority needs --realtime: real-time scheduling is '
                                  'for a paced run; add --realtime [FACTOR]')
            from .pacing import check_rt_priority
            try:
                self.rt_priority = check_rt_priority(options.rt_priority)
            except ValueError as exc:
                raise ConfigError(str(exc)) from None
        self.live_port = None
        if options.live_port is not None:
            from . import live
            try:
                live.require_sdk()
                live.check_rate(options.live_rate)
                self.live_port = live.check_port(options.live_port)
            except live.LiveError as exc:
                raise ConfigError(str(exc)) from None
        self.overrides = overrides
        self.sources = sources
        self._check_scenario(sources[2])
        user = options.controller_cmd is not None or options.controller == schemas.EXTERNAL
        self._check_sections(options.controller_label if user else None)
        self.launcher = validate_node_parameters(
            'vswt', sources, schemas.COMMON + schemas.LAUNCHER,
            known_elsewhere=schemas.all_parameter_names(), prefixes_elsewhere=('turbine.',))
        controller = options.controller or self.launcher['controller']
        self.controller_cmd = None
        if options.controller_cmd is not None:
            import shlex
            try:
                self.controller_cmd = shlex.split(options.controller_cmd)
            except ValueError as exc:
                raise ConfigError(f'--controller-cmd: {exc}; quote it like a shell command') \
                    from None
            if not self.controller_cmd:
                raise ConfigError('--controller-cmd is empty; give the command that starts '
                                  'your controller node')
            if options.controller not in (None, schemas.EXTERNAL):
                raise ConfigError(f'--controller {options.controller} and --controller-cmd '
                                  f'both name the controller; give one of them')
            controller = schemas.EXTERNAL
        if controller not in schemas.CONTROLLERS + (schemas.EXTERNAL,):
            raise ConfigError(f'unknown controller {controller!r}; choose one of '
                              f'{", ".join(schemas.CONTROLLERS + (schemas.EXTERNAL,))}')
        self.controller = controller
        self.external = controller == schemas.EXTERNAL
        self.external_topics = list(self.launcher['external_publishes']) if self.external \
            else []
        for entry in self.external_topics:          # one line for a bad entry, exit 2
            topics.step_topic_period(entry, 'vswt.external_publishes')
        from vswt_common.schemas_controllers import REQUIRED_OBSERVERS
        self.observers = list(self.launcher['observers'])
        for name in REQUIRED_OBSERVERS.get(controller, ()):
            if name not in self.observers:
                self.observers.append(name)
        self.wind_measurement = options.wind_measurement or self.launcher['wind_measurement']
        if self.wind_measurement not in schemas.WIND_MEASUREMENTS:
            raise ConfigError(f'unknown wind measurement {self.wind_measurement!r}; choose one '
                              f'of {", ".join(schemas.WIND_MEASUREMENTS)}')
        from vswt_common.schemas_wind_measurement import WIND_MEASUREMENT_NODES
        source = WIND_MEASUREMENT_NODES[self.wind_measurement]
        measuring = [] if source == 'wind' else [source]
        self.control_nodes = ['wind', 'plant'] + measuring + self.observers + \
            ([] if self.external else [controller])
        self.name = os.path.splitext(os.path.basename(self.scenario_file))[0]

    #: What every scenario file must name itself (a default would hide a forgotten line):
    #: (section, parameter, what it is).
    REQUIRED = [('/**', 'control_period', 'the control period'),
                ('/**', 'uncertainty', 'whether friction and d(t) act'),
                ('vswt', 'controller', 'the controller'),
                ('clock', 'horizon', 'the horizon'),
                ('wind', 'profile', 'the wind profile'),
                ('plant', 'initial_state', 'the plant initial state')]

    def _check_scenario(self, scenario: ParamsFile):
        for section, name, what in self.REQUIRED:
            present = any(name in values for sec, values in scenario.sections.items()
                          if sec == section or sec.lstrip('/') == section.lstrip('/')
                          or (section == '/**' and sec in WILDCARD_SECTIONS))
            if not present:
                raise ConfigError(f'{scenario.path}: scenario does not name {what}; add '
                                  f'{name!r} under "{section}: ros__parameters:"')

    def _check_sections(self, user_node: str | None = None):
        """Refuse a section no node of the run reads (rcl would ignore it silently).

        ``user_node``: the node name of a user's controller (``--controller-name``); its
        section is passed to it with the run's files, unchecked here (its node declares
        what it reads).
        """
        known = set(schemas.NODE_SCHEMAS) | {'vswt'}
        for source in self.sources:
            for section in source.sections:
                if section in WILDCARD_SECTIONS or section.lstrip('/') in known or (
                        user_node is not None and section.lstrip('/') == user_node):
                    continue
                hint = ('' if user_node is not None else
                        '; a section for your own controller node needs --controller-name '
                        'NODE (its node name)')
                names = sorted(known | {user_node}) if user_node else sorted(known)
                raise ConfigError(f'{source.path}: unknown node section {section!r}; known: '
                                  f'/**, {", ".join(names)}{hint}')

    def launch_params(self, bag_dir: str, progress: bool, stats_file: str,
                      live_rate: float = 20.0) -> dict:
        """Return the parameters the launcher adds: graph wiring and command-line overrides."""
        sections = {name: {'ros__parameters': dict(values)}
                    for name, values in self.overrides.items()}
        sections.setdefault('wind', {'ros__parameters': {}})['ros__parameters'].update(
            publish_control_wind=self.wind_measurement == 'true')
        given = params_from_data(sections, '<launcher>')
        clock = NodeSetup('clock', self.sources + [given]).values
        step_topics, publishers, subscribers = self.endpoints(given)
        if clock['realtime_factor'] > 0.0:      # the clock's per-step timings: recorded, and
            step_topics = list(step_topics) + [clock['timing_topic']]   # counted complete
        if self.live_port is not None:
            run_dir = os.path.dirname(bag_dir)
            sections.setdefault('recorder', {'ros__parameters': {}})['ros__parameters'].update(
                live_port=self.live_port, live_rate=float(live_rate),
                live_stats_file=os.path.join(run_dir, 'live_stats.json'),
                live_turbine_file=os.path.abspath(os.fspath(self.turbine_file)))
        steps = max(1, int(round(clock['horizon'] * 1e9 / period_to_ns(
            clock['control_period']))))
        if 'plant' in self.control_nodes:     # its integration of the last command: the
            # run ends on its word that it was sound (or on its fault)
            sections.setdefault('plant', {'ros__parameters': {}})['ros__parameters'].update(
                steps=steps)
            sections.setdefault('clock', {'ros__parameters': {}})['ros__parameters'].update(
                last_step_node='plant')
        sections.setdefault('clock', {'ros__parameters': {}})['ros__parameters'].update(
            step_topics=step_topics, publishers=publishers,
            subscribers=subscribers + [f'{_topic_of(t)}=recorder' for t in step_topics],
            gate_topic=topics.COMMAND, recorder='recorder', progress=progress,
            stats_file=stats_file,
            progress_file=progress_path(os.path.dirname(bag_dir), 'clock'))
        recorded = list(RECORDED_TOPICS)
        for topic in [_topic_of(t) for t in step_topics]:
            if topic not in recorded:
                recorded.append(topic)
        sections.setdefault('recorder', {'ros__parameters': {}})['ros__parameters'].update(
            bag_dir=bag_dir, topics=recorded, step_topics=list(step_topics), steps=steps,
            ack_every=max(1, clock['recorder_window'] // 2),
            progress_file=progress_path(os.path.dirname(bag_dir), 'recorder'))
        return sections

    def endpoints(self, given: ParamsFile) -> tuple[list[str], list[str], list[str]]:
        """Return the step topics of the graph, and its expected publishers and subscribers.

        Step topics: ``/clock`` and what every node of the run publishes (an external
        controller: the scenario's ``vswt.external_publishes``, each optionally
        ``/topic@N``, every N steps). Publishers and subscribers as ``topic=node``
        (``topic=*``: any node, for the external one), what the clock waits for in the
        ROS graph before step 0.
        """
        step_topics = [topics.CLOCK]
        publishers, subscribers = [], [f'{topics.COMMAND}=clock']
        for name in self.control_nodes:
            values = NodeSetup(name, self.sources + [given]).values
            pubs, subs = node_endpoints(name, values)
            step_topics += [t for t in pubs if t not in step_topics]
            publishers += [f'{t}={name}' for t in pubs]
            subscribers += [f'{t}={name}' for t in subs]
        for entry in self.external_topics:
            topic = _topic_of(entry, 'vswt.external_publishes')
            if topic not in [_topic_of(t) for t in step_topics]:
                step_topics.append(entry)
            publishers.append(f'{topic}=*')
        return step_topics, publishers, subscribers

    def setups(self, launch: ParamsFile) -> dict[str, NodeSetup]:
        """Return the node setups of the run, with the launcher's parameters last."""
        sources = self.sources + [launch]
        return {name: NodeSetup(name, sources)
                for name in self.control_nodes + ['recorder', 'clock']}

    def param_args(self, launch_file: str) -> list[str]:
        """Return the ``--ros-args`` with every parameter file of the run."""
        args = ['--ros-args']
        for path in [self.turbine_file, self.wind_measurement_file, self.scenario_file,
                     *self.extra_files, launch_file]:
            args += ['--params-file', path]
        return args


def _topic_of(entry: str, where: str = 'step_topics') -> str:
    """Return the topic of a step-topic entry ``"/topic"`` or ``"/topic@N"``."""
    return topics.step_topic_period(entry, where)[0]


class _NoAliasDumper(yaml.SafeDumper):
    """rcl's parameter-file parser rejects YAML anchors and aliases."""

    def ignore_aliases(self, data):
        return True


def _default_out(name: str) -> str:
    return os.path.join('runs', f'{name}-{time.strftime("%Y%m%d-%H%M%S")}')


def _prepare_out(out: str) -> None:
    if os.path.exists(out) and os.listdir(out):
        raise ConfigError(f'run directory {out} exists and is not empty; choose another --out '
                          f'or remove it')
    make_output_dir(os.path.join(out, 'logs'), out)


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
        probe = tempfile.NamedTemporaryFile(dir=path, prefix='.vswt-write-test-')
        probe.close()
    except OSError as exc:
        raise ConfigError(f'cannot write to {named}: {exc.strerror or exc}; choose another '
                          f'--out') from None


def _program(name: str) -> str:
    script = NODES[name].script
    bindir = os.path.dirname(sys.executable)
    path = shutil.which(script, path=bindir + os.pathsep + os.environ.get('PATH', ''))
    if path is None:
        raise ConfigError(f'{script} not found; install the workspace with `make setup`')
    return path


def _last_line(path: str) -> str:
    try:
        with open(path, encoding='utf-8', errors='replace') as f:
            lines = [ln.strip() for ln in f if ln.strip()]
        return lines[-1] if lines else ''
    except OSError:
        return ''


def _ended(returncode: int) -> str:
    """How a process ended: killed by a signal, stopped by a stop signal, or its code."""
    if returncode < 0:
        return f'killed by {signal_name(-returncode)}'
    if returncode - 128 in children.STOP_SIGNALS:
        return f'stopped by {signal_name(returncode - 128)}'
    return f'exited with code {returncode}'


def _exit_text(returncode: int) -> str:
    """How a node's process ended, for the one-line report of a run that stopped."""
    text = _ended(returncode)
    if returncode < 0:
        return f'died ({text})'
    return text if returncode - 128 in children.STOP_SIGNALS else f'{text} during the run'


def _wait(procs, seconds: float) -> None:
    deadline = time.monotonic() + seconds
    while time.monotonic() < deadline and any(p.poll() is None for p in procs):
        time.sleep(0.05)


def _stop(procs: dict, grace: float = 10.0) -> None:
    """Stop every live process.

    The clock first (its run end lets every node finish and the recorder close the bag), then SIGINT
    to all, then SIGTERM, then SIGKILL.
    """
    clock = procs.get('clock')
    if clock is not None and clock.poll() is None:
        try:
            clock.send_signal(signal.SIGINT)
            clock.send_signal(signal.SIGCONT)   # a stopped clock still ends the run
        except ProcessLookupError:
            pass
        _wait([clock], grace)
        _wait(list(procs.values()), 5.0)      # the nodes end with the run by themselves
    for sig, wait in ((signal.SIGINT, grace), (signal.SIGTERM, 3.0), (signal.SIGKILL, 3.0)):
        live = [p for p in procs.values() if p.poll() is None]
        if not live:
            return
        for p in live:
            try:
                p.send_signal(sig)
                if sig != signal.SIGKILL:   # a stopped process (kill -STOP) acts on it too
                    p.send_signal(signal.SIGCONT)
            except ProcessLookupError:
                pass
        _wait(live, wait)


def _start(name: str, args: list, log_path: str, env: dict, keep_fds,
           command: list | None = None, rt_priority: int = 0) -> subprocess.Popen:
    """Start node ``name`` (``vswt-<name>``, or ``command``), dying with the launcher."""
    with open(log_path, 'w', encoding='utf-8') as log:
        stderr = None if name == 'clock' else subprocess.STDOUT
        death = signal.SIGTERM if name == 'recorder' else signal.SIGKILL  # bag closed
        program = list(command) if command is not None else [_program(name)]
        try:
            return children.popen(program + args, death_signal=death, keep_fds=keep_fds,
                                  rt_priority=rt_priority, stdout=log, stderr=stderr,
                                  stdin=subprocess.DEVNULL, env=env)
        except OSError as exc:
            raise ConfigError(f'--controller-cmd: cannot start {program[0]}: '
                              f'{exc.strerror or exc}; give a command that runs here') from None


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
    procs: dict[str, subprocess.Popen] = {}
    logs = {}
    with children.supervising():
        try:
            for name in names:
                if children.stop_requested():
                    break
                logs[name] = os.path.join(out, 'logs', f'{name}.log')
                command = graph.controller_cmd if name == CONTROLLER_PROCESS else None
                procs[name] = _start(name, args, logs[name], env, keep_fds, command,
                                     graph.rt_priority)
            with open(os.path.join(out, 'processes.json'), 'w', encoding='utf-8') as f:
                json.dump({name: p.pid for name, p in procs.items()}, f)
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
            while True:
                if children.stop_requested():
                    _stop(procs)
                    return (children.stop_exit_code(),
                            f'stopped by {signal_name(children.stop_signal())}')
                if lead is None:
                    codes = [p.poll() for p in procs.values()]
                    if all(c is not None for c in codes):
                        code = max(codes, key=abs)
                        break
                else:
                    code = procs[lead].poll()
                    if code is not None:
                        break
                for name, p in procs.items():
                    rc = p.poll()
                    if name == lead or not rc or name in dead:   # 0: ended with the run
                        continue
                    dead[name] = rc
                    if rc == 2:   # a parameter error: no point in waiting for the clock
                        _stop(procs)
                        return 2, f'node {name!r} exited: {_last_line(logs[name])}'
                if watch is not None:
                    watch.poll()
                    frozen = [line for name in ('clock', 'recorder')
                              if procs.get(name) is not None and procs[name].poll() is None
                              and (line := watch.frozen(name))]
                    if frozen:
                        return EXIT_FROZEN, _stop_frozen(procs, frozen)
                children.wait_for_stop(0.05)
            message = ''
            if code != 0:
                message = f'clock {_ended(code)}' if lead else f'a node exited with code {code}'
                if code < 0:          # the clock died by a signal: report it like a shell
                    code = 128 - code
            if dead:
                message = '; '.join(f'node {n!r} {_exit_text(rc)}' for n, rc in dead.items())
            if code != 0 and watch is not None:
                code, message = _name_frozen(procs, watch, code, message)
            return code, message
        finally:
            _stop(procs)


#: Wall time the nodes get to end by themselves after the clock ended a run [s].
END_GRACE_S = 5.0


def _stopped_processes(procs: dict, skip=()) -> list[str]:
    """Return the one line of every live process in a stopped state (``kill -STOP``)."""
    from .progress import STOPPED_STATES, process_state
    lines = []
    for name, p in procs.items():
        if name in skip or p.poll() is not None:
            continue
        letter, word = process_state(p.pid)
        if letter in STOPPED_STATES:
            lines.append(f'{name} is frozen (state {letter}, {word})')
    return lines


def _stop_frozen(procs: dict, frozen: list[str]) -> str:
    """Stop a run whose clock or recorder froze; return the line naming it.

    A frozen clock is killed (it can send no run end); every other process is then
    stopped with SIGINT (and SIGCONT, so that a stopped recorder still closes its bag).
    """
    others = _stopped_processes(procs, skip=('clock', 'recorder'))
    clock = procs.get('clock')
    if clock is not None and any(line.startswith('clock ') for line in frozen) \
            and clock.poll() is None:
        clock.kill()
        clock.wait()
    _stop(procs)
    return '; '.join(frozen + others)


def _name_frozen(procs: dict, watch: ProgressWatch, code: int,
                 message: str) -> tuple[int, str]:
    """After the clock ended a run with ``code``: name the processes that froze.

    Every node gets :data:`END_GRACE_S` to end by itself. A recorder still alive in a
    stopped state (``kill -STOP``) froze: it is named with how long its progress stood
    still, exit code :data:`EXIT_FROZEN`. (One stuck otherwise, say in a deadlock, was
    named by the clock's step timeout, "did not record", and is stopped like any node.)
    Another node in a stopped state is named beside the clock's own reason (the clock
    named it already).
    """
    _wait(list(procs.values()), END_GRACE_S)
    from .progress import STOPPED_STATES, process_state
    lines = []
    recorder = procs.get('recorder')
    if recorder is not None and recorder.poll() is None \
            and process_state(recorder.pid)[0] in STOPPED_STATES:
        lines.append(watch.describe('recorder'))
        code = EXIT_FROZEN
    lines += _stopped_processes(procs, skip=('clock', 'recorder'))
    if not lines:
        return code, message
    return code, '; '.join([line for line in lines if line] + ([message] if message else []))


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
                user = _start(CONTROLLER_PROCESS, graph.param_args(launch_file),
                              os.path.join(out, 'logs', f'{CONTROLLER_PROCESS}.log'), env,
                              keep_fds, graph.controller_cmd, graph.rt_priority)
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
                _stop({CONTROLLER_PROCESS: user})
            if graph.rt_priority:
                os.sched_setscheduler(0, *policy)


def run_status(code: int, message: str, steps_done: int | None,
               steps_expected: int | None) -> tuple[int, str, str]:
    """Exit code, status and stop reason of a run.

    A run is ``completed`` only with exit code 0 *and* every step of its horizon done (when
    the steps are known): a run that ended early without a reason is exit code 1.
    """
    if code == 0 and steps_done is not None and steps_expected is not None \
            and steps_done < steps_expected:
        code, message = 1, (f'the run ended after {steps_done} of {steps_expected} steps '
                            f'without reaching its horizon')
    if code == 0:
        return 0, 'completed', ''
    return code, f'FAILED ({message or f"exit code {code}"})', message or f'exit code {code}'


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
    out = options.out or _default_out(graph.name)
    bag_dir = os.path.join(out, 'bag')
    stats_file = os.path.join(out, 'clock_stats.json')
    launch_file = os.path.join(out, 'launch.yaml')
    launch = graph.launch_params(bag_dir, options.progress, stats_file, options.live_rate)
    setups = graph.setups(params_from_data(launch, launch_file))   # all checked before start
    clock = setups['clock'].values
    period_ns = period_to_ns(clock['control_period'])
    steps_expected = max(1, int(round(clock['horizon'] * 1e9 / period_ns)))
    if children.stop_requested():           # a batch being stopped starts nothing more
        raise children.Stopped(children.stop_signal())
    _prepare_out(out)
    with open(launch_file, 'w', encoding='utf-8') as f:
        yaml.dump(launch, f, Dumper=_NoAliasDumper, sort_keys=False)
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
        return _summarise(options, graph, setups, out, code, message, stats, wall,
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
        return _summarise(options, graph, setups, out, code, message, stats, wall, None,
                          steps_expected, series=series)


def _summarise(options, graph, setups, out, code, message, stats, wall, domain_id,
               steps_expected, series=None) -> RunResult:
    """Return the run's summary (printed line on failure, ``summary.json``).

    Computed from the bag, or from the core engine's ``series`` when given.
    """
    bag_dir = os.path.join(out, 'bag')
    period = setups['clock'].values['control_period']
    metrics = None
    bag_problem = ''
    core = series is not None
    recorded = not (options.only and 'recorder' not in options.only) and (
        not core or os.path.isdir(bag_dir))
    if core:
        from vswt_analysis.metrics import tracking_metrics
        metrics = tracking_metrics(series, setups['plant'].turbine,
                                   setups['plant'].values['region'])
    elif recorded and os.path.isdir(bag_dir):
        try:
            from vswt_analysis.metrics import tracking_metrics
            from vswt_analysis.series import load_series
            series = load_series(bag_dir)
            metrics = tracking_metrics(series, setups['plant'].turbine,
                                       setups['plant'].values['region'])
        except Exception as exc:  # a truncated or empty bag still gets a summary line
            series = None
            bag_problem = f'; bag not analysed: {exc}'
    steps_done = stats.get('steps')
    if steps_done is None and metrics is not None:
        steps_done = metrics['steps']            # the clock died: what the bag holds
    judged = steps_done if not options.only or 'clock' in options.only else None
    if code == 3 and stats.get('message'):
        message = stats['message']      # the fault itself, whichever process ended first
    code, status, reason = run_status(code, message, judged, steps_expected)
    if code != 0:
        if steps_done is None:
            if stats.get('message'):
                reason += f'; {stats["message"]}'
        elif steps_done == 0:
            reason += '; no step was completed'
        else:
            reason += (f'; the run stopped after step {steps_done - 1} '
                       f'(t = {(steps_done - 1) * period:.3f} s)')
        status = f'FAILED ({reason})'
        print(f'vswt run: {reason}', file=sys.stderr, flush=True)
    summary = {
        'scenario': graph.name, 'scenario_file': graph.scenario_file,
        'turbine_file': os.fspath(graph.turbine_file), 'extra_files': graph.extra_files,
        'controller': options.controller_label or graph.controller,
        'mode': 'core' if core else 'composed' if options.composed else 'distributed',
        'wind_measurement': graph.wind_measurement,
        'domain_id': domain_id, 'exit_code': code,
        'status': status + bag_problem,
        'control_period': period,
        'steps_expected': steps_expected, 'steps_completed': steps_done,
        'wall_time_s': wall, 'stepping_time_s': stats.get('wall_time', 0.0),
        'steps_per_second': stats.get('steps_per_second', 0.0),
        'bag': bag_dir if recorded else '', 'logs': os.path.join(out, 'logs'),
    }
    if code != 0:
        summary['stop_reason'] = reason
        if steps_done:
            summary['stopped_after_step'] = steps_done - 1
            summary['stopped_at_s'] = (steps_done - 1) * period
    if metrics is not None:
        summary['metrics'] = metrics
    if stats.get('realtime'):
        summary['realtime'] = stats['realtime']
    if graph.rt_priority:
        summary['rt_priority'] = graph.rt_priority
    if stats.get('scheduling'):
        summary['clock_scheduling'] = stats['scheduling']
    live_file = os.path.join(out, 'live_stats.json')
    if os.path.exists(live_file):
        try:
            with open(live_file, encoding='utf-8') as f:
                summary['live'] = json.load(f)
        except (OSError, ValueError):
            pass
    path = os.path.join(out, 'summary.json')
    try:
        with open(path, 'w', encoding='utf-8') as f:
            json.dump(summary, f, indent=2)
    except OSError as exc:       # a full disk: the run's own result still counts
        print(f'vswt run: cannot write {path}: {exc.strerror} (errno {exc.errno}); the '
              f'summary is printed only', file=sys.stderr, flush=True)
    if options.series_out and series is not None:
        from vswt_analysis.series import save_series
        try:
            save_series(options.series_out, series)
        except OSError as exc:
            print(f'vswt run: cannot write {options.series_out}: {exc.strerror} '
                  f'(errno {exc.errno}); the bag holds the same data', file=sys.stderr,
                  flush=True)
    return RunResult(code, summary, series)
