"""numpy's own BLAS (``m @ v``, ``a @ b``) callable from the compiled kernels.

numpy computes a float64 matrix-vector or vector-vector product with the BLAS it ships
(OpenBLAS: ``cblas_dgemv``, ``cblas_ddot``), whose summation order (SIMD blocks, fused
multiply-adds) is that library's, not a plain loop's. To give the same bits, the kernels
call the same two functions of the same library: :func:`gemv` and :func:`dot` run numpy
from Python (and under ``VSWT_JIT=0``) and, compiled, call the library's symbols, which
this module makes known to LLVM (the library numpy loaded, so the same build and the same
CPU dispatch).
"""

from __future__ import annotations

import glob
import os

import numpy as np
from numba import types
from numba.core.typing import signature
from numba.extending import overload

__all__ = ['gemv', 'dot']


def _find_numpy_blas():
    """Return ``(library path, symbol prefix, symbol suffix)`` of the BLAS numpy uses.

    A wheel's bundled OpenBLAS (``numpy.libs/libscipy_openblas64_*``) first; else the
    BLAS library numpy has loaded into this process (``/proc/self/maps``), e.g. a
    distribution's numpy linked to the system's libcblas/libopenblas.
    """
    import ctypes
    root = os.path.dirname(os.path.dirname(np.__file__))
    candidates = sorted(glob.glob(os.path.join(root, 'numpy.libs', 'libscipy_openblas*.so*')))
    try:
        with open('/proc/self/maps', encoding='utf-8') as f:
            loaded = {line.split()[-1] for line in f if 'blas' in line.lower()
                      and line.split()[-1].startswith('/')}
        candidates += sorted(loaded - set(candidates))
    except OSError:
        pass
    for path in candidates:
        try:
            lib = ctypes.CDLL(path)
        except OSError:
            continue
        for prefix, suffix in (('scipy_cblas_', '64_'), ('scipy_cblas_', ''),
                               ('cblas_', '64_'), ('cblas_', '')):
            if hasattr(lib, f'{prefix}dgemv{suffix}') and hasattr(lib, f'{prefix}ddot{suffix}'):
                return path, prefix, suffix
    raise ImportError('the BLAS library numpy uses was not found: the compiled kernels call '
                      'its cblas_dgemv and cblas_ddot to give numpy\'s bits')


_LIBRARY, _PREFIX, _SUFFIX = _find_numpy_blas()
_INT = types.int64 if _SUFFIX == '64_' else types.int32

import llvmlite.binding as _llvm  # type: ignore[import-untyped]  # noqa: E402

_llvm.load_library_permanently(_LIBRARY)

_P = types.CPointer(types.float64)
# cblas_dgemv(order, trans, M, N, alpha, A, lda, X, incX, beta, Y, incY); enums are C ints
_dgemv = types.ExternalFunction(
    f'{_PREFIX}dgemv{_SUFFIX}',
    signature(types.void, types.int32, types.int32, _INT, _INT, types.float64, _P, _INT, _P,
              _INT, types.float64, _P, _INT))
_ddot = types.ExternalFunction(f'{_PREFIX}ddot{_SUFFIX}',
                               signature(types.float64, _INT, _P, _INT, _P, _INT))
_COL_MAJOR, _TRANS = 102, 112


def gemv(m, v, out):
    """``out[:] = m @ v``: float64 ``m`` (r, c) with unit column stride, contiguous ``v``."""
    out[:] = m @ v


def dot(a, b):
    """``float(a @ b)`` for contiguous float64 vectors (numpy adds it to 0.0)."""
    return float(a @ b)


@overload(gemv)
def _gemv_compiled(m, v, out):
    def impl(m, v, out):  # what numpy's matmul passes: column major, transposed
        rows, cols = m.shape
        lda = m.strides[0] // 8           # the row stride, as numpy passes it
        _dgemv(_COL_MAJOR, _TRANS, cols, rows, 1.0,  # type: ignore[call-overload]
               m.ctypes, lda, v.ctypes, 1, 0.0, out.ctypes, 1)
    return impl


@overload(dot)
def _dot_compiled(a, b):
    def impl(a, b):
        return 0.0 + _ddot(a.shape[0], a.ctypes, 1,  # type: ignore[call-overload]
                           b.ctypes, 1)
    return impl
