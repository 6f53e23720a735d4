"""ROS parameter descriptors from the ``param()`` metadata of each node's schema.

Every parameter a vswt node declares has a description, a unit and a range in its
schema (:mod:`vswt_common.schemas`, :func:`vswt_common.parameters.param`). Declared with
a :class:`rcl_interfaces.msg.ParameterDescriptor` built from it, a full ROS 2 install's
``ros2 param describe`` and ``rqt_reconfigure`` show them, and any client reads them
through the node's ``describe_parameters`` service.

Every parameter is read-only: a node reads its parameters once, when it is built (the
launcher checks them all before any process starts), so a change mid-run would not act;
``ros2 param set`` is refused instead of silently ignored.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence

#: Largest and smallest values of a ROS integer parameter (int64).
INT64_MAX = 2 ** 63 - 1
INT64_MIN = -(2 ** 63)


def descriptor(param, value):
    """Return the :class:`ParameterDescriptor` of ``param`` (a :class:`~.config.Param`).

    ``description`` is the schema's text with its unit; ``additional_constraints`` the
    allowed values in words (:meth:`~.config.Param.range_text`); a float or integer
    parameter with a bound gets ``floating_point_range`` / ``integer_range`` (the other
    end open: +-inf, or the int64 limits; an exclusive minimum is stated in words only).
    """
    from rcl_interfaces.msg import FloatingPointRange, IntegerRange, ParameterDescriptor
    from rclpy.parameter import Parameter
    unit = f' [{param.units}]' if param.units else ''
    d = ParameterDescriptor(name=param.name, description=f'{param.description}{unit}',
                            additional_constraints=param.range_text(), read_only=True)
    d.type = Parameter.Type.from_parameter_value(value).value
    bounded = param.minimum is not None or param.maximum is not None
    if bounded and param.kind == 'float' and isinstance(value, float):
        d.floating_point_range = [FloatingPointRange(
            from_value=-math.inf if param.minimum is None else float(param.minimum),
            to_value=math.inf if param.maximum is None else float(param.maximum), step=0.0)]
    elif bounded and param.kind == 'int' and isinstance(value, int) \
            and not isinstance(value, bool):
        d.integer_range = [IntegerRange(
            from_value=INT64_MIN if param.minimum is None else int(math.ceil(param.minimum)),
            to_value=INT64_MAX if param.maximum is None else int(math.floor(param.maximum)),
            step=0)]
    return d


def declare_all(node, values: Mapping, schema: Sequence) -> None:
    """Declare every value of ``values`` on ``node`` with its schema's descriptor."""
    by_name = {p.name: p for p in schema}
    for name, value in values.items():
        p = by_name.get(name)
        if p is None:
            node.declare_parameter(name, value, ignore_override=True)
        else:
            node.declare_parameter(name, value, descriptor(p, value), ignore_override=True)
