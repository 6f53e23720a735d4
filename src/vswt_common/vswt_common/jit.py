"""Compiled step kernels: numba's ``njit``, cached in a user-writable place.

Every per-step computation of the plant, the observers and the laws is a kernel declared
with :func:`kernel` (numba ``@njit(cache=True)``, no ``fastmath``: the kernels give the
same bits as the Python source they are compiled from, see ``docs/engine.md``). The nodes
and the ROS-free engine call the same kernels, so the graph and the engine give the same
numbers bit for bit.

Where the compile cache lives
-----------------------------
numba writes its cache beside the source (``__pycache__``) unless ``NUMBA_CACHE_DIR`` is
set; an installed package's directory need not be writable, and the venv is no place for
it. This module sets ``NUMBA_CACHE_DIR`` (unless the environment already does) to
``$VSWT_CACHE_DIR/numba``, by default ``$XDG_CACHE_HOME/vswt/numba`` or
``~/.cache/vswt/numba``, before numba is imported. A cold cache compiles a kernel once
(seconds); a warm one loads it (milliseconds). The cache is keyed by the source file, the
CPU and numba's version, so a changed kernel or another machine compiles again.

``VSWT_JIT=0`` runs every kernel as plain Python (numba's ``NUMBA_DISABLE_JIT``): slow,
for debugging and for checking that compiled and interpreted kernels agree.
"""

from __future__ import annotations

import os
from collections.abc import Callable
from typing import Any


def cache_dir() -> str:
    """Return the directory of the kernels' compile cache (created if missing)."""
    explicit = os.environ.get('NUMBA_CACHE_DIR')
    if explicit:
        return explicit
    base = os.environ.get('VSWT_CACHE_DIR') or os.path.join(
        os.environ.get('XDG_CACHE_HOME') or os.path.join(os.path.expanduser('~'), '.cache'),
        'vswt')
    return os.path.join(base, 'numba')


def _prepare_environment() -> None:
    """Point numba at :func:`cache_dir` and honour ``VSWT_JIT=0`` (before numba loads)."""
    path = cache_dir()
    os.environ.setdefault('NUMBA_CACHE_DIR', path)
    try:
        os.makedirs(path, exist_ok=True)
    except OSError:
        pass                    # numba then warns once and compiles without a cache
    if os.environ.get('VSWT_JIT', '1').strip() in ('0', 'false', 'no', 'off'):
        os.environ['NUMBA_DISABLE_JIT'] = '1'


_prepare_environment()

import numba  # noqa: E402  (after the environment is prepared)

#: Whether kernels are compiled (False under ``VSWT_JIT=0``).
ENABLED = not getattr(numba.config, 'DISABLE_JIT', False)


def kernel(fn: Callable[..., Any] | None = None, **options: Any) -> Any:
    """Declare a compiled kernel: ``numba.njit(cache=True, fastmath=False, ...)``.

    Used bare (``@kernel``) or with numba options (``@kernel(inline='always')``). The
    original Python function stays available as ``.py_func`` (the tests compare the two
    bit for bit).
    """
    options.setdefault('cache', True)
    options.setdefault('fastmath', False)
    options.setdefault('error_model', 'python')
    decorate = numba.njit(**options)
    return decorate if fn is None else decorate(fn)


def python_function(fn: Any) -> Callable[..., Any]:
    """Return the plain Python function behind a kernel (the function itself without JIT)."""
    return getattr(fn, 'py_func', fn)
