"""ROS 2 parameter files: reading, merging and validating them without a ROS runtime.

Every vswt parameter file is in the ``--ros-args --params-file`` layout::

    /**:                       # every node
      ros__parameters:
        control_period: 0.01
    plant:                     # the node named "plant"
      ros__parameters:
        initial_state: [1.26, 122.22, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0]

Nested mappings become dotted names (``turbine: {rotor_radius: 63.0}`` is the parameter
``turbine.rotor_radius``), as in rcl. The same files are handed to the nodes by the
launcher, and checked here first, so that a typo stops the run before any process
starts, with one line naming the file, the key and the fix.
"""

from __future__ import annotations

import math
import os
from collections.abc import Container, Iterable, Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any

import yaml

WILDCARD_SECTIONS = ('/**', '**')
ROS_PARAMETERS = 'ros__parameters'


class ConfigError(ValueError):
    """A parameter file or value is wrong. The message is one line: problem and fix."""


@dataclass(frozen=True)
class Param:
    """One declared parameter of a node.

    Parameters
    ----------
    name : str
        Dotted parameter name, e.g. ``sinusoid.mean``.
    kind : {'float', 'int', 'bool', 'str', 'float_list', 'str_list'}
        Value type. Integers are accepted where a float is expected.
    default : object
        Value used when no file sets it. ``None`` makes the parameter required.
    description : str
        What the value means, with its equation where there is one.
    units : str
        Physical unit, shown in error messages.
    minimum, maximum : float, optional
        Allowed range (inclusive unless ``exclusive_minimum``).
    choices : tuple, optional
        Allowed values of a ``str`` parameter.
    length : int, optional
        Required length of a list parameter.
    """

    name: str
    kind: str
    default: Any
    description: str
    units: str = ''
    minimum: float | None = None
    maximum: float | None = None
    exclusive_minimum: bool = False
    choices: tuple | None = None
    length: int | None = None

    def range_text(self) -> str:
        """Describe the allowed values (choices, bounds, length) for an error message."""
        parts = []
        if self.choices is not None:
            return 'one of ' + ', '.join(repr(c) for c in self.choices)
        if self.minimum is not None:
            parts.append(('> ' if self.exclusive_minimum else '>= ') + f'{self.minimum:g}')
        if self.maximum is not None:
            parts.append(f'<= {self.maximum:g}')
        text = ' and '.join(parts) if parts else 'a ' + self.kind.replace('_', ' ')
        if self.length is not None:
            text = f'{self.length} values, each ' + text
        return text + (f' [{self.units}]' if self.units else '')

    def check(self, value: Any, where: str) -> Any:
        """Return ``value`` converted to this parameter's type, or raise ConfigError."""
        def fail(reason: str) -> ConfigError:
            return ConfigError(f'{where}: {self.name} = {value!r} is invalid: {reason}')

        if self.kind in ('float_list', 'str_list'):
            if not isinstance(value, (list, tuple)):
                raise fail(f'must be a list ({self.range_text()})')
            if self.length is not None and len(value) != self.length:
                raise fail(f'must have {self.length} values, has {len(value)}')
            scalar = Param(self.name, self.kind[:-5], None, self.description, self.units,
                           self.minimum, self.maximum, self.exclusive_minimum, self.choices)
            return [scalar.check(v, where) for v in value]
        if self.kind == 'bool':
            if not isinstance(value, bool):
                raise fail('must be true or false')
            return value
        if self.kind == 'str':
            if not isinstance(value, str):
                raise fail('must be a string' + (f' ({self.range_text()})' if self.choices else ''))
            if self.choices is not None and value not in self.choices:
                raise fail('must be ' + self.range_text())
            return value
        if self.kind == 'int':
            if isinstance(value, bool) or not isinstance(value, int):
                raise fail(f'must be an integer ({self.range_text()})')
        elif self.kind == 'float':
            if isinstance(value, bool) or not isinstance(value, (int, float)):
                raise fail(f'must be a number ({self.range_text()})')
            value = float(value)
            if not math.isfinite(value):
                raise fail(f'must be finite ({self.range_text()})')
        else:  # pragma: no cover - schema error
            raise TypeError(f'unknown parameter kind {self.kind!r}')
        if self.minimum is not None and (value < self.minimum or
                                         (self.exclusive_minimum and value == self.minimum)):
            raise fail('must be ' + self.range_text())
        if self.maximum is not None and value > self.maximum:
            raise fail('must be ' + self.range_text())
        return value


@dataclass
class ParamsFile:
    """One parsed parameter file: section name -> flat {dotted name: value}."""

    path: str
    sections: dict[str, dict[str, Any]] = field(default_factory=dict)


def _flatten(mapping: Mapping, prefix: str, where: str) -> dict[str, Any]:
    flat: dict[str, Any] = {}
    for key, value in mapping.items():
        if not isinstance(key, str):
            raise ConfigError(f'{where}: parameter name {key!r} is not a string; quote it')
        name = prefix + key
        if isinstance(value, Mapping):
            flat.update(_flatten(value, name + '.', where))
        else:
            flat[name] = value
    return flat


#: Deepest nesting of lists and mappings a YAML file of vswt may have (its files need 4).
MAX_YAML_DEPTH = 64

#: Most values (scalars, lists, mappings) a YAML file of vswt may hold, an alias counted at
#: every use: a file of a few lines may otherwise expand to billions ("billion laughs").
MAX_YAML_VALUES = 200_000


def yaml_problem(exc: yaml.YAMLError) -> str:
    """One line of a YAML error: its problem and the line it is on (the rest is context)."""
    mark = getattr(exc, 'problem_mark', None)
    at = f' at line {mark.line + 1}' if mark is not None else ''
    problem = getattr(exc, 'problem', None) or str(exc) or type(exc).__name__
    return one_line(f'{problem}{at}')


def one_line(text: str) -> str:
    r"""``text`` on one line: line breaks written as ``\n`` (a value may hold one)."""
    return str(text).strip().replace('\r', '\\r').replace('\n', '\\n')


def check_yaml_size(data: Any, path: str) -> None:
    """Raise ConfigError if ``data`` is too deep or too large for a vswt file.

    Too deep: lists or mappings nested deeper than :data:`MAX_YAML_DEPTH`; too large: more
    than :data:`MAX_YAML_VALUES` values, an alias counted at every use.
    """
    stack = [(data, 1)]
    count = 0
    while stack:
        node, depth = stack.pop()
        count += 1
        if count > MAX_YAML_VALUES:
            raise ConfigError(f'{path}: more than {MAX_YAML_VALUES} values (anchors and '
                              f'aliases counted at every use); a vswt file is far smaller')
        if isinstance(node, (list, tuple, dict)):
            if depth > MAX_YAML_DEPTH:
                raise ConfigError(f'{path}: lists or mappings nested deeper than '
                                  f'{MAX_YAML_DEPTH} levels; a vswt file needs a few')
            items = list(node.items()) if isinstance(node, dict) else node
            if isinstance(node, dict):
                stack.extend((k, depth + 1) for k, _v in items)
                stack.extend((v, depth + 1) for _k, v in items)
            else:
                stack.extend((v, depth + 1) for v in items)


def flow_depth(text: str) -> int:
    """Deepest nesting of YAML flow brackets (``[`` ``{``) in ``text``, outside quotes."""
    if text.count('[') + text.count('{') <= MAX_YAML_DEPTH:
        return 0
    depth = deepest = 0
    quote = ''
    for char in text:
        if quote:
            if char == quote or char == '\n':
                quote = ''
        elif char in '\'"':
            quote = char
        elif char in '[{':
            depth += 1
            deepest = max(deepest, depth)
        elif char in ']}':
            depth = max(0, depth - 1)
    return deepest


def key_text(key: Any) -> str:
    r"""Return a key read from a file as text for a one-line message.

    The key itself, or its ``repr`` when it is blank or holds a line break (a YAML key may
    be any string: ``? "\n"``).
    """
    text = str(key)
    return repr(key) if text.splitlines() != [text] or not text.strip() else text


def key_problem(data: dict, required, known) -> str | None:
    """Return what is wrong with the keys of a mapping read from a file, or None.

    ``"unknown key(s) a, b; missing key(s) c"``: keys not in ``known`` (of any type: YAML
    keys may be numbers or null) and ``required`` keys that are absent.
    """
    unknown = sorted(map(key_text, set(data) - set(known)))
    missing = [k for k in required if k not in data]
    parts = ([f'unknown key(s) {", ".join(unknown)}'] if unknown else []) + \
        ([f'missing key(s) {", ".join(missing)}'] if missing else [])
    return '; '.join(parts) or None


def read_mapping(path: str | os.PathLike, what: str, required, known, noun: str) -> dict:
    """Read a YAML file that must be a mapping with ``required`` keys among ``known`` ones.

    ``what`` names the file in :func:`read_yaml`'s errors (``'campaign file'``); ``noun``
    in the key error (``'a campaign'``: "... (a campaign has scenario, ...)").

    Raises
    ------
    ConfigError
        One line: unreadable, not YAML, not a mapping, or unknown and missing keys.
    """
    data = read_yaml(path, what)   # one line: unreadable, not UTF-8, not YAML
    if not isinstance(data, dict):
        raise ConfigError(f'{path}: expected a mapping with {", ".join(required)}')
    problem = key_problem(data, required, known)
    if problem:
        raise ConfigError(f'{path}: {problem} ({noun} has {", ".join(known)})')
    return data


def read_yaml(path: str | os.PathLike, what: str = 'file') -> Any:
    """Return the YAML data of the file ``path`` (safe types only).

    Raises
    ------
    ConfigError
        One line naming the file (``what`` it is): it cannot be read, is not UTF-8, is not
        YAML, or nests too deeply or holds too many values (:func:`check_yaml_size`).
    """
    path = os.fspath(path)
    try:
        with open(path, 'rb') as stream:
            raw = stream.read()
    except OSError as exc:
        raise ConfigError(f'cannot read {what} {path}: {exc.strerror or exc}') from None
    try:
        text = raw.decode('utf-8')
    except UnicodeDecodeError as exc:
        raise ConfigError(f'{path}: not UTF-8 text (byte 0x{raw[exc.start]:02x} at offset '
                          f'{exc.start}); save the {what} as UTF-8') from None
    if flow_depth(text) > MAX_YAML_DEPTH:     # PyYAML would take seconds to find out
        raise ConfigError(f'{path}: lists or mappings nested deeper than {MAX_YAML_DEPTH} '
                          f'levels; a vswt file needs a few')
    try:
        data = yaml.safe_load(text)
    except yaml.YAMLError as exc:
        raise ConfigError(f'{path}: not valid YAML ({yaml_problem(exc)}); fix the '
                          f'syntax') from None
    except RecursionError:
        raise ConfigError(f'{path}: lists or mappings nested deeper than YAML can read; a '
                          f'vswt file needs a few levels') from None
    check_yaml_size(data, path)
    return data


def load_params_file(path: str | os.PathLike) -> ParamsFile:
    """Parse a ROS 2 parameter file.

    Raises
    ------
    ConfigError
        The file is missing, is not YAML (:func:`read_yaml`), or does not have the
        ``node: {ros__parameters: {...}}`` layout.
    """
    path = os.fspath(path)
    if not os.path.isfile(path):
        raise ConfigError(f'parameter file {path} does not exist; give the path of a '
                          f'.yaml file in the --ros-args --params-file layout')
    return params_from_data(read_yaml(path, 'parameter file'), path)


def params_from_data(data, path: str = '<memory>') -> ParamsFile:
    """Make a :class:`ParamsFile` from already-loaded YAML data (same checks as a file)."""
    if data is None:
        data = {}
    if not isinstance(data, Mapping):
        raise ConfigError(f'{path}: top level must map node names to '
                          f'{{ros__parameters: ...}}, found {type(data).__name__}')
    result = ParamsFile(path)
    for section, body in data.items():
        where = f'{path} [{section}]'
        if not isinstance(body, Mapping) or ROS_PARAMETERS not in body:
            raise ConfigError(f'{where}: a node section needs a "{ROS_PARAMETERS}:" mapping')
        extra = set(body) - {ROS_PARAMETERS}
        if extra:
            raise ConfigError(f'{where}: unexpected key(s) {sorted(map(key_text, extra))} beside '
                              f'"{ROS_PARAMETERS}"; put parameters under it')
        params = body[ROS_PARAMETERS] or {}
        if not isinstance(params, Mapping):
            raise ConfigError(f'{where}: "{ROS_PARAMETERS}" must be a mapping')
        result.sections[str(section)] = _flatten(params, '', where)
    return result


def section_matches(section: str, node_name: str) -> bool:
    """Tell whether the file section applies to ``node_name`` (wildcard, name or /name)."""
    return section in WILDCARD_SECTIONS or section.lstrip('/') == node_name


def merged_parameters(files: Sequence[ParamsFile], node_name: str
                      ) -> tuple[dict[str, Any], dict[str, str]]:
    """Merge the files' values for one node, later files winning, as rcl does.

    Returns the values and, for each name, where it came from (``path [section]``).
    """
    values: dict[str, Any] = {}
    origin: dict[str, str] = {}
    for params_file in files:
        for section, flat in params_file.sections.items():
            if section_matches(section, node_name):
                for name, value in flat.items():
                    values[name] = value
                    origin[name] = f'{params_file.path} [{section}]'
    return values, origin


def validate_node_parameters(node_name: str, files: Sequence[ParamsFile],
                             schema: Iterable[Param], *,
                             known_elsewhere: Container[str] | Iterable[str] = (),
                             prefixes_elsewhere: Iterable[str] = ()) -> dict[str, Any]:
    """Check and complete the parameters of one node.

    Every value is type- and range-checked; a key in the node's own section that the node
    does not declare is an error (rcl would silently ignore it); wildcard (``/**``) keys
    are only required to be known to some node (``known_elsewhere``, or under one of
    ``prefixes_elsewhere``). Missing values get their defaults; a required value that is
    missing is an error.

    Returns
    -------
    dict
        Every declared parameter name with its checked value.
    """
    schema = list(schema)
    by_name = {p.name: p for p in schema}
    values, origin = merged_parameters(files, node_name)
    if not isinstance(known_elsewhere, Container):
        known_elsewhere = set(known_elsewhere)
    prefixes_elsewhere = tuple(prefixes_elsewhere)
    checked: dict[str, Any] = {}
    for name, value in values.items():
        where = origin[name]
        param = by_name.get(name)
        if param is None:
            wildcard = where.endswith(tuple(f'[{w}]' for w in WILDCARD_SECTIONS))
            if wildcard and (name.startswith(prefixes_elsewhere) or name in known_elsewhere):
                continue
            close = [p.name for p in schema if p.name.split('.')[-1] == name.split('.')[-1]]
            hint = f'; did you mean {close[0]!r}?' if close else ''
            raise ConfigError(f'{where}: unknown parameter {name!r} for node {node_name!r}'
                              f'{hint} (known: {", ".join(sorted(by_name)) or "none"})')
        checked[name] = param.check(value, where)
    for param in schema:
        if param.name not in checked:
            if param.default is None:
                raise ConfigError(f'node {node_name!r}: required parameter {param.name!r} is '
                                  f'missing ({param.description}); set it in the scenario file')
            checked[param.name] = param.default
    return checked


def sub_mapping(values: Mapping[str, Any], prefix: str) -> dict[str, Any]:
    """Return the values under ``prefix.`` with the prefix removed."""
    cut = prefix + '.'
    return {k[len(cut):]: v for k, v in values.items() if k.startswith(cut)}


class ConfigNotFound(ConfigError, FileNotFoundError):
    """A file of ``config/`` is in none of the places :func:`config_dirs` lists."""


def config_dirs() -> list[str]:
    """Return where a file of ``config/`` is looked for, in order (the one search order).

    1. ``./config`` of the working directory (a run from the repository root, or a user's
       own copy beside their work);
    2. the ``config/`` of the source tree these modules belong to (a checkout run without
       installing);
    3. ``share/vswt_common/config`` under every prefix of ``$AMENT_PREFIX_PATH``, then
       under ``sys.prefix`` (the installed packages: ``make setup``, colcon).
    """
    import sys
    from pathlib import Path
    dirs = [os.path.join(os.getcwd(), 'config'),
            str(Path(__file__).resolve().parents[3] / 'config')]
    prefixes = os.environ.get('AMENT_PREFIX_PATH', '').split(os.pathsep) + [sys.prefix]
    dirs += [os.path.join(p, 'share', 'vswt_common', 'config') for p in prefixes if p]
    return list(dict.fromkeys(dirs))


def find_config(relative: str) -> str:
    """Return the path of ``config/<relative>``: the first of :func:`config_dirs` holding it.

    Raises
    ------
    ConfigNotFound
        A :class:`ConfigError` (and a ``FileNotFoundError``): one line naming the file and
        the fix.
    """
    for directory in config_dirs():
        path = os.path.join(directory, relative)
        if os.path.exists(path):
            return path
    raise ConfigNotFound(f'config/{relative} not found (looked in ./config, the source '
                         f'tree and the installed share); run from the repository root, '
                         f'run `make setup`, or pass the file explicitly')
