"""The two LAPACK band routines of the banded solver, called without holding the GIL.

scipy's f2py wrappers (``scipy.linalg.lapack.dgbtrf``, ``dgbtrs``) keep the interpreter lock
during the call, so two threads factoring the two halves of a system take as long as one
doing both.  The same routines are exported as C function pointers by
``scipy.linalg.cython_lapack`` (its ``__pyx_capi__`` capsules, the interface Cython's
``cimport`` uses); called through :mod:`ctypes` (a ``CFUNCTYPE`` releases the lock for the
duration of the call) they run concurrently.  They are the same LAPACK (the one scipy
links), so results are the same bits as through the f2py wrappers.

Where the capsules cannot be read (another scipy build), :data:`AVAILABLE` is False and the
f2py wrappers are used: correct, only not concurrent.

Arrays are used in place: band matrices in LAPACK band storage, Fortran order (a column
slice of a Fortran array is fine: its leading dimension is read from its strides).
"""

from __future__ import annotations

import ctypes

import numpy as np
from scipy.linalg import lapack

__all__ = ["AVAILABLE", "gbtrf", "gbtrs"]

_INT = ctypes.c_int
_PINT = ctypes.POINTER(_INT)
_PTR = ctypes.c_void_p


def _function(name: str, argtypes):
    try:
        from scipy.linalg import cython_lapack  # noqa: PLC0415 - only the capsules are needed

        capsule = cython_lapack.__pyx_capi__[name]
        api = ctypes.pythonapi
        api.PyCapsule_GetName.restype = ctypes.c_char_p
        api.PyCapsule_GetName.argtypes = [ctypes.py_object]
        api.PyCapsule_GetPointer.restype = ctypes.c_void_p
        api.PyCapsule_GetPointer.argtypes = [ctypes.py_object, ctypes.c_char_p]
        address = api.PyCapsule_GetPointer(capsule, api.PyCapsule_GetName(capsule))
    except (ImportError, AttributeError, KeyError, ValueError):  # pragma: no cover - other builds
        return None
    if not address:  # pragma: no cover
        return None
    return ctypes.CFUNCTYPE(None, *argtypes)(address)


# void dgbtrf(int *m, int *n, int *kl, int *ku, double *ab, int *ldab, int *ipiv, int *info)
_dgbtrf = _function("dgbtrf", [_PINT, _PINT, _PINT, _PINT, _PTR, _PINT, _PTR, _PINT])
# void dgbtrs(char *trans, int *n, int *kl, int *ku, int *nrhs, double *ab, int *ldab,
#             int *ipiv, double *b, int *ldb, int *info)
_dgbtrs = _function("dgbtrs", [ctypes.c_char_p, _PINT, _PINT, _PINT, _PINT, _PTR, _PINT, _PTR, _PTR,
                               _PINT, _PINT])
#: whether the routines run without the GIL
AVAILABLE = _dgbtrf is not None and _dgbtrs is not None


def _leading(a: np.ndarray) -> int:
    """The leading dimension of a Fortran-order (column-contiguous) 2-D array or view."""
    if a.dtype != np.float64 or a.ndim != 2 or a.strides[0] != 8 or a.strides[1] % 8:
        raise ValueError("a float64 array with contiguous columns is needed")
    return max(a.strides[1] // 8, a.shape[0], 1)


def gbtrf(ab: np.ndarray, kl: int, ku: int, m: int, n: int) -> tuple[np.ndarray, int]:
    """LU factorisation with partial pivoting of the ``m x n`` band matrix in ``ab``
    (``2 kl + ku + 1`` rows), in place; returns ``(ipiv, info)`` as LAPACK's ``dgbtrf`` (pivots
    one-based, unlike scipy's wrapper, which makes them zero-based)."""
    if not AVAILABLE:
        lu, ipiv, info = lapack.dgbtrf(ab, kl, ku, m=m, n=n, overwrite_ab=1)
        if lu is not ab:  # pragma: no cover - f2py copied: give the caller the factors in place
            ab[...] = lu
        return (ipiv + 1).astype(np.intc), int(info)
    ld = _leading(ab)
    ipiv = np.empty(max(min(m, n), 1), dtype=np.intc)
    info = _INT(0)
    _dgbtrf(_INT(m), _INT(n), _INT(kl), _INT(ku), ab.ctypes.data, _INT(ld), ipiv.ctypes.data,
            ctypes.byref(info))
    return ipiv, info.value


def gbtrs(ab: np.ndarray, kl: int, ku: int, b: np.ndarray, ipiv: np.ndarray) -> np.ndarray:
    """Solve ``A x = b`` with the band factors ``ab`` of ``dgbtrf`` (``n = b.shape[0]``
    unknowns, one right-hand side, one-based pivots ``ipiv``), overwriting the contiguous
    vector ``b``; returns it."""
    n = b.shape[0]
    if not AVAILABLE:
        x, info = lapack.dgbtrs(ab, kl, ku, b[:, None], ipiv[:n] - 1, overwrite_b=1)
        if info:  # pragma: no cover
            raise ValueError(f"dgbtrs: illegal argument {-info}")
        b[:] = x[:, 0]
        return b
    if b.dtype != np.float64 or b.ndim != 1 or not b.flags.c_contiguous:
        raise ValueError("a contiguous float64 vector is needed")
    if ipiv.dtype != np.intc or ipiv.shape[0] < n:
        raise ValueError("pivots: one C int per unknown")
    if n == 0:
        return b
    info = _INT(0)
    _dgbtrs(b"N", _INT(n), _INT(kl), _INT(ku), _INT(1), ab.ctypes.data, _INT(_leading(ab)), ipiv.ctypes.data,
            b.ctypes.data, _INT(max(n, 1)), ctypes.byref(info))
    if info.value:  # pragma: no cover - arguments are checked above
        raise ValueError(f"dgbtrs: illegal argument {-info.value}")
    return b
