"""The graph of one run: which nodes run, with which parameters, wired how.

Derived from the scenario (its parameter files and the command line's options) and the
node table (:mod:`vswt_common.nodes`): the nodes of the run (:attr:`Graph.control_nodes`),
every parameter checked against its schema before anything starts, the command-line
checks that need the scenario, and the parameters the launcher adds (``launch.yaml``: the
step topics, the publishers and subscribers the clock waits for, the recorder's topics).
Nothing here starts a process (:mod:`.supervisor`) or reads a bag (:mod:`.run_summary`).
"""

from __future__ import annotations

import os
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

from .progress import progress_path

__all__ = ['BAG_CHOICES', 'CONTROLLER_PROCESS', 'ENGINES', 'Graph', 'NODE_CLASSES',
           'NoAliasDumper', 'RECORDED_TOPICS', 'RunOptions', 'find_config', 'node_class',
           'node_endpoints', 'topic_of', 'write_params_file']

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

    From the node table (:meth:`vswt_common.nodes.NodeSpec.endpoints`: a controller's law
    inputs, the wind's ``publish_control_wind``, the SMO's ``disturbance_feedback``): what
    the clock waits for in the ROS graph before step 0 and what the recorder counts at
    every step.
    """
    return NODES[name].endpoints(values)


#: The engines a run can take: the node graph (the product) or the ROS-free core engine.
ENGINES = ('graph', 'core')
#: When the core engine also writes the bag of a run (a graph run always does).
BAG_CHOICES = ('never', 'always', 'failed')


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
        self.launcher = validate_node_parameters(
            'vswt', sources, schemas.COMMON + schemas.LAUNCHER,
            known_elsewhere=schemas.all_parameter_names(), prefixes_elsewhere=('turbine.',))
        user = options.controller_cmd is not None or (
            options.controller or self.launcher['controller']) == schemas.EXTERNAL
        #: the user's controller node, whose section the files may hold (None: no such node)
        self.user_node = (self.launcher['controller_node'] or options.controller_label or None) \
            if user else None
        self._check_sections(self.user_node)
        #: parameter name -> the file whose user_node section sets it (later files win);
        #: the clock checks them against what the node declares before step 0
        self.user_sets: dict[str, str] = {}
        for source in sources if self.user_node else ():
            for section, values in source.sections.items():
                if section.lstrip('/') == self.user_node:
                    self.user_sets.update(dict.fromkeys(values, source.path))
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
        measured_by = WIND_MEASUREMENT_NODES[self.wind_measurement]
        measuring = [] if measured_by == 'wind' else [measured_by]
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

        ``user_node``: the node name of a user's controller (``--controller-name`` or
        ``vswt.controller_node``); its section is passed to it with the run's files and
        checked by the clock against what the node declares once it is up
        (:mod:`.param_check`).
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
        if self.user_sets:
            from .param_check import sets_entries
            sections.setdefault('clock', {'ros__parameters': {}})['ros__parameters'].update(
                check_node=self.user_node, check_parameters=sets_entries(self.user_sets))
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
            subscribers=subscribers + [f'{topic_of(t)}=recorder' for t in step_topics],
            gate_topic=topics.COMMAND, recorder='recorder', progress=progress,
            stats_file=stats_file,
            progress_file=progress_path(os.path.dirname(bag_dir), 'clock'))
        recorded = list(RECORDED_TOPICS)
        for topic in [topic_of(t) for t in step_topics]:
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
            topic = topic_of(entry, 'vswt.external_publishes')
            if topic not in [topic_of(t) for t in step_topics]:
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


def topic_of(entry: str, where: str = 'step_topics') -> str:
    """Return the topic of a step-topic entry ``"/topic"`` or ``"/topic@N"``."""
    return topics.step_topic_period(entry, where)[0]


class NoAliasDumper(yaml.SafeDumper):
    """rcl's parameter-file parser rejects YAML anchors and aliases."""

    def ignore_aliases(self, data):
        """Write every value in full (never an alias)."""
        return True


def write_params_file(path: str, sections: dict) -> None:
    """Write the parameter sections ``sections`` to ``path`` as rcl reads them (no aliases)."""
    with open(path, 'w', encoding='utf-8') as f:
        yaml.dump(sections, f, Dumper=NoAliasDumper, sort_keys=False)
