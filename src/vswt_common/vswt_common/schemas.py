"""The declared parameters of every vswt node, in one place.

Nodes declare their ROS parameters from these lists and the launcher checks scenario
files against them before it starts a process, so a parameter is described, typed and
range-checked exactly once. The parameters of a controller, an observer or a
wind-measurement node are the fields of its model's settings dataclass
(:mod:`vswt_common.parameters`: doc, unit, range in the field's metadata), named in
:data:`CONTROLLER_PARAMETERS` / :data:`OBSERVER_PARAMETERS` /
:data:`~.schemas_wind_measurement.WIND_MEASUREMENT_PARAMETERS` and imported on first use
(vswt_common does not import the law packages, they import it). The infrastructure nodes
(clock, recorder, wind, plant), which have no settings dataclass, and the common and
launcher settings are :class:`Param` lists here. Turbine numbers (``turbine.*``, Table
A1) are checked by :class:`vswt_common.turbine.TurbineParameters`.
"""

from __future__ import annotations

import importlib
from collections.abc import Iterator, Mapping
from collections.abc import Set as AbstractSet

from .config import Param
from .nodes import settings_of
from .parameters import schema_of
from .schemas_wind_measurement import WIND_MEASUREMENT_PARAMETERS, WIND_MEASUREMENTS

#: Controller node name (= console script ``vswt-<name>``) -> ``module:Class`` of the
#: settings dataclass its parameters are generated from (the node table's ``settings``).
CONTROLLER_PARAMETERS = settings_of('controller')

#: Observer node name -> ``module:Class`` of its settings dataclass, in pipeline order.
OBSERVER_PARAMETERS = settings_of('observer')

CONTROLLERS = tuple(CONTROLLER_PARAMETERS)
"""Controller nodes the launcher knows, by node name (= console script ``vswt-<name>``)."""

EXTERNAL = 'external'
"""The controller name of a run whose controller the user brings (``--controller external``,
``--controller-cmd``)."""

OBSERVERS = tuple(OBSERVER_PARAMETERS)
"""Observer nodes a scenario may add (``vswt.observers``), in pipeline order."""

#: What the scenario's ``wind.plant_wind`` may say: the wind the plant's aerodynamics take.
PLANT_WINDS = ('rotor_effective', 'hub_point')

WIND_PROFILES = ('constant', 'step', 'ramp', 'sinusoid', 'csv', 'turbulence', 'eog', 'hh', 'bts')

#: Parameters every node may read; they sit in the scenario's ``/**`` section.
COMMON = [
    Param('control_period', 'float', 0.01, 'control (and lockstep) period; commands are held '
          'over it (zero-order hold)', 's', minimum=0.0, exclusive_minimum=True, maximum=1.0),
    Param('uncertainty', 'bool', False, 'friction (19) and disturbance d(t) act on the plant'),
    Param('region', 'int', 2, 'operating region: 2 torque control, 3 pitch control',
          minimum=2, maximum=3),
]

#: Launcher-only settings, in the scenario's ``vswt`` section (no node has that name).
LAUNCHER = [
    Param('controller', 'str', 'swtc', 'controller node of the run; "external": a node the '
          'user starts (any language) publishing /command', choices=CONTROLLERS + (EXTERNAL,)),
    Param('external_publishes', 'str_list', ['/command'], 'step topics an external controller '
          'publishes, each every step (or "/topic@N": every N steps); expected and recorded'),
    Param('observers', 'str_list', [], 'observer nodes of the run, in pipeline order '
          '(smo, nfdo)', choices=OBSERVERS),
    Param('controller_node', 'str', '', "node name of the user's controller (external or "
          '--controller-cmd; default: --controller-name): its section of the parameter '
          'files (NODE: ros__parameters: ...) is passed to it and checked against what it '
          'declares before step 0'),
    Param('description', 'str', '', 'one line shown in the run summary'),
    Param('wind_measurement', 'str', 'true', 'the control side\'s /wind: "true" the free '
          'wind (the paper\'s idealisation), "anemometer" a nacelle anemometer, "estimator" '
          'a rotor-effective wind estimate (docs/wind_measurement.md)',
          choices=WIND_MEASUREMENTS),
    Param('progress_margin', 'float', 5.0, 'wall time beyond the clock\'s step timeout (before '
          'step 0: its discovery timeout) that the progress of the clock or the recorder may '
          'stand still before the launcher stops the run as frozen', 's', minimum=0.0),
]

CLOCK = [
    Param('horizon', 'float', 100.0, 'simulated time of the run', 's',
          minimum=0.0, exclusive_minimum=True),
    Param('step_timeout', 'float', 20.0, 'wall time a node may take for one step before '
          'the run is aborted', 's', minimum=0.0, exclusive_minimum=True),
    Param('discovery_timeout', 'float', 60.0, 'wall time to wait for every node to be '
          'ready before step 0', 's', minimum=0.0, exclusive_minimum=True),
    Param('step_topics', 'str_list', [], 'topics expected at every step ("/topic@N": every '
          'N steps); the recorder must hold them all'),
    Param('gate_topic', 'str', '/command', 'the last topic of the chain: its message of t_k '
          'ends step k for the graph (empty: none)'),
    Param('publishers', 'str_list', [], 'expected publishers before step 0, "topic=node" '
          '("topic=*": any node)'),
    Param('subscribers', 'str_list', [], 'expected subscriptions before step 0, "topic=node"'),
    Param('reoffer_period', 'float', 1.0, 'wall time without progress at steps 0-1 after '
          'which /clock of those steps is published again (a sample lost at discovery)', 's',
          minimum=0.0, exclusive_minimum=True),
    Param('recorder', 'str', '', 'node name of the recorder, empty for none'),
    Param('last_step_node', 'str', '', 'node whose work on the last step goes on after its '
          'last output (the plant integrates the last command): the run completes once it '
          'says on /vswt/events that it finished that step (empty: none)'),
    Param('recorder_window', 'int', 10, 'steps the recorder may lag behind the graph',
          minimum=1, maximum=50),
    Param('progress', 'bool', True, 'print a progress bar on stderr'),
    Param('stats_file', 'str', '', 'JSON file the clock writes its step count and wall time '
          'to when it stops (empty: none)'),
    Param('progress_file', 'str', '', 'file the clock keeps the steps completed in, for the '
          "launcher's watch on a frozen clock (empty: none)"),
    Param('realtime_factor', 'float', 0.0, 'pace the steps against the wall clock: step k '
          'starts no earlier than t0 + k T / factor (0: as fast as the graph goes)',
          minimum=0.0),
    Param('realtime_spin_us', 'float', 300.0, 'paced runs: sleep until this long before a '
          "step's deadline, then spin (absorbs the sleep's wake-up latency)",
          minimum=0.0, maximum=10000.0),
    Param('timing_topic', 'str', '/vswt/step_timing', 'topic of the per-step timings of a '
          'paced run (lateness, overrun), recorded in the bag'),
    Param('check_node', 'str', '', "the user's controller node whose parameters the clock "
          'checks before step 0 (its list_parameters service; empty: none)'),
    Param('check_parameters', 'str_list', [], 'the names its section sets, each "name=file" '
          '(the parameter file that sets it)'),
    Param('parameter_check_timeout', 'float', 5.0, "wall time the user's node has, once the "
          'rest of the graph is ready, to appear and answer list_parameters; a node that '
          'does not answer (no parameter services) is a warning and the run goes on', 's',
          minimum=0.0, exclusive_minimum=True),
]

RECORDER = [
    Param('bag_dir', 'str', None, 'directory of the rosbag2 bag to write (must not exist)'),
    Param('topics', 'str_list', [], 'topics that must be recorded (waited for before step 0)'),
    Param('all_topics', 'bool', True, 'also record every other topic that appears'),
    Param('exclude', 'str_list', ['/vswt/recorder_ack'], 'topics never recorded'),
    Param('compression', 'str', 'zstd', 'MCAP chunk compression', choices=('zstd', 'lz4', 'none')),
    Param('step_topics', 'str_list', [], 'topics expected at every step ("/topic@N": every '
          'N steps), counted by stamp: a step is recorded when each has its message'),
    Param('ack_every', 'int', 5, 'acknowledge every n-th completely recorded step (and the '
          'last) on /vswt/recorder_ack', minimum=1),
    Param('steps', 'int', 0, 'steps of the run (the last is always acknowledged); 0: '
          'acknowledge every step', minimum=0),
    Param('live_port', 'int', -1, 'TCP port of the live Foxglove WebSocket view (0: any free '
          'port, -1: no live view)', minimum=-1, maximum=65535),
    Param('live_host', 'str', '127.0.0.1', 'address the live view binds to'),
    Param('live_rate', 'float', 20.0, 'highest rate streamed per topic to the live view '
          '(simulated time; the bag keeps every message)', 'Hz', minimum=0.0,
          exclusive_minimum=True),
    Param('progress_file', 'str', '', 'file the recorder keeps the steps it holds completely '
          "in, for the launcher's watch on a frozen recorder (empty: none)"),
    Param('live_stats_file', 'str', '', 'JSON file the recorder writes the live view\'s '
          'counts to when it stops (empty: none)'),
    Param('live_turbine_file', 'str', '', 'turbine file for the live rotor-speed reference '
          '(empty: no reference channel)'),
]

WIND = [
    Param('profile', 'str', 'sinusoid', 'wind profile', choices=WIND_PROFILES),
    Param('publish_control_wind', 'bool', True, 'also publish the true wind on /wind for '
          'the control side (set by the launcher: wind_measurement "true")'),
    Param('plant_wind', 'str', 'rotor_effective', 'the wind the plant\'s aerodynamics take: '
          '"rotor_effective" the mean over the rotor disk of radius turbine.rotor_radius, '
          '"hub_point" the hub point\'s (the same for every profile but turbulence and bts; '
          'docs/rotor_wind.md)', choices=PLANT_WINDS),
    Param('constant.speed', 'float', 7.0, 'constant wind speed', 'm/s', minimum=0.0),
    Param('step.initial_speed', 'float', 7.0, 'wind speed before the step', 'm/s', minimum=0.0),
    Param('step.final_speed', 'float', 9.0, 'wind speed after the step', 'm/s', minimum=0.0),
    Param('step.step_time', 'float', 10.0, 'time of the step', 's', minimum=0.0),
    Param('ramp.start_speed', 'float', 5.0, 'wind speed before the ramp', 'm/s', minimum=0.0),
    Param('ramp.end_speed', 'float', 11.0, 'wind speed after the ramp', 'm/s', minimum=0.0),
    Param('ramp.start_time', 'float', 10.0, 'start of the ramp', 's', minimum=0.0),
    Param('ramp.end_time', 'float', 60.0, 'end of the ramp', 's', minimum=0.0),
    Param('sinusoid.mean', 'float', 7.0, 'mean of mean + amplitude sin(frequency t + phase)',
          'm/s', minimum=0.0),
    Param('sinusoid.amplitude', 'float', 4.0, 'amplitude of the sinusoid', 'm/s', minimum=0.0),
    Param('sinusoid.frequency', 'float', 0.1, 'angular frequency of the sinusoid', 'rad/s',
          minimum=0.0),
    Param('sinusoid.phase', 'float', 0.0, 'phase of the sinusoid', 'rad'),
    Param('csv.file', 'str', '', 'CSV file with header "time,wind_speed" (s, m/s)'),
    # IEC 61400-1 ed.3 normal turbulence model, Kaimal spectrum (docs/wind.md)
    Param('turbulence.mean_speed', 'float', 11.4, 'mean hub-height wind speed V_hub',
          'm/s', minimum=0.0, exclusive_minimum=True),
    Param('turbulence.turbulence_class', 'str', 'A', 'turbulence category: I_ref = '
          '0.16 (A), 0.14 (B), 0.12 (C); sigma_1 = I_ref (0.75 V_hub + 5.6)',
          choices=('A', 'B', 'C')),
    Param('turbulence.seed', 'int', 0, 'seed of numpy.random.default_rng for the phases; '
          'the same seed gives the same series', minimum=0),
    Param('turbulence.duration', 'float', 600.0, 'length of the generated series, a whole '
          'multiple of time_step; the wind repeats with this period (sigma_1 is a 10-min '
          'value: a shorter run uses the start of the series)', 's', minimum=600.0),
    Param('turbulence.time_step', 'float', 0.01, 'sample spacing of the generated series '
          '(linear interpolation in between)', 's', minimum=0.0, exclusive_minimum=True),
    Param('turbulence.hub_height', 'float', 90.0, 'hub height z_hub: Lambda_1 = 0.7 '
          'min(z_hub, 60 m), L_1 = 8.1 Lambda_1', 'm', minimum=0.0, exclusive_minimum=True),
    # IEC 61400-1 ed.3 6.3.2.2 extreme operating gust (docs/wind.md)
    Param('eog.mean_speed', 'float', 11.4, 'hub-height wind speed V_hub outside the gust',
          'm/s', minimum=0.0),
    Param('eog.wind_class', 'str', 'I', 'wind turbine class: V_ref = 50 (I), 42.5 (II), '
          '37.5 (III) m/s; V_e1 = 0.8 * 1.4 V_ref', choices=('I', 'II', 'III')),
    Param('eog.turbulence_class', 'str', 'A', 'turbulence category of sigma_1: I_ref = '
          '0.16 (A), 0.14 (B), 0.12 (C)', choices=('A', 'B', 'C')),
    Param('eog.rotor_diameter', 'float', 126.0, 'rotor diameter D (2 R, R = 63 m)', 'm',
          minimum=0.0, exclusive_minimum=True),
    Param('eog.hub_height', 'float', 90.0, 'hub height z_hub: Lambda_1 = 0.7 min(z_hub, '
          '60 m)', 'm', minimum=0.0, exclusive_minimum=True),
    Param('eog.start_time', 'float', 10.0, 'time the gust starts', 's', minimum=0.0),
    Param('eog.gust_duration', 'float', 10.5, 'duration T of the gust', 's', minimum=0.0,
          exclusive_minimum=True),
    # Wind files (docs/wind.md)
    Param('hh.file', 'str', '', 'OpenFAST/InflowWind uniform wind file (.hh): hub speed + '
          'gust speed columns are used'),
    Param('bts.file', 'str', '', 'TurbSim binary full-field file (.bts): u at the grid '
          'point nearest the hub, and its mean over the grid points inside the rotor disk'),
]

PLANT = [
    Param('initial_state', 'float_list', [1.26, 122.22, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0],
          'x(0) of eq. (22): omega_r [rad/s], omega_g [rad/s], delta [rad], xi [m], '
          'xi_dot [m/s], theta [deg], theta_dot [deg/s], T_g [N m]', length=8),
    Param('substeps', 'int', 4, 'RK4 steps per control period', minimum=1, maximum=1000),
    Param('steps', 'int', 0, 'steps of the run (set by the launcher): once the command of '
          'the last one is integrated without a fault, the plant says so on /vswt/events '
          '(0: never)', minimum=0),
    Param('max_rotor_speed', 'float', 2.5, 'overspeed limit: the run stops with a fault '
          'above it (about twice the rated 1.26 rad/s)', 'rad/s', minimum=0.0,
          exclusive_minimum=True),
    Param('min_rotor_speed', 'float', 0.0, 'stall limit: the run stops with a fault when '
          'omega_r falls below it (a rotor stopping or turning backwards leaves the model: '
          'eq. (1) is singular at 0 and the generator would be motoring)', 'rad/s'),
    Param('command_limits', 'str', 'fault', 'a Command outside the actuator limits of '
          'config/turbine.yaml: "fault" stops the run (controllers saturate their own '
          'output), "saturate" clips it and flags PlantState.command_saturated',
          choices=('fault', 'saturate')),
    Param('friction.coulomb', 'float', 0.001, 'F_c of eq. (19)', 'N m', minimum=0.0),
    Param('friction.stiction', 'float', 0.001, 'F_s of eq. (19)', 'N m', minimum=0.0),
    Param('friction.viscous', 'float', 0.001, 'F_v of eq. (19)', 'N m s/rad', minimum=0.0),
    Param('friction.stiction_velocity', 'float', 0.001, 'v_s of eq. (19)', 'rad/s',
          minimum=0.0, exclusive_minimum=True),
    Param('disturbance.amplitude', 'float', 0.1, 'amplitude of d(t) = a sin(w t)',
          'state-derivative units', minimum=0.0),
    Param('disturbance.frequency', 'float', 0.5, 'w of d(t) = a sin(w t)', 'rad/s', minimum=0.0),
    Param('disturbance.gains', 'float_list', [1.0] * 8, 'how d(t) enters each of the 8 state '
          'derivatives (the paper: all ones)', length=8),
]


def settings_class(node_name: str) -> type:
    """Return the settings dataclass of controller, observer or wind sensor ``node_name``."""
    target = {**CONTROLLER_PARAMETERS, **OBSERVER_PARAMETERS,
              **WIND_MEASUREMENT_PARAMETERS}[node_name]
    module, _, name = target.partition(':')
    return getattr(importlib.import_module(module), name)


class _NodeSchemas(Mapping[str, list]):
    """Node name -> declared parameters; a law's list is generated from its dataclass."""

    def __init__(self, fixed: dict[str, list[Param]], generated: tuple[str, ...]):
        self._fixed = fixed
        self._names = tuple(fixed) + generated

    def __getitem__(self, node_name: str) -> list[Param]:
        if node_name in self._fixed:
            return self._fixed[node_name]
        if node_name not in self._names:
            raise KeyError(node_name)
        return schema_of(settings_class(node_name))

    def __iter__(self) -> Iterator[str]:
        return iter(self._names)

    def __len__(self) -> int:
        return len(self._names)


_INFRASTRUCTURE = {'clock': CLOCK, 'recorder': RECORDER, 'wind': WIND, 'plant': PLANT}
#: Node name -> declared parameters (besides COMMON and, where used, turbine.*).
NODE_SCHEMAS: Mapping[str, list[Param]] = _NodeSchemas(
    _INFRASTRUCTURE, CONTROLLERS + OBSERVERS + tuple(WIND_MEASUREMENT_PARAMETERS))

#: Nodes that read the turbine parameters ``turbine.*``.
USES_TURBINE = ({'plant', 'wind'} | set(CONTROLLERS) | set(OBSERVERS)
                | set(WIND_MEASUREMENT_PARAMETERS))


def schema_for(node_name: str) -> list[Param]:
    """Every parameter node ``node_name`` declares, common ones included."""
    try:
        own = NODE_SCHEMAS[node_name]
    except KeyError:
        raise KeyError(f'no parameter schema for node {node_name!r}') from None
    return COMMON + own


class _ParameterNames(AbstractSet[str]):
    """Names any node declares, the law modules imported only when first needed.

    A name of the common or infrastructure parameters is found without importing any law,
    so a node checking the ``/**`` keys of its files does not load every other node's law.
    """

    def __init__(self) -> None:
        self._fixed = {p.name for p in COMMON}
        for params in _INFRASTRUCTURE.values():
            self._fixed.update(p.name for p in params)
        self._all: set[str] | None = None

    def _names(self) -> set[str]:
        if self._all is None:
            names = set(self._fixed)
            for params in NODE_SCHEMAS.values():
                names.update(p.name for p in params)
            self._all = names
        return self._all

    def __contains__(self, name: object) -> bool:
        return name in self._fixed or name in self._names()

    def __iter__(self) -> Iterator[str]:
        return iter(self._names())

    def __len__(self) -> int:
        return len(self._names())


def all_parameter_names() -> AbstractSet[str]:
    """Names any node declares (for checking wildcard sections), a set built when needed."""
    return _ParameterNames()
