"""The table of vswt's nodes: what each one is, written once.

Every built-in node has one :class:`NodeSpec`: its node class (rclpy, for a process or a
composed run), the ROS-free step it wraps (what the core engine steps, None for the clock
and the recorder) and its console script. The launcher's classes (``launch.NODE_CLASSES``)
and the core engine's law steps are derived from this table; the classes are named as
``"module:Class"`` and imported only when asked for, so reading the table imports nothing
of ROS.
"""

from __future__ import annotations

import importlib
from dataclasses import dataclass


@dataclass(frozen=True)
class NodeSpec:
    """One built-in node.

    Attributes
    ----------
    name : str
        Node name (and parameter section).
    node : str
        ``"module:Class"`` of its rclpy node.
    step : str or None
        ``"module:Class"`` of its ROS-free step (None: infrastructure, not stepped).
    kind : str
        ``'infrastructure'``, ``'wind'``, ``'plant'``, ``'measurement'`` (the control
        side's wind), ``'observer'`` or ``'controller'``.
    """

    name: str
    node: str
    step: str | None
    kind: str

    @property
    def script(self) -> str:
        """Console script of the node, ``vswt-<name>`` (what the launcher starts)."""
        return f'vswt-{self.name}'


#: Every built-in node, in the order a run starts them after the recorder.
NODES: dict[str, NodeSpec] = {s.name: s for s in (
    NodeSpec('clock', 'vswt_bringup.clock_node:ClockNode', None, 'infrastructure'),
    NodeSpec('recorder', 'vswt_bringup.recorder_node:RecorderNode', None, 'infrastructure'),
    NodeSpec('wind', 'vswt_wind.wind_node:WindNode', 'vswt_wind.steps:WindStep', 'wind'),
    NodeSpec('plant', 'vswt_plant.plant_node:PlantNode', 'vswt_plant.steps:PlantStep', 'plant'),
    NodeSpec('anemometer', 'vswt_plant.anemometer_node:AnemometerNode',
          'vswt_plant.steps:AnemometerStep', 'measurement'),
    NodeSpec('wind_estimator', 'vswt_observers.wind_estimator_node:WindEstimatorNode',
          'vswt_observers.steps:WindEstimatorStep', 'measurement'),
    NodeSpec('smo', 'vswt_observers.smo_node:SmoNode', 'vswt_observers.steps:SmoStep',
          'observer'),
    NodeSpec('nfdo', 'vswt_observers.nfdo_node:NfdoNode', 'vswt_observers.steps:NfdoStep',
          'observer'),
    NodeSpec('swtc', 'vswt_controller.swtc_node:SwtcNode', 'vswt_controller.steps:SwtcStep',
          'controller'),
    NodeSpec('qsmc', 'vswt_controller.qsmc_node:QsmcNode', 'vswt_controller.steps:QsmcStep',
          'controller'),
    NodeSpec('smc', 'vswt_controller.smc_node:SmcNode', 'vswt_controller.steps:SmcStep',
          'controller'),
    NodeSpec('pi', 'vswt_controller.pi_node:PiNode', 'vswt_controller.steps:PiStep',
          'controller'),
    NodeSpec('qft', 'vswt_controller.qft_node:QftNode', 'vswt_controller.steps:QftStep',
          'controller'),
    NodeSpec('swtc_pi', 'vswt_controller.full_range_node:SwtcPiNode',
             'vswt_controller.steps:SwtcPiStep', 'controller'),
    NodeSpec('qft_full', 'vswt_controller.full_range_node:QftFullNode',
             'vswt_controller.steps:QftFullStep', 'controller'),
    NodeSpec('smc_full', 'vswt_controller.full_range_node:SmcFullNode',
             'vswt_controller.steps:SmcFullStep', 'controller'),
    NodeSpec('qsmc_full', 'vswt_controller.full_range_node:QsmcFullNode',
             'vswt_controller.steps:QsmcFullStep', 'controller'),
    NodeSpec('openloop', 'vswt_controller.openloop_node:OpenLoopNode',
          'vswt_controller.steps:OpenLoopStep', 'controller'),
    NodeSpec('rosco', 'vswt_controller.rosco_node:RoscoNode', 'vswt_controller.steps:RoscoStep',
          'controller'),
)}

#: The built-in controllers, in the table's order.
CONTROLLER_NODES = tuple(n for n, s in NODES.items() if s.kind == 'controller')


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
    """Return the law step of built-in controller ``controller``."""
    if controller not in CONTROLLER_NODES:
        raise KeyError(f'{controller!r} is not a built-in controller')
    return step_class(controller)
