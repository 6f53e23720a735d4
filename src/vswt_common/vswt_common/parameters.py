"""One definition per parameter: dataclass fields that are also ROS parameters.

A law's (or observer's) settings dataclass declares each of its ROS parameters once, as a
field made by :func:`param`: default, doc, unit, bounds, choices and length sit in the
field's metadata. Everything else is generated from that definition:

* :func:`schema_of` gives the :class:`~vswt_common.config.Param` list the launcher checks
  scenario files against, and from which the node declares its ROS parameters
  (:mod:`vswt_common.schemas`, :class:`vswt_common.lockstep.NodeSetup`);
* :func:`from_parameters` reads the node's validated parameter values into the dataclass;
* :func:`check_fields` checks a dataclass built in Python (``SwtcParameters(efficiency=2)``)
  against the same definitions, from its ``__post_init__``.

A field holding another settings dataclass whose parameters sit under a common prefix
(``rbfnn.width`` ... of :class:`vswt_controller.rbfnn.RbfSettings`) is made by
:func:`nested`. Fields made with :func:`dataclasses.field` or a plain default are not
ROS parameters. A dataclass may set a class attribute ``PARAM_TEXT`` (a mapping); its
values are filled into ``{name}`` placeholders of the docs and units of its fields (the
sliding-mode laws share fields whose docs name their own switched variable). A dataclass
whose ROS parameters all sit under one prefix (``anemometer.distance_constant`` ... of
:class:`vswt_plant.anemometer.AnemometerParameters`) sets a class attribute
``PARAM_PREFIX`` (``'anemometer.'``); :func:`schema_of` and :func:`from_parameters` use it
when no prefix is given. A parameter whose default is ``None`` is required (its value comes
from a parameter file); such a field needs ``kind=``.

Examples
--------
>>> @dataclass(frozen=True)
... class Gains:
...     kp: float = param(1.0, 'proportional gain', unit='1/s', minimum=0.0)
>>> [p.name for p in schema_of(Gains)]
['kp']
>>> from_parameters(Gains, {'kp': 2.0, 'region': 2})
Gains(kp=2.0)
"""

from __future__ import annotations

import dataclasses
from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

from .config import Param

#: Metadata key of a parameter field (value: :class:`ParamSpec`).
PARAM_KEY = 'vswt_param'
#: Metadata key of a nested settings field (value: :class:`NestedSpec`).
NESTED_KEY = 'vswt_nested'

_LIST_KINDS = ('float_list', 'str_list')


@dataclass(frozen=True)
class ParamSpec:
    """What :func:`param` stores in a field's metadata (see :class:`~.config.Param`)."""

    doc: str
    unit: str = ''
    minimum: float | None = None
    maximum: float | None = None
    exclusive_minimum: bool = False
    choices: tuple | None = None
    length: int | None = None
    kind: str | None = None
    name: str | None = None


@dataclass(frozen=True)
class NestedSpec:
    """What :func:`nested` stores in a field's metadata."""

    cls: type
    prefix: str


def _kind_of(default: Any) -> str:
    """Parameter kind of a default value (bool before int: bool is an int subclass)."""
    if isinstance(default, bool):
        return 'bool'
    if isinstance(default, int):
        return 'int'
    if isinstance(default, float):
        return 'float'
    if isinstance(default, str):
        return 'str'
    if isinstance(default, (list, tuple)):
        return 'str_list' if default and all(isinstance(v, str) for v in default) \
            else 'float_list'
    raise TypeError(f'no parameter kind for a default of type {type(default).__name__}; '
                    f'pass kind=')


def param(default: Any, doc: str, *, unit: str = '', minimum: float | None = None,
          maximum: float | None = None, exclusive_minimum: bool = False,
          choices: tuple | None = None, length: int | None = None, kind: str | None = None,
          name: str | None = None) -> Any:
    """Return a dataclass field that is also a ROS parameter of the node.

    Parameters
    ----------
    default : object
        Value when no parameter file sets it (a list default is stored as a tuple).
    doc : str
        What the value means, with its equation where there is one.
    unit : str, optional
        Physical unit, shown in error messages.
    minimum, maximum : float, optional
        Allowed range, inclusive unless ``exclusive_minimum``.
    exclusive_minimum : bool, optional
        The value must exceed ``minimum``.
    choices : tuple, optional
        Allowed values of a ``str`` (or ``str_list``) parameter.
    length : int, optional
        Required length of a list parameter.
    kind : str, optional
        Parameter type (:class:`~.config.Param` kinds); inferred from ``default``.
    name : str, optional
        ROS parameter name when it is not the field name (``'lambda'``, dotted names).

    Returns
    -------
    dataclasses.Field
    """
    spec = ParamSpec(doc, unit, minimum, maximum, exclusive_minimum,
                     None if choices is None else tuple(choices), length,
                     kind or _kind_of(default), name)
    if isinstance(default, list):
        default = tuple(default)
    return dataclasses.field(default=default, metadata={PARAM_KEY: spec})


def nested(cls: type, prefix: str) -> Any:
    """Return a field holding a ``cls`` whose parameters are named ``prefix.<name>``."""
    return dataclasses.field(default_factory=cls,
                             metadata={NESTED_KEY: NestedSpec(cls, prefix)})


def _items(cls: type, prefix: str):
    """Yield ``(field, ROS name, spec or None, nested spec or None)`` in field order."""
    for f in dataclasses.fields(cls):
        if PARAM_KEY in f.metadata:
            spec = f.metadata[PARAM_KEY]
            yield f, prefix + (spec.name or f.name), spec, None
        elif NESTED_KEY in f.metadata:
            yield f, prefix + f.metadata[NESTED_KEY].prefix + '.', None, f.metadata[NESTED_KEY]


def _prefix(cls: type, prefix: str | None) -> str:
    """``prefix``, or the class's ``PARAM_PREFIX`` (empty if it has none) when None."""
    return getattr(cls, 'PARAM_PREFIX', '') if prefix is None else prefix


def schema_of(cls: type, prefix: str | None = None) -> list[Param]:
    """Return the declared parameters of settings dataclass ``cls``, in field order.

    Parameters
    ----------
    cls : type
        A dataclass whose parameter fields are made by :func:`param` / :func:`nested`.
    prefix : str, optional
        Prepended to every name (used for nested settings); the class's ``PARAM_PREFIX``
        (or none) if omitted.
    """
    text = dict(getattr(cls, 'PARAM_TEXT', {}))
    return _schema(cls, _prefix(cls, prefix), text)


def _definition(f: Any, name: str, spec: Any, text: Mapping[str, Any]) -> Param:
    """Return the :class:`~.config.Param` of field ``f`` (its docs filled from ``text``)."""
    fill = (lambda s: s.format(**text)) if text else (lambda s: s)
    default = f.default
    if spec.kind in _LIST_KINDS and default is not None:
        default = list(default)
    return Param(name, spec.kind, default, fill(spec.doc), fill(spec.unit), spec.minimum,
                 spec.maximum, spec.exclusive_minimum, spec.choices, spec.length)


def _schema(cls: type, prefix: str, text: Mapping[str, Any]) -> list[Param]:
    params: list[Param] = []
    for f, name, spec, sub in _items(cls, prefix):
        if sub is not None:
            params.extend(_schema(sub.cls, name, text))
        else:
            params.append(_definition(f, name, spec, text))
    return params


def from_parameters(cls: type, values: Mapping[str, Any], prefix: str | None = None) -> Any:
    """Return a ``cls`` built from ROS parameter values (dotted names).

    Names ``cls`` does not declare (``control_period``, ``region``, ``turbine.*``, ...)
    are ignored; a parameter without a value keeps the field's default. List values
    become tuples (the settings dataclasses are frozen). ``prefix`` is as in
    :func:`schema_of`.
    """
    kwargs: dict[str, Any] = {}
    for f, name, _spec, sub in _items(cls, _prefix(cls, prefix)):
        if sub is not None:
            kwargs[f.name] = from_parameters(sub.cls, values, name)
        elif name in values:
            value = values[name]
            kwargs[f.name] = tuple(value) if isinstance(value, list) else value
    return cls(**kwargs)


def check_fields(obj: Any, where: str, prefix: str | None = None) -> None:
    """Check and convert the parameter fields of settings dataclass ``obj`` in place.

    Each field made by :func:`param` is checked against its own definition (kind, bounds,
    choices, length: :meth:`~vswt_common.config.Param.check`), as a parameter file's value
    is; an ``int`` given for a ``float`` becomes a float and a list a tuple. Nested
    settings check themselves. Call it from ``__post_init__`` of a frozen dataclass.

    Parameters
    ----------
    obj : dataclass instance
        Its parameter fields are replaced by their checked values.
    where : str
        Start of the error message, e.g. ``'swtc'``.
    prefix : str, optional
        As in :func:`schema_of`: of the names in the message (``'rbfnn.'``).

    Raises
    ------
    vswt_common.config.ConfigError
        (a ValueError) ``'<where>: <name> = <value> is invalid: must be ...'``.
    """
    cls = type(obj)
    text = dict(getattr(cls, 'PARAM_TEXT', {}))
    for f, name, spec, sub in _items(cls, _prefix(cls, prefix)):
        if sub is not None:
            continue
        checked = _definition(f, name, spec, text).check(getattr(obj, f.name), where)
        object.__setattr__(obj, f.name, tuple(checked) if isinstance(checked, list)
                           else checked)
