"""A law of the test's own, run as a built-in controller: the recipe of docs/architecture.md.

Importing this package adds its row to the node table (:func:`vswt_common.nodes.register`),
before anything imports :mod:`vswt_common.schemas`; the law module is :mod:`.law` (settings
dataclass and law step, ROS-free), the node module :mod:`.node` (its console script's
``main``). tests/integration/test_node_table_recipe.py runs it through the graph.
"""

from vswt_common import nodes

#: The controller's node name (and parameter section).
NAME = 'constant_torque'

nodes.register(nodes.controller(NAME, f'{__name__}.node:ConstantTorqueNode',
                                f'{__name__}.law:ConstantTorqueStep',
                                f'{__name__}.law:ConstantTorqueParameters'))
