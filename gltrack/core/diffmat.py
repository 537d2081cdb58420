"""Local-polynomial differentiation matrices (Harker's construction).

Each row of the matrix differentiates the polynomial of degree ``support - 1`` that
interpolates ``support`` consecutive samples: centred in the interior, shifted to a
one-sided window at the first and last ``support // 2`` rows.  The weights are those of
Fornberg's algorithm, computed on integer offsets and scaled by ``dt**-order``, so the
matrix is exact on polynomials of degree ``< support`` (boundary rows included) and of
order ``support - order`` in the interior (``support - order`` near the ends too, with a
larger constant).
"""

from __future__ import annotations

from functools import lru_cache
from typing import TYPE_CHECKING

import numpy as np

if TYPE_CHECKING:
    import scipy.sparse as sp

__all__ = ["fornberg_weights", "stencil_table", "differentiation_matrix", "apply_derivative"]


def fornberg_weights(offsets: np.ndarray, order: int) -> np.ndarray:
    """Weights ``w`` with ``f^(order)(0) ~ sum_j w_j f(offsets_j)`` (unit spacing).

    Fornberg (1988), "Generation of finite difference formulas on arbitrarily spaced
    grids"; exact for polynomials of degree ``< len(offsets)``.
    """
    x = np.asarray(offsets, dtype=float)
    m = len(x)
    if order >= m:
        raise ValueError(f"derivative order {order} needs more than {m} support points")
    c = np.zeros((m, order + 1))
    c[0, 0] = 1.0
    c1 = 1.0
    c4 = x[0]
    for i in range(1, m):
        mn = min(i, order)
        c2 = 1.0
        c5, c4 = c4, x[i]
        for j in range(i):
            c3 = x[i] - x[j]
            c2 *= c3
            if j == i - 1:
                for k in range(mn, 0, -1):
                    c[i, k] = c1 * (k * c[i - 1, k - 1] - c5 * c[i - 1, k]) / c2
                c[i, 0] = -c1 * c5 * c[i - 1, 0] / c2
            for k in range(mn, 0, -1):
                c[j, k] = (c4 * c[j, k] - k * c[j, k - 1]) / c3
            c[j, 0] = c4 * c[j, 0] / c3
        c1 = c2
    return c[:, order].copy()


def stencil_table(support: int, order: int = 1) -> np.ndarray:
    """Integer-spacing weights for every window position, shape ``(support, support)``.

    Row ``i`` holds the weights for a sample at position ``i`` inside a window of
    ``support`` points (``i = support // 2`` is the centred interior stencil).
    """
    _check_support(support, order)
    return _table(int(support), int(order)).copy()


@lru_cache(maxsize=64)
def _table(support: int, order: int) -> np.ndarray:
    grid = np.arange(support, dtype=float)
    t = np.array([fornberg_weights(grid - i, order) for i in range(support)])
    t.setflags(write=False)
    return t


def differentiation_matrix(n: int, dt: float, support: int = 5, order: int = 1) -> sp.csr_matrix:
    """Sparse ``n x n`` matrix approximating ``d^order/dt^order`` on a uniform grid.

    Parameters
    ----------
    n : number of samples (``n >= support``).
    dt : sample spacing in seconds (> 0).
    support : odd number of points in each local polynomial fit.
    order : derivative order (``1 <= order < support``).
    """
    import scipy.sparse as sp  # noqa: PLC0415 (only the sparse method, hard limits and verify build matrices)

    _check_grid(n, dt, support, order)
    half = support // 2
    table = _table(support, order) / dt**order
    rows = np.repeat(np.arange(n), support)
    starts = np.clip(np.arange(n) - half, 0, n - support)
    cols = (starts[:, None] + np.arange(support)[None, :]).ravel()
    pos = np.arange(n) - starts  # position of the sample inside its window
    vals = table[pos].ravel()
    return sp.csr_matrix((vals, (rows, cols)), shape=(n, n))


def apply_derivative(y: np.ndarray, dt: float, support: int = 5, order: int = 1,
                     absolute: bool = False) -> np.ndarray:
    """``differentiation_matrix(n, dt, support, order) @ y`` for ``y`` of shape ``(n,)`` or
    ``(n, c)``, without building the matrix: the same products summed in the same order
    (window entries left to right, from zero), so the same bits as the sparse product.  With
    ``absolute`` the weights' magnitudes (``|D| y``: the size of the terms of a derivative)."""
    y = np.asarray(y, dtype=float)
    n = y.shape[0]
    _check_grid(n, dt, support, order)
    table = _table(support, order) / dt**order
    if absolute:
        table = np.abs(table)
    half = support // 2
    out = np.zeros(y.shape)
    inner = out[half:n - half]
    ni = n - 2 * half
    wc = table[half]
    for j in range(support):
        inner += wc[j] * y[j:j + ni]
    for k in list(range(half)) + list(range(n - half, n)):
        st = 0 if k < half else n - support
        row = table[k - st]
        acc = out[k]
        for j in range(support):
            acc += row[j] * y[st + j]
        out[k] = acc
    return out


def _check_grid(n: int, dt: float, support: int, order: int) -> None:
    _check_support(support, order)
    if n < support:
        raise ValueError(f"need at least support={support} samples, got n={n}")
    if not (dt > 0 and np.isfinite(dt)):
        raise ValueError(f"dt must be positive and finite, got {dt}")


def _check_support(support: int, order: int) -> None:
    if not isinstance(support, (int, np.integer)) or support < 3 or support % 2 == 0:
        raise ValueError(f"support must be an odd integer >= 3, got {support!r}")
    if not isinstance(order, (int, np.integer)) or order < 1 or order >= support:
        raise ValueError(f"derivative order must be in 1..{support - 1}, got {order!r}")
