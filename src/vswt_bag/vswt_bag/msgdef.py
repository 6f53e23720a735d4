"""Message definitions of .msg types as rosbag2_cpp builds them (LocalMessageDefinitionSource)."""

from __future__ import annotations

import os
import re
import sys
from collections.abc import Iterable
from pathlib import Path

from .errors import BagError

# --------------------------------------------------------------------------------------------
# Message definitions (rosbag2_cpp LocalMessageDefinitionSource, .msg format)
# --------------------------------------------------------------------------------------------

# Same patterns as rosbag2_cpp/src/rosbag2_cpp/message_definitions/
# local_message_definition_source.cpp (Jazzy).
_PACKAGE_TYPENAME_RE = re.compile(r'^([a-zA-Z0-9_]+)/(?:msg/)?([a-zA-Z0-9_]+)$')
_MSG_FIELD_TYPE_RE = re.compile(r'(?:^|\n)\s*([a-zA-Z0-9_/]+)(?:\[[^\]]*\])?\s+', re.ASCII)
# rosbag2's list plus "wstring" (rosbag2 would look for a package-local "wstring" message and
# give up on the .msg form); bounded strings "string<=N" never match the field-type pattern.
_PRIMITIVE_TYPES = frozenset(
    {
        'bool',
        'byte',
        'char',
        'float32',
        'float64',
        'int8',
        'uint8',
        'int16',
        'uint16',
        'int32',
        'uint32',
        'int64',
        'uint64',
        'string',
        'wstring',
    }
)
_DELIMITER = '=' * 80 + '\n'
_MAX_RECURSION_DEPTH = 50


def _default_search_dirs() -> list[str]:
    dirs = [d for d in os.environ.get('AMENT_PREFIX_PATH', '').split(os.pathsep) if d]
    if sys.prefix not in dirs:
        dirs.append(sys.prefix)
    return dirs


def _normalize_search_dirs(
    search_dirs: str | os.PathLike | Iterable[str | os.PathLike] | None,
) -> list[Path]:
    if search_dirs is None:
        return [Path(d) for d in _default_search_dirs()]
    if isinstance(search_dirs, (str, os.PathLike)):
        return [Path(d) for d in str(search_dirs).split(os.pathsep) if d]
    return [Path(d) for d in search_dirs]


def message_definition(
    type_name: str,
    search_dirs: str | os.PathLike | Iterable[str | os.PathLike] | None = None,
) -> str:
    """Return the rosbag2 ``ros2msg`` schema text of ``type_name`` (``pkg/msg/Type``).

    The text is the root ``.msg`` file, then for each non-builtin dependency (recursively,
    each type once, depth first, the dependencies of a type in sorted order) a line of 80
    ``=``, a line ``MSG: pkg/Type`` and that type's ``.msg`` text, exactly as rosbag2's
    LocalMessageDefinitionSource builds it (file texts are used verbatim).

    ``.msg`` files are looked up as ``<dir>/share/<pkg>/msg/<Type>.msg`` for each dir in
    ``search_dirs`` in order (a list, or an ``os.pathsep``-separated string such as
    AMENT_PREFIX_PATH; default: AMENT_PREFIX_PATH, then ``sys.prefix``). Field types
    ``pkg/Type``, ``Type`` (same package) and arrays are followed; a bare ``Header`` means
    ``std_msgs/Header`` unless the package has its own Header.msg (rosbag2 would look only in
    the package).
    """
    dirs = _normalize_search_dirs(search_dirs)
    specs: dict[str, tuple[str, list[str]]] = {}

    def find_file(pkg: str, typ: str) -> Path | None:
        for d in dirs:
            p = d / 'share' / pkg / 'msg' / f'{typ}.msg'
            if p.is_file():
                return p
        return None

    def split(name: str) -> tuple[str, str]:
        m = _PACKAGE_TYPENAME_RE.match(name)
        if not m:
            raise BagError(
                f'message type name {name!r} is not of the form pkg/msg/Type; pass e.g. '
                "'std_msgs/msg/String'"
            )
        return m.group(1), m.group(2)

    def load(name: str) -> tuple[str, list[str]]:
        if name in specs:
            return specs[name]
        pkg, typ = split(name)
        path = find_file(pkg, typ)
        if path is None:
            where = ', '.join(str(d) for d in dirs) or '(no directories)'
            raise BagError(
                f'no definition for {name}: share/{pkg}/msg/{typ}.msg is under none of {where}; '
                f'install the package that provides {pkg} or add its prefix to the search dirs '
                '(AMENT_PREFIX_PATH)'
            )
        text = path.read_bytes().decode('utf-8')
        deps: set[str] = set()
        for m in _MSG_FIELD_TYPE_RE.finditer(text):
            ftype = m.group(1)
            if ftype in _PRIMITIVE_TYPES:
                continue
            if '/' not in ftype:
                if ftype == 'Header' and find_file(pkg, 'Header') is None:
                    ftype = 'std_msgs/Header'
                else:
                    ftype = f'{pkg}/{ftype}'
            else:
                dm = _PACKAGE_TYPENAME_RE.match(ftype)
                if dm:  # "pkg/msg/Type" -> "pkg/Type" (the form rosbag2 names in MSG: lines)
                    ftype = f'{dm.group(1)}/{dm.group(2)}'
            deps.add(ftype)
        specs[name] = (text, sorted(deps))
        return specs[name]

    seen: set[str] = set()

    def append_recursive(name: str, depth: int) -> str:
        if depth <= 0:
            raise BagError(
                f'reached the maximum recursion depth resolving {type_name}; check its .msg '
                'files for a dependency cycle'
            )
        text, deps = load(name)
        parts = [text]
        for dep in deps:
            if dep not in seen:
                seen.add(dep)
                parts.append('\n' + _DELIMITER + f'MSG: {dep}\n')
                parts.append(append_recursive(dep, depth - 1))
        return ''.join(parts)

    split(type_name)
    return append_recursive(type_name, _MAX_RECURSION_DEPTH)


