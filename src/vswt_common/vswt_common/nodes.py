"""The table of vswt's nodes: what each one is, written once.

Every node has one :class:`NodeSpec`: its node class (rclpy, for a process or a composed
run), the ROS-free step it wraps (what the core engine steps, None for the clock and the
recorder), its console script, its settings dataclass (the schema of its parameter
section), the step topics it publishes and subscribes to (a function of its parameters
where they vary), the observers it needs and its rate. Derived from this table: the
launcher's node classes and topology (:func:`vswt_bringup.graph.node_endpoints`), the
parameter schemas of the laws, observers and wind sensors (:mod:`.schemas`), the observers
the launcher adds (:data:`.schemas_controllers.REQUIRED_OBSERVERS`), the core engine's law
steps, ``vswt replay --rerun``'s choices and outputs, and the node table of
docs/architecture.md (:func:`markdown_table`). Classes are named as ``"module:Class"`` and
imported only when asked for, so reading the table imports nothing of ROS.

Adding a built-in controller is its law module (settings dataclass + law), its node
module (a :class:`vswt_controller.controller_node.ControllerNode` with a ``step_class``),
one :func:`controller` row here and its console script (``vswt-<name>`` in the package's
setup.py); docs/architecture.md ("Adding a controller") has the recipe.
"""

from __future__ import annotations

import importlib
import sys
from collections.abc import Callable, Mapping
from dataclasses import dataclass

from . import topics

#: Step topics of a node: a tuple, or a function of the node's parameter values.
Topics = tuple[str, ...] | Callable[[Mapping], tuple[str, ...]]

#: The kinds of nodes, in pipeline order.
KINDS = ('infrastructure', 'wind', 'plant', 'measurement', 'observer', 'controller')


@dataclass(frozen=True)
class NodeSpec:
    """One node of vswt.

    Attributes
    ----------
    name : str
        Node name (and parameter section).
    node : str
        ``"module:Class"`` of its rclpy node.
    step : str or None
        ``"module:Class"`` of its ROS-free step (None: infrastructure, not stepped).
    kind : str
        One of :data:`KINDS`: ``'measurement'`` is the control side's wind.
    settings : str or None
        ``"module:Class"`` of the settings dataclass its parameters are generated from
        (:func:`vswt_common.parameters.schema_of`); None: a :class:`~.config.Param` list of
        :mod:`.schemas` (the infrastructure, the wind and the plant).
    publishes : tuple of str or callable
        The step topics it publishes, or a function of its parameter values returning
        them.
    subscribes : tuple of str, callable or None
        The step topics it subscribes to (likewise); None: those of its law step's
        ``inputs`` (a controller, :data:`vswt_controller.steps.INPUT_TOPICS`).
    observers : tuple of str
        The observers it needs in the graph (the launcher adds those a scenario omits).
    period_steps : int
        Its rate: it publishes every ``period_steps`` control steps (1: every step).
    """

    name: str
    node: str
    step: str | None
    kind: str
    settings: str | None = None
    publishes: Topics = ()
    subscribes: Topics | None = ()
    observers: tuple[str, ...] = ()
    period_steps: int = 1

    @property
    def script(self) -> str:
        """Console script of the node, ``vswt-<name>`` (what the launcher starts)."""
        return f'vswt-{self.name}'

    def endpoints(self, values: Mapping | None = None) -> tuple[list[str], list[str]]:
        """Return the step topics it publishes and those it subscribes to, given its values.

        ``values``: its parameter values (:attr:`vswt_common.lockstep.NodeSetup.values`);
        None or ``{}``: the defaults.
        """
        values = values or {}
        pubs = self.publishes(values) if callable(self.publishes) else self.publishes
        if self.subscribes is None:
            inputs_of = load('vswt_controller.steps:INPUT_TOPICS')
            subs = tuple(inputs_of[i] for i in load(self.step or '').inputs)
        else:
            subs = self.subscribes(values) if callable(self.subscribes) else self.subscribes
        return list(pubs), list(subs)


def _wind_publishes(values: Mapping) -> tuple[str, ...]:
    # /wind too only with wind_measurement "true" (publish_control_wind)
    return ((topics.TRUE_WIND, topics.WIND) if values.get('publish_control_wind', True)
            else (topics.TRUE_WIND,))


def _smo_subscribes(values: Mapping) -> tuple[str, ...]:
    subs = (topics.ROTOR_SPEED, topics.WIND, topics.COMMAND)
    return subs + ((topics.DISTURBANCE_ESTIMATE,) if values.get('disturbance_feedback')
                   else ())


def controller(name: str, node: str, step: str, settings: str,
               observers: tuple[str, ...] = ()) -> NodeSpec:
    """Return the row of a controller: it publishes /command from its law step's inputs."""
    return NodeSpec(name, node, step, 'controller', settings, (topics.COMMAND,), None,
                    observers)


_C = 'vswt_controller.'
_BOTH = ('smo', 'nfdo')

#: Every node, in the order a run starts them after the recorder.
NODES: dict[str, NodeSpec] = {s.name: s for s in (
    NodeSpec('clock', 'vswt_bringup.clock_node:ClockNode', None, 'infrastructure',
             publishes=(topics.CLOCK,)),
    NodeSpec('recorder', 'vswt_bringup.recorder_node:RecorderNode', None, 'infrastructure'),
    NodeSpec('wind', 'vswt_wind.wind_node:WindNode', 'vswt_wind.steps:WindStep', 'wind',
             publishes=_wind_publishes, subscribes=(topics.CLOCK,)),
    NodeSpec('plant', 'vswt_plant.plant_node:PlantNode', 'vswt_plant.steps:PlantStep', 'plant',
             publishes=(topics.ROTOR_SPEED, topics.PLANT_STATE),
             subscribes=(topics.TRUE_WIND, topics.COMMAND)),
    NodeSpec('anemometer', 'vswt_plant.anemometer_node:AnemometerNode',
             'vswt_plant.steps:AnemometerStep', 'measurement',
             'vswt_plant.anemometer:AnemometerParameters', (topics.WIND,),
             (topics.TRUE_WIND, topics.PLANT_STATE)),
    NodeSpec('wind_estimator', 'vswt_observers.wind_estimator_node:WindEstimatorNode',
             'vswt_observers.steps:WindEstimatorStep', 'measurement',
             'vswt_observers.wind_estimator:WindEstimatorParameters', (topics.WIND,),
             (topics.ROTOR_SPEED, topics.COMMAND)),
    NodeSpec('smo', 'vswt_observers.smo_node:SmoNode', 'vswt_observers.steps:SmoStep',
             'observer', 'vswt_observers.smo:SmoParameters', (topics.STATE_ESTIMATE,),
             _smo_subscribes),
    NodeSpec('nfdo', 'vswt_observers.nfdo_node:NfdoNode', 'vswt_observers.steps:NfdoStep',
             'observer', 'vswt_observers.nfdo:NfdoParameters', (topics.DISTURBANCE_ESTIMATE,),
             (topics.STATE_ESTIMATE, topics.WIND, topics.COMMAND)),
    controller('swtc', _C + 'swtc_node:SwtcNode', _C + 'steps:SwtcStep',
               _C + 'swtc:SwtcParameters'),
    controller('openloop', _C + 'openloop_node:OpenLoopNode', _C + 'steps:OpenLoopStep',
               _C + 'openloop:OpenLoopParameters'),
    controller('qsmc', _C + 'qsmc_node:QsmcNode', _C + 'steps:QsmcStep',
               _C + 'qsmc:QsmcParameters', _BOTH),
    controller('smc', _C + 'smc_node:SmcNode', _C + 'steps:SmcStep', _C + 'smc:SmcParameters',
               _BOTH),
    controller('pi', _C + 'pi_node:PiNode', _C + 'steps:PiStep', _C + 'pi:PiParameters'),
    controller('qft', _C + 'qft_node:QftNode', _C + 'steps:QftStep', _C + 'qft:QftParameters'),
    controller('rosco', _C + 'rosco_node:RoscoNode', _C + 'steps:RoscoStep',
               _C + 'discon:RoscoParameters'),
    controller('swtc_pi', _C + 'full_range_node:SwtcPiNode', _C + 'steps:SwtcPiStep',
               _C + 'full_range:SwtcPiParameters'),
    controller('qft_full', _C + 'full_range_node:QftFullNode', _C + 'steps:QftFullStep',
               _C + 'full_range:QftFullParameters'),
    controller('smc_full', _C + 'full_range_node:SmcFullNode', _C + 'steps:SmcFullStep',
               _C + 'full_range:SmcFullParameters', _BOTH),
    controller('qsmc_full', _C + 'full_range_node:QsmcFullNode', _C + 'steps:QsmcFullStep',
               _C + 'full_range:QsmcFullParameters', _BOTH),
)}

#: The built-in controllers, in the table's order.
CONTROLLER_NODES = tuple(n for n, s in NODES.items() if s.kind == 'controller')


def names_of(kind: str) -> tuple[str, ...]:
    """Return the nodes of ``kind`` (one of :data:`KINDS`), in the table's order."""
    return tuple(n for n, s in NODES.items() if s.kind == kind)


def settings_of(kind: str) -> dict[str, str]:
    """Return node -> ``"module:Class"`` of the settings of every node of ``kind``."""
    return {n: s.settings for n, s in NODES.items() if s.kind == kind and s.settings}


def register(spec: NodeSpec) -> None:
    """Add a node to the table (a law of your own, run as a built-in; see the module doc).

    Call it before :mod:`vswt_common.schemas` is imported: the schemas, the controllers and
    the observers the launcher knows are derived from the table when that module loads.

    Raises
    ------
    ValueError
        If the name is taken or the kind unknown.
    RuntimeError
        If :mod:`vswt_common.schemas` is already imported.
    """
    if spec.name in NODES:
        raise ValueError(f'node {spec.name!r} is already in the node table; choose another name')
    if spec.kind not in KINDS:
        raise ValueError(f'node {spec.name!r}: unknown kind {spec.kind!r}; choose one of '
                         f'{", ".join(KINDS)}')
    if 'vswt_common.schemas' in sys.modules:
        raise RuntimeError(f'register node {spec.name!r} before importing vswt_common.schemas '
                           f'(its tables are derived from the node table on import)')
    NODES[spec.name] = spec


def load(path: str):
    """Import and return the object named by ``"module:Name"``."""
    module, _, name = path.partition(':')
    return getattr(importlib.import_module(module), name)


def node_class(name: str):
    """Return the rclpy node class of node ``name`` (imports rclpy)."""
    return load(NODES[name].node)


def step_class(name: str):
    """Return the ROS-free step class of node ``name``."""
    step = NODES[name].step
    if step is None:
        raise KeyError(f'node {name!r} has no ROS-free step')
    return load(step)


def law_step_class(controller: str):
    """Return the law step of controller ``controller`` (a built-in or a registered one)."""
    if controller not in NODES or NODES[controller].kind != 'controller':
        raise KeyError(f'{controller!r} is not a built-in controller')
    return step_class(controller)


#: Parameter values under which every optional step topic is off, and on.
_OPTIONAL_OFF = {'publish_control_wind': False, 'disturbance_feedback': False}
_OPTIONAL_ON = {'publish_control_wind': True, 'disturbance_feedback': True}


def _topics_text(spec: NodeSpec, index: int) -> str:
    base = spec.endpoints(_OPTIONAL_OFF)[index]
    extra = [t for t in spec.endpoints(_OPTIONAL_ON)[index] if t not in base]
    return ', '.join([f'`{t}`' for t in base] + [f'`{t}` (by parameter)' for t in extra]) \
        or '-'


def markdown_table() -> str:
    """Return the node table of docs/architecture.md, generated from :data:`NODES`.

    Imports the controllers' law steps (ROS-free) for their inputs.
    """
    lines = ['| node | kind | publishes | subscribes | needs | settings |',
             '|---|---|---|---|---|---|']
    for spec in NODES.values():
        settings = f'`{spec.settings.rpartition(":")[2]}`' if spec.settings else 'schemas.py'
        lines.append(f'| `{spec.name}` | {spec.kind} | {_topics_text(spec, 0)} | '
                     f'{_topics_text(spec, 1)} | {", ".join(spec.observers) or "-"} | {settings} |')
    return '\n'.join(lines)
