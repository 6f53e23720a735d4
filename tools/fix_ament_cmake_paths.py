#!/usr/bin/env python3
"""Point the ROS 2 wheels' exported CMake files at this environment's Python.

The ROS 2 Jazzy wheels were built in a manylinux image whose interpreter lived in
``/opt/python/cp311-cp311``. Their exported targets (``<pkg>::<pkg>__rosidl_generator_py``)
keep that interpreter's include dir and its numpy include dir in
INTERFACE_INCLUDE_DIRECTORIES. CMake refuses to use an imported target whose include
dir does not exist, so any package that generates Python bindings against, e.g.,
std_msgs fails with::

    Imported target "std_msgs::std_msgs__rosidl_generator_py" includes non-existent path

This script rewrites, in every ``*.cmake`` file under ``<prefix>/share`` and
``<prefix>/lib/cmake``, any path ending in ``include/python3.X`` to this interpreter's
include dir (sysconfig) and any path ending in ``site-packages/numpy/(_core|core)/include``
to ``numpy.get_include()``. It is idempotent: a file already pointing at the right
places is left untouched. Run it with the environment's own interpreter.

Usage: fix_ament_cmake_paths.py [PREFIX]   (PREFIX defaults to sys.prefix)
"""

from __future__ import annotations

import os
import re
import sys
import sysconfig
from pathlib import Path

# A path token inside a CMake string/list: delimited by quotes, ';' or whitespace.
_PY_INCLUDE = re.compile(r'(?<![^\s";])(/[^\s";]*?/include/python3\.\d+)(?=[\s";]|$)')
_NUMPY_INCLUDE = re.compile(
    r'(?<![^\s";])(/[^\s";]*?/site-packages/numpy/(?:_core|core)/include)(?=[\s";]|$)'
)


def _cmake_files(prefix: Path):
    for top in (prefix / "share", prefix / "lib" / "cmake"):
        if not top.is_dir():
            continue
        for root, _dirs, files in os.walk(top):
            for name in files:
                if name.endswith(".cmake"):
                    yield Path(root) / name


def rewrite(text: str, py_include: str, numpy_include: str) -> str:
    """Return ``text`` with the Python and numpy include dirs replaced."""
    text = _PY_INCLUDE.sub(lambda m: py_include, text)
    return _NUMPY_INCLUDE.sub(lambda m: numpy_include, text)


def main(argv: list[str]) -> int:
    """Rewrite the CMake files of the prefix ``argv[1]``; return the exit code."""
    prefix = Path(argv[1] if len(argv) > 1 else sys.prefix).resolve()
    py_include = sysconfig.get_paths()["include"]
    try:
        import numpy
    except ImportError:
        print("error: numpy is not installed in this environment; "
              "fix: pip install -r requirements.txt", file=sys.stderr)
        return 1
    numpy_include = numpy.get_include()
    for needed in (py_include, numpy_include):
        if not os.path.isfile(os.path.join(needed, "Python.h" if needed == py_include
                                           else "numpy/arrayobject.h")):
            print(f"error: {needed} has no headers; fix: install the Python development "
                  "headers for this interpreter", file=sys.stderr)
            return 1

    changed = 0
    for path in _cmake_files(prefix):
        try:
            text = path.read_text(encoding="utf-8")
        except (OSError, UnicodeDecodeError):
            continue
        if "/include/python3." not in text and "/numpy/" not in text:
            continue
        new = rewrite(text, py_include, numpy_include)
        if new != text:
            tmp = path.with_name(path.name + ".tmp")
            tmp.write_text(new, encoding="utf-8")
            os.replace(tmp, path)
            changed += 1
    if changed:
        print(f"[setup] rewrote Python/numpy include dirs in {changed} CMake file(s)")
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv))
