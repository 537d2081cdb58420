"""Discretisation of the Euler-Lagrange system on the whole time grid (shared by every solver).

The rows for ``x`` and ``lambda`` are the paper's ``L = I (x) D - M (x) I``.  For the input
chain the paper's rows ``D u^(k) = u^(k+1)`` compose ``D`` with itself, and a centred ``D``
annihilates the grid-scale mode ``(-1)^k``: ``D u`` and ``D D u`` cannot see a period-2
ripple in ``u``, and the discrete optimum can carry one that a controller reads as metres
per second squared.  Here every chain derivative is the local-polynomial derivative of ``u``
of that order, ``u^(k) = D_k u`` (``D_k`` fits the same local polynomials as ``D``), so the
chain unknowns are eliminated and the input equation reads

    mu_m^2 D_2m u - sum_{j<m} (-1)^(m-j) mu_j^2 D_2j u  + (-1)^m B^T lambda = 0.

Even-order ``D_k`` see the ripple with weight ``~ 4^k / dt^k``, so it cannot appear, and the
written ``u', u''`` are exactly ``D_1 u``, ``D_2 u`` of the written positions.

This module holds what every method shares: the stencil tables, the derivative matrices, the
coefficients of the input equation, the rest-to-rest boundary conditions and the kink
corrections of the right-hand side.
"""

from __future__ import annotations

from dataclasses import dataclass, replace
from functools import lru_cache
from typing import TYPE_CHECKING

import numpy as np

from ..core.diffmat import differentiation_matrix, stencil_table
from ..core.model import augmented_system, model_matrices, rest_state
from ..core.reference import Reference
from ..errors import IllPosedError
from .problem import TrackingProblem

if TYPE_CHECKING:
    import scipy.sparse as sp

__all__ = ["stencil_tables", "chain_matrices", "input_equation_coeffs", "kink_corrections",
           "RestConditions", "rest_conditions", "refine_reference"]


@lru_cache(maxsize=64)
def _cached_table(support: int, order: int) -> np.ndarray:
    t = stencil_table(support, order)
    t.setflags(write=False)
    return t


def stencil_tables(support: int, dt: float, m: int) -> list:
    """``[None, T_1, ..., T_2m]`` with ``T_k = stencil_table(support, k) / dt**k`` (the
    integer-spacing tables are computed once per support and order)."""
    return [None] + [_cached_table(support, k) / dt**k for k in range(1, 2 * m + 1)]


def chain_matrices(n: int, dt: float, support: int, m: int) -> list[sp.csr_matrix]:
    """``[I, D_1, ..., D_2m]``: local-polynomial derivative matrices of each order."""
    import scipy.sparse as sp  # noqa: PLC0415 (the banded method never builds a matrix)

    if 2 * m >= support:
        raise IllPosedError(
            f"support {support} is too short for derivative order {2 * m} "
            f"(needs support >= {2 * m + 1})"
        )
    mats = [sp.identity(n, format="csr")]
    mats += [differentiation_matrix(n, dt, support, k) for k in range(1, 2 * m + 1)]
    return mats


def input_equation_coeffs(mus: tuple[float, ...]) -> np.ndarray:
    """Coefficients ``c_k`` of ``sum_k c_k u^(k) + (-1)^m B^T lambda = 0`` scaled so that the
    top coefficient is ``mu_m^2`` (k = 0..2m)."""
    m = len(mus)
    c = np.zeros(2 * m + 1)
    for j in range(1, m + 1):
        c[2 * j] = (-1) ** (m - j) * mus[j - 1] ** 2
    return c


@dataclass(frozen=True)
class RestConditions:
    """The rest-to-rest boundary conditions (paper eq. 23, generalised), built once for
    every method: at both ends the state and input are the equilibrium holding the tracked
    output at the end waypoint, and the input derivatives of orders ``1 .. m-1`` vanish.

    That is exactly as many conditions as the Euler-Lagrange system has (order 2 in x and
    lambda together, order 2m in u): ``m`` per input and end.  Asking more (the paper's
    ``u^(m) = 0`` too) over-determines the continuous problem: its infimum is not attained,
    and every discretisation converges to it at first order only, through a boundary layer
    one sample wide.  The written program ends with ``u^(m)`` free: with the default jerk
    weight (m = 3) it starts and ends at rest with zero velocity and acceleration.

    ``ends`` is ``((0, x0, u0), (n - 1, xf, uf))``; :meth:`derivative_stencil` gives the
    weights of ``D_order u`` at an end sample (the one-sided boundary row of ``D_order``).
    """

    x0: np.ndarray
    u0: np.ndarray
    xf: np.ndarray
    uf: np.ndarray
    n: int
    m: int

    @property
    def ends(self) -> tuple[tuple[int, np.ndarray, np.ndarray], ...]:
        return ((0, self.x0, self.u0), (self.n - 1, self.xf, self.uf))

    @property
    def orders(self) -> range:
        """Derivative orders that vanish at both ends."""
        return range(1, self.m)


def rest_conditions(problem: TrackingProblem) -> RestConditions:
    """The boundary conditions of ``problem`` (:class:`RestConditions`)."""
    ref = problem.reference
    x0, u0 = rest_state(problem.model, ref.xi[0])
    xf, uf = rest_state(problem.model, ref.xi[-1])
    return RestConditions(x0, u0, xf, uf, ref.n, problem.m)

def kink_corrections(problem: TrackingProblem, chain: list[sp.csr_matrix] | None,
                     coeffs: np.ndarray) -> np.ndarray:
    """Truncation error of the stencils at the kinks of the reference, shape ``(n, w)``.

    The path is piecewise linear: ``xi = xi(0) + sum_j v_j (t - t_j)_+``.  Each ramp adds
    to the exact solution the part ``sigma_j(t) = Psi(t - t_j) N v_j`` with
    ``Psi(tau) = sum_{k>=2} M^(k-2) tau^k / k!`` for ``tau > 0`` and 0 before: smooth on
    either side but with a jump in its second derivative at ``t_j``.  A polynomial stencil
    that straddles ``t_j`` differentiates it with an O(dt) error, which pollutes the
    solution at O(dt^2) whatever the support.  ``sigma_j`` is known in closed form, so its
    stencil error is computed exactly and moved to the right-hand side; what remains is the
    truncation error of smooth functions, of the stencil's full order.

    (``chain`` is not used; it is kept for the callers that have it.)  The solve computes
    this once and hands it to the method and to the residual check.
    """
    model, ref = problem.model, problem.reference
    p, q, n = model.p, model.q, ref.n
    w = 2 * p + q
    out = np.zeros((n, w))
    if ref.kink_times is None:
        return out
    M, N, lay = augmented_system(model.A, model.B, model.C, problem.mus)
    if model.time_varying:
        # a time-varying model: M frozen at each kink, M(t_j).  The ramp response of the
        # frozen system has the true one's jumps in the second and third derivative at t_j
        # (N v and M(t_j) N v); they first differ in the fourth (by 3 M'(t_j) N v), whose
        # stencil error is O(dt^3) on the few straddling rows, so freezing leaves an O(dt^4)
        # error in the solution (measured in tests/gls/test_ltv.py)
        At, Bt = model_matrices(model, np.asarray(ref.kink_times, dtype=float))
        frozen = [augmented_system(At[j], Bt[j], model.C, problem.mus)[0] for j in range(len(At))]
    else:
        frozen = None
    ls = problem.support
    half = ls // 2
    starts = np.clip(np.arange(n) - half, 0, n - ls)
    dt = ref.dt
    m = problem.m
    tables = stencil_tables(ls, dt, m)
    t_first, t_last = ref.t[starts], ref.t[starts + ls - 1]  # both non-decreasing in k
    # the rows whose window straddles each kink t_j: t_first < t_j < t_last (a contiguous range of k)
    tk = np.asarray(ref.kink_times, dtype=float)
    vk = np.asarray(ref.kink_jumps, dtype=float).reshape(len(tk), -1)
    row_lo, row_hi = np.searchsorted(t_last, tk, side="right"), np.searchsorted(t_first, tk, side="left")
    use = np.flatnonzero((row_hi > row_lo) & np.any(vk != 0.0, axis=1))
    if not len(use):
        return out
    # every kink's samples lo .. hi-1 (the windows of its straddling rows) stacked, and its
    # rows: index arrays built at once (a long program has 10^4 kinks)
    tk, vk, row_lo, row_hi = tk[use], vk[use], row_lo[use], row_hi[use]
    lo_k, hi_k = starts[row_lo], starts[row_hi - 1] + ls  # starts is non-decreasing
    span = hi_k - lo_k
    offs = np.concatenate([[0], np.cumsum(span)])
    seg = np.repeat(np.arange(len(use)), span)  # the kink of each stacked sample
    taus = ref.t[lo_k[seg] + (np.arange(offs[-1]) - offs[seg])] - tk[seg]
    nv = np.array([N @ v for v in vk])  # N v_j, each as its own product (the same bits as before)
    bs = nv[seg]
    if frozen is None:
        sigs = _ramp_response_batch(M, bs, taus)
    else:
        sigs = np.zeros((len(taus), M.shape[0]))
    lx, ll, lu0 = lay.x, lay.lam, lay.u(0)
    if frozen is None:
        dsig = sigs @ M.T + np.maximum(taus, 0.0)[:, None] * bs  # bs rows: N v_j
    else:  # a frozen M(t_j) per kink
        dsig = np.empty_like(sigs)
        for j, (o, o2) in enumerate(zip(offs[:-1], offs[1:])):
            sl, Mj = slice(o, o2), frozen[use[j]]
            sigs[sl] = _ramp_response_batch(Mj, bs[sl], taus[sl])
            dsig[sl] = sigs[sl] @ Mj.T + np.maximum(taus[sl], 0.0)[:, None] * bs[sl]
    # every straddling row of every kink at once: its sample, its own row of ``sigs`` and the
    # first row of its stencil window there, grouped by its position in the window (centred,
    # but for the first and last samples): np.matmul of a stack of windows gives each row the
    # bits of its own stencil product, and np.add.at sums the kinks whose windows overlap
    cnt = row_hi - row_lo
    roffs = np.concatenate([[0], np.cumsum(cnt)])
    rseg = np.repeat(np.arange(len(use)), cnt)  # the kink of each straddling row
    rows_all = row_lo[rseg] + (np.arange(roffs[-1]) - roffs[rseg])
    own = rows_all - lo_k[rseg] + offs[rseg]
    first = starts[rows_all] - lo_k[rseg] + offs[rseg]
    pos_all = rows_all - starts[rows_all]
    su = [sigs[:, lay.u(k)] for k in range(2 * m)] + [dsig[:, lay.u(2 * m - 1)]]
    for pos in np.unique(pos_all):
        sel = np.nonzero(pos_all == pos)[0]
        ii = own[sel]
        wins = sigs[first[sel][:, None] + np.arange(ls)[None, :]]  # (r, ls, s)
        d1 = tables[1][pos]
        add = np.empty((len(sel), w))
        add[:, :p] = np.matmul(d1, wins[:, :, lx]) - dsig[ii, lx]
        add[:, p:2 * p] = np.matmul(d1, wins[:, :, ll]) - dsig[ii, ll]
        acc = np.zeros((len(sel), q))
        for order, c in enumerate(coeffs):
            if c == 0.0:
                continue
            val = np.matmul(tables[order][pos], wins[:, :, lu0]) if order else su[0][ii]
            acc += c * (val - su[order][ii])
        add[:, 2 * p:] = acc
        np.add.at(out, rows_all[sel], add)
    return out


def _ramp_response_batch(M: np.ndarray, b: np.ndarray, tau: np.ndarray) -> np.ndarray:
    """``sum_{k>=2} M^(k-2) b_i tau_i^k / k!`` for each pair (0 where ``tau_i <= 0``), ``b`` of
    shape ``(len(tau), s)``, by the Taylor series: ``|tau|`` spans a few samples, so it converges
    fast and without cancellation.  The rows are summed together until every term of the last
    is below 1e-17 of its sum (checked every few terms: the rows done earlier gain only terms
    below that, and the batch is not compacted term by term)."""
    out = np.zeros((len(tau), M.shape[0]))
    idx = np.nonzero(tau > 0)[0]
    if len(idx) == 0:
        return out
    t = tau[idx]
    term = b[idx] * (t * t / 2.0)[:, None]
    acc = term.copy()
    MT = np.ascontiguousarray(M.T)
    for k in range(3, 200):
        term = (term @ MT) * (t / k)[:, None]
        acc += term
        if k % 4 == 0 and np.all(np.abs(term) <= 1e-17 * np.abs(acc)):
            break
    out[idx] = acc
    return out


def refine_reference(ref: Reference, k: int) -> Reference:
    """The same piecewise-linear path on a grid ``k`` times finer (the same horizon)."""
    n = (ref.n - 1) * k + 1
    dt = ref.dt / k
    t = np.arange(n) * dt
    xi = np.broadcast_to(ref.xi[0], (n, ref.xi.shape[1])).copy()
    if ref.kink_times is not None:
        for tj, vj in zip(ref.kink_times, ref.kink_jumps):
            xi += np.maximum(t - tj, 0.0)[:, None] * vj[None, :]
    return replace(ref, t=t, xi=xi, dt=dt)
