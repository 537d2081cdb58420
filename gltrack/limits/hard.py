"""Hard machine limits (``limits: {enforce: hard}``): the minimum-tracking-error trajectory
subject to inequality constraints on the written input derivatives, as a sparse convex QP.

The problem is the GLS solve's, with inequality constraints:

    min 1/2 int |C x - xi|^2 dt + sum_j mu_j^2/2 int |u^(j)|^2 dt
    s.t. x' = A x + B u,  rest at both ends (x, u given, u^(1..m) = 0),
         |u^(k)| <= L_k (k = 1, 2, 3: velocity, acceleration, jerk), lo <= u <= hi.

Discretisation ("discretise, then optimise", exactly): the input is a spline whose
``(m+1)``-th derivative ``w`` is constant on each grid interval (``m`` the highest weighted
order; m = 2: a C^2 cubic spline, piecewise-linear acceleration).  The unknowns are the
knot values of ``z = [x, u, u', ..., u^(m)]`` and the interval values ``w_k``; the
transition ``z_{k+1} = Phi z_k + Gamma w_k`` is the exact solution of the model for that
input, and every cost integral is exact (Van Loan's matrix exponentials; the linear term
against the piecewise-linear reference, its kinks between samples included).  So:

* the written program is what the controller plays: ``setpoints.csv`` carries the knot
  values ``u, u', u''`` of the spline, and the quintic Hermite interpolation between samples
  (:mod:`gltrack.export.resample`) reproduces a cubic/quartic/quintic spline exactly; the
  predicted states are the model's exact response to it;
* a grid-scale ``(-1)^k`` ripple is an ordinary spline: the dynamics see it, the cost
  integrals charge it what it costs in continuous time (``mu_m^2 int |u^(m)|^2`` grows as
  ``dt^-2m`` for it), and the constraints bound the true derivatives at the knots (for
  orders ``m`` and ``m + 1`` everywhere: piecewise linear / constant), so it can neither hide
  in the cost nor be used to meet a limit; the written acceleration of a limited arc is as
  smooth as the continuous constrained optimum (the local-polynomial stencils of the
  previous formulation annihilated the ripple, and the solution used it to meet the
  acceleration limit next to every switch: 574 sign changes on a 2.5 m hoist);
* with no limit active it converges to the same optimum as the GLS solve (the same rest
  conditions, :func:`~gltrack.gls.discretise.rest_conditions`): on the paper's crane the
  setpoints agree to 7.7e-8 m at 10 ms and 4.8e-11 m at 2 ms (fourth order), the
  accelerations to 6.4e-3 and 2.5e-4 m/s^2 (second order).

Written derivatives of order ``<= m`` are knot values of ``z``; order ``m + 1`` (piecewise
constant) is written as the mean of the two adjacent intervals (whose magnitudes the limit
bounds); higher orders as differences of those.  Limits bound the knot values and, between
knots, the interior Bernstein coefficients of each polynomial piece of order ``< m``
(:meth:`SplineGrid.bernstein_rows`): with the knots alone a velocity arc left the
acceleration free to alternate (``a_k + a_{k+1} = 0`` keeps every knot velocity at the
limit while the velocity between them exceeds it).

Solved with Clarabel (interior point) on scaled data: every variable is divided by its
natural size (the peak of the same problem's unconstrained optimum, which transforms with
the problem's units), every limit row by its limit, the objective by its largest
coefficient, so the same problem in mm and ms is the same numerical problem.  Per-axis
solutions are then *polished*: the active set the interior point method found is imposed as
equalities at the exact limits and the KKT system is solved (quasi-definite regularised
factorisation, refined on the exact system: never a factorisation of a singular matrix),
its multipliers checked for sign and the other inequalities for feasibility (a few
primal-dual active-set steps if not), so active limits hold to rounding.  When the polish
fails the interior point solution, solved against limits reduced by a relative
:data:`MARGIN`, is kept: its written values are checked against the exact limits (re-solved
with a larger margin if one is over), and ``HardResult.warnings`` says so.  Norm (cone)
limits keep the interior-point solution the same way.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from math import comb, factorial

import clarabel
import numpy as np
import scipy.linalg as la
import scipy.sparse as sp
import scipy.sparse.linalg as spla

from ..constants import LIMIT_REL_TOL, QUANTITIES
from ..core.model import rest_state
from ..errors import IllPosedError, LimitUnattainable, SolveError
from ..gls.discretise import rest_conditions
from ..gls.problem import Solution, TrackingProblem
from .checks import LimitSet

__all__ = ["solve_hard", "HardResult", "kkt_condition_estimate", "build_qp", "QP", "MARGIN", "SplineGrid", "interval_cost_gram",
           "natural_sizes", "spline_solution", "spline_transition"]

#: limits are reduced by this relative margin in the interior-point solve
MARGIN = 1e-7
#: regularisation of the polish's KKT factorisation (scaled data: P normalised to 1)
_KKT_REG = 1e-12

_STATUS_WORDS = {
    "Solved": "solved",
    "AlmostSolved": "solved to reduced accuracy",
    "PrimalInfeasible": "infeasible: no trajectory satisfies these limits together with the rest-to-rest "
                        "boundary conditions and the dynamics over this duration",
    "AlmostPrimalInfeasible": "almost certainly infeasible: no trajectory satisfies these limits together "
                              "with the boundary conditions",
    "DualInfeasible": "unbounded (the cost can decrease without bound: the problem is ill-posed)",
    "AlmostDualInfeasible": "almost certainly unbounded (ill-posed)",
    "MaxIterations": "stopped at the iteration limit without converging",
    "MaxTime": "stopped at the time limit without converging",
    "NumericalError": "stopped by a numerical error",
    "InsufficientProgress": "stopped: no further progress (numerical difficulties)",
}


@dataclass(frozen=True)
class SplineGrid:
    """Layout of the unknowns: ``v = [z_0 .. z_{n-1}, w_0 .. w_{n-2}]``,
    ``z = [x (p), u (q), u' (q), ..., u^(m) (q)]``, ``w = u^(m+1) (q)``."""

    n: int
    p: int
    q: int
    m: int

    @property
    def nz(self) -> int:
        return self.p + (self.m + 1) * self.q

    @property
    def size(self) -> int:
        return self.n * self.nz + (self.n - 1) * self.q

    def z_index(self, k: np.ndarray | int, comp: int) -> np.ndarray:
        return np.asarray(k) * self.nz + comp

    def order_index(self, order: int, axis: int) -> tuple[np.ndarray, bool]:
        """Indices of the unknowns holding ``u^(order)`` of ``axis``: knots (``order <= m``)
        or intervals (``order == m + 1``); and whether they are knots."""
        if order <= self.m:
            return self.z_index(np.arange(self.n), self.p + order * self.q + axis), True
        return self.n * self.nz + np.arange(self.n - 1) * self.q + axis, False

    def unpack(self, v: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        Z = v[:self.n * self.nz].reshape(self.n, self.nz)
        W = v[self.n * self.nz:].reshape(self.n - 1, self.q)
        return Z, W

    def bernstein_rows(self, order: int, axis: int, dt: float) -> list[sp.csr_matrix]:
        """The interior Bernstein coefficients of ``u^(order)`` of ``axis`` on every interval,
        one matrix (rows = intervals) per coefficient.  On an interval ``u^(order)`` is a
        polynomial of degree ``d = m + 1 - order``; it lies between the smallest and the largest
        of its ``d + 1`` Bernstein coefficients, the first and last of which are its knot
        values: bounding the interior ones as well bounds the played signal between samples,
        not only the written knots (for ``order >= m`` there are none: linear or constant)."""
        d = self.m + 1 - order
        out = []
        ks = np.arange(self.n - 1)
        for jj in range(1, d):
            rows, cols, vals = [], [], []
            for ll in range(jj + 1):
                coef = comb(jj, ll) / comb(d, ll) * dt**ll / factorial(ll)
                o = order + ll
                idx = (ks * self.nz + self.p + o * self.q + axis) if o <= self.m else \
                    (self.n * self.nz + ks * self.q + axis)
                rows.append(ks); cols.append(idx); vals.append(np.full(len(ks), coef))
            out.append(sp.csr_matrix((np.concatenate(vals), (np.concatenate(rows), np.concatenate(cols))),
                                     shape=(self.n - 1, self.size)))
        return out


@dataclass
class QP:
    """``min 1/2 v'Pv + c'v + const  s.t.  Aeq v = beq,  Ain v <= bin,  cones`` in the
    problem's own units; ``v`` laid out by ``grid`` (:class:`SplineGrid`)."""

    P: sp.csc_matrix
    c: np.ndarray
    const: float
    Aeq: sp.csr_matrix
    beq: np.ndarray
    Ain: sp.csr_matrix
    bin: np.ndarray  # the exact limits
    rowscale: np.ndarray  # a natural size of each row of Ain (its limit, or the rail span)
    rows: list[tuple[str, str, str, int]]  # (quantity, axis, side, sample or interval) per row of Ain
    written: np.ndarray  # per row of Ain: it bounds a written value (else the signal between samples)
    cones: list[tuple[sp.csr_matrix, float]]  # |Ai v|_2 <= Li, one per sample and quantity
    cone_rows: list[tuple[str, int]]
    grid: SplineGrid
    Phi: np.ndarray
    Gamma: np.ndarray
    dyn_rows: int  # the first dyn_rows rows of Aeq are the dynamics

    @property
    def n(self) -> int:
        return self.grid.n

    def bin_margin(self, margin: float) -> np.ndarray:
        return self.bin - margin * self.rowscale


@dataclass
class HardResult:
    solution: Solution
    status: str
    verdict: str
    active: list[dict]
    info: dict = field(default_factory=dict)
    #: one-line warnings for the console and ``report.json`` (``hard.warnings``)
    warnings: list[str] = field(default_factory=list)
    #: the QP's unknowns at the solution (layout :class:`SplineGrid`)
    vector: np.ndarray | None = None

    def report(self) -> dict:
        return {"enforce": "hard", "status": self.status, "verdict": self.verdict,
                "active": self.active, **self.info, "warnings": list(self.warnings)}


# --------------------------------------------------------------------------- discretisation


def _augmented(problem: TrackingProblem) -> tuple[np.ndarray, np.ndarray, SplineGrid]:
    """``E`` of ``[z; w]' = E [z; w]`` (``w`` constant) and the cost weight ``Q`` of the
    integrand ``[z; w]' Q [z; w]`` (tracking quadratic part and input weights)."""
    model = problem.model
    p, q, m = model.p, model.q, problem.m
    grid = SplineGrid(problem.reference.n, p, q, m)
    nz = grid.nz
    ne = nz + q
    E = np.zeros((ne, ne))
    E[:p, :p] = model.A
    E[:p, p:p + q] = model.B
    for k in range(m + 1):  # u^(k)' = u^(k+1); the last is w
        E[p + k * q:p + (k + 1) * q, p + (k + 1) * q:p + (k + 2) * q] = np.eye(q)
    Q = np.zeros((ne, ne))
    Q[:p, :p] = model.C.T @ model.C
    for j, mu in enumerate(problem.mus, start=1):
        Q[p + j * q:p + (j + 1) * q, p + j * q:p + (j + 1) * q] += mu**2 * np.eye(q)
    return E, Q, grid


def _moments(E: np.ndarray, h: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """``e^{Eh}``, ``int_0^h e^{Es} ds`` and ``int_0^h s e^{Es} ds`` (one exponential)."""
    ne = E.shape[0]
    big = np.zeros((3 * ne, 3 * ne))
    big[:ne, :ne] = E * h
    big[:ne, ne:2 * ne] = np.eye(ne) * h
    big[ne:2 * ne, 2 * ne:] = np.eye(ne) * h
    X = la.expm(big)
    e, M0, R = X[:ne, :ne], X[:ne, ne:2 * ne], X[:ne, 2 * ne:]
    return e, M0, h * M0 - R  # R = int_0^h e^{E(h-s)} s ds = h M0 - M1


def _gram(E: np.ndarray, Q: np.ndarray, h: float) -> np.ndarray:
    """``int_0^h e^{E's} Q e^{Es} ds`` (Van Loan)."""
    ne = E.shape[0]
    big = np.zeros((2 * ne, 2 * ne))
    big[:ne, :ne] = -E.T * h
    big[:ne, ne:] = Q * h
    big[ne:, ne:] = E * h
    X = la.expm(big)
    Qd = X[ne:, ne:].T @ X[:ne, ne:]
    return 0.5 * (Qd + Qd.T)


def _reference_pieces(ref) -> tuple[np.ndarray, list[list[tuple[float, np.ndarray]]]]:
    """Slope of the reference at the start of each interval ``(n - 1, r)`` and, per interval,
    the kinks strictly inside it as ``(offset from t_k, velocity jump)``."""
    n, dt = ref.n, ref.dt
    inside: list[list[tuple[float, np.ndarray]]] = [[] for _ in range(n - 1)]
    if ref.kink_times is None:
        return np.diff(ref.xi, axis=0) / dt, inside
    kt = np.asarray(ref.kink_times, dtype=float)
    kj = np.asarray(ref.kink_jumps, dtype=float)
    slopes = np.zeros((n - 1, ref.xi.shape[1]))
    eps = 1e-9 * dt
    pos = kt / dt
    near = np.abs(pos - np.round(pos)) * dt <= eps
    cell = np.where(near, np.round(pos), np.floor(pos)).astype(np.int64)  # kink at/after sample `cell`
    for j in range(len(kt)):
        if not np.any(kj[j]):
            continue
        c = int(cell[j])
        if near[j]:
            if c <= n - 2:
                slopes[max(c, 0):] += kj[j]
        elif 0 <= c <= n - 2:
            inside[c].append((float(kt[j] - c * dt), kj[j]))
            slopes[c + 1:] += kj[j]
        elif c < 0:
            slopes += kj[j]
    return slopes, inside


def interval_cost_gram(problem: TrackingProblem) -> np.ndarray:
    """The quadratic part of the cost on one grid interval: ``int_0^dt [z; w]' Q [z; w] ds``
    along the exact transition, ``z = [x, u, .., u^(m)]`` at the interval's start and ``w``
    its constant ``u^(m+1)`` (``Q``: ``C'C`` on the states and ``mu_j^2`` on ``u^(j)``).
    ``build_qp``'s ``P`` is this block summed over the intervals (with the weights of
    ``problem``; zero weights give the tracking part alone)."""
    E, Q, _ = _augmented(problem)
    return _gram(E, Q, problem.reference.dt)


def spline_transition(problem: TrackingProblem) -> tuple[np.ndarray, np.ndarray]:
    """``Phi, Gamma`` of one grid interval, ``z_{k+1} = Phi z_k + Gamma w_k`` (as in
    :func:`build_qp`, without the cost and constraints)."""
    E, _, grid = _augmented(problem)
    X = la.expm(E * problem.reference.dt)
    return X[:grid.nz, :grid.nz], X[:grid.nz, grid.nz:]


def build_qp(problem: TrackingProblem, lset: LimitSet) -> QP:
    model, ref = problem.model, problem.reference
    n, dt = ref.n, ref.dt
    p, q, r = model.p, model.q, model.r
    E, Q, grid = _augmented(problem)
    m = grid.m
    nz, ne = grid.nz, grid.nz + q
    Phi_e, M0, M1 = _moments(E, dt)
    Phi, Gam = Phi_e[:nz, :nz], Phi_e[:nz, nz:]
    Qd = _gram(E, Q, dt)
    # ---- cost: 1/2 sum_k [z_k; w_k]' Qd [z_k; w_k] - g_k . [z_k; w_k] + const
    Ce = np.zeros((r, ne))
    Ce[:, :p] = model.C
    slopes, inside = _reference_pieces(ref)
    g = ref.xi[:-1] @ (Ce @ M0) + slopes @ (Ce @ M1)  # (n - 1, ne)
    xi = ref.xi
    a0, a1 = xi[:-1], xi[1:]
    plain = np.array([not pieces for pieces in inside])
    # exact 1/2 int |xi|^2 over the linear pieces (intervals holding a kink: piece by piece)
    const = float(0.5 * dt / 3.0 * np.sum((a0 * a0 + a0 * a1 + a1 * a1)[plain]))
    for k in np.nonzero(~plain)[0]:
        for tau, jump in inside[k]:
            e_t = la.expm(E * tau)
            _, _, M1r = _moments(E, dt - tau)
            g[k] += jump @ (Ce @ M1r @ e_t)
        pts = [(0.0, xi[k])]
        prev_t, prev_v, slope = 0.0, xi[k], slopes[k].copy()
        for tau, jump in inside[k]:
            v_t = prev_v + slope * (tau - prev_t)
            pts.append((tau, v_t))
            prev_t, prev_v = tau, v_t
            slope = slope + jump
        pts.append((dt, xi[k + 1]))
        for (t0, v0), (t1, v1) in zip(pts[:-1], pts[1:]):
            const += 0.5 * (t1 - t0) * float(v0 @ v0 + v0 @ v1 + v1 @ v1) / 3.0
    Qzz, Qzw, Qww = Qd[:nz, :nz], Qd[:nz, nz:], Qd[nz:, nz:]
    mask = sp.diags(np.r_[np.ones(n - 1), 0.0])
    Pzz = sp.kron(mask, sp.csr_matrix(Qzz))
    Pzw = sp.kron(sp.eye(n, n - 1), sp.csr_matrix(Qzw))
    Pww = sp.kron(sp.identity(n - 1), sp.csr_matrix(Qww))
    P = sp.bmat([[Pzz, Pzw], [Pzw.T, Pww]], format="csc")
    c = -np.concatenate([np.vstack([g[:, :nz], np.zeros((1, nz))]).ravel(), g[:, nz:].ravel()])
    # ---- equalities: exact transitions, then rest at both ends
    dynZ = sp.kron(sp.eye(n - 1, n, k=1), sp.identity(nz)) - sp.kron(sp.eye(n - 1, n), sp.csr_matrix(Phi))
    dynW = -sp.kron(sp.identity(n - 1), sp.csr_matrix(Gam))
    dyn = sp.hstack([dynZ, dynW]).tocsr()
    rc = rest_conditions(problem)
    nv = grid.size
    # at both ends: the rest state and input, and the input derivatives of rc.orders vanish
    fixed = np.r_[np.arange(p + q), [p + k * q + j for k in rc.orders for j in range(q)]].astype(np.int64)
    z0 = np.zeros(nz)
    zf = np.zeros(nz)
    z0[:p], z0[p:p + q], zf[:p], zf[p:p + q] = rc.x0, rc.u0, rc.xf, rc.uf
    ends = np.r_[fixed, (n - 1) * nz + fixed]
    bc = sp.csr_matrix((np.ones(len(ends)), (np.arange(len(ends)), ends)), shape=(len(ends), nv))
    Aeq = sp.vstack([dyn, bc]).tocsr()
    beq = np.concatenate([np.zeros(dyn.shape[0]), z0[fixed], zf[fixed]])
    # ---- inequalities: the knot values (the written ones) and, between knots, the interior
    # Bernstein coefficients of each polynomial piece (the played signal)
    blocks, rhs, rsc, rows, written = [], [], [], [], []
    cones, cone_rows = [], []

    def selector(idx: np.ndarray) -> sp.csr_matrix:
        return sp.csr_matrix((np.ones(len(idx)), (np.arange(len(idx)), idx)), shape=(len(idx), nv))

    def pieces(k: int, j: int) -> list[tuple[sp.csr_matrix, np.ndarray]]:
        """(rows, sample of each row, written?) bounding u^(k) of axis j: knots, then
        Bernstein rows (or the interval values for order m + 1)."""
        idx, knots = grid.order_index(k, j)
        if knots:
            # the ends are fixed at rest for the orders of rc.orders; the others are free there
            inner = np.arange(1, n - 1) if k in rc.orders else np.arange(n)
            out = [(selector(idx[inner]), inner, True)]
            out += [(Bm, np.arange(n - 1), False) for Bm in grid.bernstein_rows(k, j, dt)]
            return out
        return [(selector(idx), np.arange(n - 1), True)]

    for quantity, lims in lset.rates.items():
        k = QUANTITIES[quantity]
        if k > m + 1:
            raise IllPosedError(
                f"a hard {quantity} limit needs a weight on derivative order {k - 1} or higher "
                f"(mu{k - 1}): with mu{m} the highest, the {quantity} of the optimum is unbounded")
        if lset.norm:
            L = lims["norm"]
            per_axis = [pieces(k, j) for j in range(q)]
            for piece in range(len(per_axis[0])):
                mats = [per_axis[j][piece][0] for j in range(q)]
                samples = per_axis[0][piece][1]
                for i, smp in enumerate(samples):
                    Ai = sp.vstack([M[i] for M in mats]).tocsr()
                    cones.append((Ai, L))
                    cone_rows.append((quantity, int(smp)))
            continue
        for j, ax in enumerate(lset.axes):
            if ax not in lims:
                continue
            L = lims[ax]
            for M, samples, wr in pieces(k, j):
                for side, sgn in (("+", 1.0), ("-", -1.0)):
                    blocks.append(sgn * M)
                    written.append(np.full(M.shape[0], wr))
                    rhs.append(np.full(M.shape[0], L)); rsc.append(np.full(M.shape[0], L))
                    rows += [(quantity, ax, side, int(smp)) for smp in samples]
    for j, ax in enumerate(lset.axes):
        if ax not in lset.position:
            continue
        lo, hi = lset.position[ax]
        span = max(hi - lo, 1e-300)
        idx, _ = grid.order_index(0, j)
        parts = [(selector(idx), np.arange(n), True)]
        parts += [(Bm, np.arange(n - 1), False) for Bm in grid.bernstein_rows(0, j, dt)]
        for M, samples, wr in parts:
            for side, sgn, bound in (("+", 1.0, hi), ("-", -1.0, -lo)):
                blocks.append(sgn * M)
                written.append(np.full(M.shape[0], wr))
                rhs.append(np.full(M.shape[0], bound)); rsc.append(np.full(M.shape[0], span))
                rows += [("position", ax, side, int(smp)) for smp in samples]
    if blocks:
        Ain = sp.vstack(blocks).tocsr()
        bin_, rowscale, wmask = np.concatenate(rhs), np.concatenate(rsc), np.concatenate(written)
    else:
        Ain = sp.csr_matrix((0, nv))
        bin_ = rowscale = np.zeros(0)
        wmask = np.zeros(0, bool)
    return QP(P, c, const, Aeq, beq, Ain, bin_, rowscale, rows, wmask, cones, cone_rows, grid, Phi, Gam, dyn.shape[0])


# --------------------------------------------------------------------------- scaling


def _kkt_solve(P: sp.spmatrix, A: sp.spmatrix, c: np.ndarray, b: np.ndarray,
               reg: float = _KKT_REG, refine: int = 30) -> tuple[np.ndarray | None, np.ndarray, float]:
    """Solve ``min 1/2 v'Pv + c'v s.t. A v = b`` by its KKT system: a quasi-definite
    regularised factorisation (``+reg`` / ``-reg`` on the diagonal blocks, never singular,
    so SuperLU never meets a zero pivot) refined against the exact system.  Returns the
    primal, the multipliers and the relative residual of the exact system."""
    nv, na = P.shape[0], A.shape[0]
    K0 = sp.bmat([[P, A.T], [A, None]], format="csc")
    Kr = (K0 + sp.diags(np.r_[np.full(nv, reg), np.full(na, -reg)])).tocsc()
    rhs = np.concatenate([-c, b])
    try:
        lu = spla.splu(Kr, permc_spec="COLAMD", diag_pivot_thresh=0.1)
    except RuntimeError:
        return None, np.zeros(na), np.inf
    s = lu.solve(rhs)
    norm = max(float(np.abs(rhs).max()), 1e-300)
    res = np.inf
    for _ in range(refine):
        rr = rhs - K0 @ s
        res = float(np.abs(rr).max()) / norm
        if not np.isfinite(res) or res <= 1e-14:
            break
        s = s + lu.solve(rr)
    rr = rhs - K0 @ s
    res = float(np.abs(rr).max()) / norm
    if not np.all(np.isfinite(s)):
        return None, np.zeros(na), np.inf
    return s[:nv], s[nv:], res


def natural_sizes(problem: TrackingProblem, qp: QP) -> np.ndarray:
    """The size of each unknown: the peak of the unconstrained optimum's component (states,
    each input derivative order and axis), which changes with the problem's units exactly as
    the unknown does.  Found on a first scaling from the path alone (travel over the time of
    the motion)."""
    grid = qp.grid
    ref = problem.reference
    m, n = grid.m, grid.n
    # first guess: travel Y over the motion's characteristic time T
    travel = float(np.abs(ref.xi - ref.xi[0]).max())
    speed = float(np.abs(np.diff(ref.xi, axis=0)).max()) / ref.dt
    Y = travel if travel > 0 else max(float(np.abs(ref.xi).max()), 1.0)
    T = Y / speed if speed > 0 else ref.t[-1]
    xs, us = [], []
    for y in ref.xi[[0, -1]]:
        x_, u_ = rest_state(problem.model, y)
        xs.append(np.abs(x_)); us.append(np.abs(u_))
    X = np.maximum.reduce(xs)
    U = np.maximum.reduce(us)
    X = np.where(X > 1e-12 * max(X.max(), 1e-300), X, max(X.max(), Y) / T)
    Uall = max(U.max(), Y)
    U = np.where(U > 1e-12 * Uall, U, Uall)
    guess_z = np.concatenate([X] + [U / T**j for j in range(m + 1)])
    guess_w = U / T ** (m + 1)
    s0 = np.concatenate([np.tile(guess_z, n), np.tile(guess_w, n - 1)])
    sc = _scale(qp, s0)
    v, _, res = _kkt_solve(sc.P, sc.Aeq, sc.c, sc.beq)
    if v is None or not res < 1e-6:
        return s0
    Z, W = grid.unpack(s0 * v)
    pz = np.abs(Z).max(axis=0)
    pw = np.abs(W).max(axis=0)
    # components the unconstrained optimum leaves at rest keep the guess (of the same order)
    pz = np.where(pz > 1e-9 * guess_z, pz, guess_z)
    pw = np.where(pw > 1e-9 * guess_w, pw, guess_w)
    return np.concatenate([np.tile(pz, n), np.tile(pw, n - 1)])


def _row_sizes(A: sp.spmatrix) -> np.ndarray:
    r = np.asarray(abs(A).max(axis=1).todense()).ravel()
    return np.where(r > 0, r, 1.0)


@dataclass
class _Scaled:
    """The QP in scaled unknowns ``v = S vs`` with normalised rows."""

    P: sp.csc_matrix
    c: np.ndarray
    Aeq: sp.csr_matrix
    beq: np.ndarray
    Ain: sp.csr_matrix  # rows divided by their natural size: the limit reads 1
    bin: np.ndarray
    s: np.ndarray
    obj: float  # the objective was divided by this


def _scale(qp: QP, s: np.ndarray) -> _Scaled:
    S = sp.diags(s)
    P = (S @ qp.P @ S).tocsc()
    obj = max(float(abs(P).max()), 1e-300)
    Aeq = (qp.Aeq @ S).tocsr()
    req = _row_sizes(Aeq)
    Aeq = (sp.diags(1.0 / req) @ Aeq).tocsr()
    Ain = qp.Ain
    if Ain.shape[0]:
        Ain = (sp.diags(1.0 / qp.rowscale) @ Ain @ S).tocsr()
    return _Scaled((P / obj).tocsc(), s * qp.c / obj, Aeq, qp.beq / req, Ain,
                   qp.bin / np.where(qp.rowscale > 0, qp.rowscale, 1.0), s, obj)


# --------------------------------------------------------------------------- solve


def _clarabel(qp: QP, sc: _Scaled, margin: float, max_iter: int):
    nv = sc.P.shape[0]
    Ablocks, b = [sc.Aeq], [sc.beq]
    cones = [clarabel.ZeroConeT(sc.Aeq.shape[0])]
    if sc.Ain.shape[0]:
        Ablocks.append(sc.Ain)
        b.append(sc.bin - margin * (qp.rowscale / np.where(qp.rowscale > 0, qp.rowscale, 1.0)))
        cones.append(clarabel.NonnegativeConeT(sc.Ain.shape[0]))
    for Ai, L in qp.cones:
        As = Ai @ sp.diags(sc.s) / L
        Ablocks.append(sp.vstack([sp.csr_matrix((1, nv)), -As]))
        b.append(np.concatenate([[1.0 - margin], np.zeros(Ai.shape[0])]))
        cones.append(clarabel.SecondOrderConeT(Ai.shape[0] + 1))
    settings = clarabel.DefaultSettings()
    settings.verbose = False
    settings.max_iter = max_iter
    settings.tol_gap_abs = 1e-12  # scaled data: sharp enough to tell the active limits
    settings.tol_gap_rel = 1e-12
    settings.tol_feas = 1e-12
    settings.tol_ktratio = 1e-10
    solver = clarabel.DefaultSolver(sp.triu(sc.P).tocsc(), sc.c, sp.vstack(Ablocks).tocsc(),
                                    np.concatenate(b), cones, settings)
    sol = solver.solve()
    return sol, str(sol.status).split(".")[-1]


def solve_hard(problem: TrackingProblem, lset: LimitSet, *, polish: bool = True, max_iter: int = 200) -> HardResult:
    """The minimum-tracking-error trajectory within the hard limits of ``lset``."""
    _precheck(problem, lset)
    qp = build_qp(problem, lset)
    sc = _scale(qp, natural_sizes(problem, qp))
    warnings: list[str] = []
    margin = MARGIN
    status, iters, sol = "", 0, None
    if qp.Ain.shape[0] == 0 and not qp.cones:
        vs, _, res = _kkt_solve(sc.P, sc.Aeq, sc.c, sc.beq)
        if vs is None or not res <= 1e-9:
            raise SolveError(f"the hard-limit QP (no limit to enforce) could not be solved: KKT residual {res:.3g}")
        status = "Solved"
        y_in = np.zeros(0)
    else:
        sol, status = _clarabel(qp, sc, margin, max_iter)
        iters = int(sol.iterations)
        verdict = _STATUS_WORDS.get(status, status)
        if status in ("PrimalInfeasible", "AlmostPrimalInfeasible"):
            raise LimitUnattainable(f"hard limits cannot be met: the QP solver (Clarabel) reports the problem "
                                    f"{verdict}")
        if status not in ("Solved", "AlmostSolved"):
            raise SolveError(f"the hard-limit QP was not solved: Clarabel {verdict} (status {status})")
        vs = np.asarray(sol.x)
        y_in = np.asarray(sol.z)[sc.Aeq.shape[0]:sc.Aeq.shape[0] + sc.Ain.shape[0]]
    verdict = _STATUS_WORDS.get(status, status)
    info = {"solver": f"clarabel {clarabel.__version__}", "iterations": iters,
            "discretisation": f"exact spline: u^({problem.m + 1}) constant per interval"}
    polished = False
    if qp.Ain.shape[0] and polish and not qp.cones:
        # an interior point solution to reduced accuracy: its objective is good to about 1e-7
        v2, act, msg = _polish(sc, vs, y_in, margin, 1e-9 if status == "Solved" else 1e-6)
        if v2 is not None:
            vs, polished = v2, True
            active_mask = _at_limit(sc, vs, 1e-9)
        else:
            info["polish_failed"] = msg
            warnings.append(f"hard limits: the active-set polish failed ({msg}); the interior-point solution "
                            f"is written (limits reduced by a relative {margin:g}, met on the written values)")
            active_mask = _at_limit(sc, vs, margin + 1e-6)
    else:
        active_mask = _at_limit(sc, vs, margin + 1e-6)
    if not polished and (qp.Ain.shape[0] or qp.cones) and sol is not None:
        # the interior-point solution: its written values must meet the exact limits
        for _ in range(3):
            if _within(qp, sc.s * vs):
                break
            margin *= 100.0
            sol, status = _clarabel(qp, sc, margin, max_iter)
            if status not in ("Solved", "AlmostSolved"):
                raise SolveError(f"the hard-limit QP was not solved with a margin of {margin:g}: Clarabel "
                                 f"{_STATUS_WORDS.get(status, status)} (status {status})")
            vs = np.asarray(sol.x)
            iters += int(sol.iterations)
        else:
            if not _within(qp, sc.s * vs):
                raise SolveError("the hard-limit QP solution breaks its own limits even with a margin "
                                 f"of {margin:g} (the interior point method is not accurate enough)")
        if margin != MARGIN:
            info["margin"] = margin
            warnings.append(f"hard limits: re-solved with the limits reduced by a relative {margin:g} so that the "
                            "written values meet them")
        info["iterations"] = iters
    info["polished"] = polished
    v = sc.s * vs
    info["objective"] = float(0.5 * v @ (qp.P @ v) + qp.c @ v + qp.const)
    solution = spline_solution(problem, qp, v, status)
    active = _active_intervals(qp, active_mask, problem.reference.t)
    if qp.cones:
        active += _active_cones(qp, v, problem.reference.t)
    return HardResult(solution, status, verdict, active, info, warnings, v)


def _within(qp: QP, v: np.ndarray) -> bool:
    if qp.Ain.shape[0]:
        over = qp.Ain @ v - qp.bin
        if np.any(over > LIMIT_REL_TOL * 0.5 * qp.rowscale):
            return False
    for Ai, L in qp.cones:
        if np.linalg.norm(Ai @ v) > L * (1 + 0.5 * LIMIT_REL_TOL):
            return False
    return True


def _precheck(problem: TrackingProblem, lset: LimitSet) -> None:
    """Limits the boundary conditions already break (rest positions outside the rails)."""
    ref = problem.reference
    for label, y in (("start", ref.xi[0]), ("end", ref.xi[-1])):
        _, u = rest_state(problem.model, y)
        for j, ax in enumerate(lset.axes):
            if ax in lset.position:
                lo, hi = lset.position[ax]
                if not lo <= u[j] <= hi:
                    raise LimitUnattainable(
                        f"position limit [{lo:g}, {hi:g}] on {ax} cannot be met: the rest position at the "
                        f"{label} of the path is {ax} = {u[j]:.6g} (hard limits are infeasible)")


def _at_limit(sc: _Scaled, v: np.ndarray, tol: float) -> np.ndarray:
    """Rows (normalised: the limit reads 1) within ``tol`` of their exact limit."""
    if not sc.Ain.shape[0]:
        return np.zeros(0, bool)
    return sc.bin - sc.Ain @ v <= tol


def _polish(sc: _Scaled, v: np.ndarray, y: np.ndarray, margin: float, accuracy: float = 1e-9,
            max_rounds: int = 20):
    """Active-set polish of the interior-point solution: impose a candidate active set as
    equalities at the exact limits (no margin), solve the KKT system, add the rows that
    solution breaks, and accept it when it meets every limit and its objective is no worse
    than the interior point's (to that solution's own ``accuracy``, relative).

    The candidates are the rows whose multiplier exceeds a threshold (or its slack).  Near
    bang-bang optima (small weights) are degenerate: limits that are active with a zero
    multiplier (a knot row and the Bernstein row beside it on a velocity arc), and directions
    along which the objective is flat to 1e-12, so a multiplier-sign test would misjudge
    them; the objective and feasibility tests do not.  Returns ``(v, active, message)``,
    ``v`` None when no candidate passes."""
    slack = np.maximum(sc.bin - margin - sc.Ain @ v, 0.0)
    obj0 = _objective(sc, v)
    tol = accuracy * max(abs(obj0), abs(float(sc.c @ v)), 1e-300)
    ytop = max(float(y.max()), 1e-300)
    cands = [y > slack] + [y > f * ytop for f in (1e-5, 1e-4, 1e-6, 1e-3, 1e-7)]
    msg = "no candidate active set gave a solution within the limits"
    tried: list[np.ndarray] = []
    for act in cands:
        if any(np.array_equal(act, t) for t in tried):
            continue
        tried.append(act)
        act = act.copy()
        for _ in range(max_rounds):
            A = sp.vstack([sc.Aeq, sc.Ain[act]]).tocsr()
            b = np.concatenate([sc.beq, sc.bin[act]])
            vv, mult, res = _kkt_solve(sc.P, A, sc.c, b)
            if vv is None or not res <= 1e-9:
                msg = "the KKT system of the active set is inconsistent (conflicting active limits)"
                break
            viol = sc.Ain @ vv - sc.bin
            add = (~act) & (viol > 1e-12)
            if not add.any():
                # optimal (multipliers of the active limits >= 0), or at least as good as the
                # interior point
                lam = mult[sc.Aeq.shape[0]:]
                certified = lam.size == 0 or lam.min() >= -1e-9 * max(float(np.abs(lam).max()), 1e-300)
                if certified or _objective(sc, vv) <= obj0 + tol:
                    return vv, act, ""
                msg = "the active-set solution is worse than the interior-point solution"
                break
            act |= _worst_of_each_run(add, viol)
    return None, np.zeros(len(y), bool), msg


def _worst_of_each_run(add: np.ndarray, viol: np.ndarray) -> np.ndarray:
    """Of each run of consecutive broken rows (one limit over consecutive samples), the most
    broken one: adding a whole run at once can impose limits that cannot hold together."""
    idx = np.nonzero(add)[0]
    out = np.zeros_like(add)
    for a, b in _runs(idx):
        out[a + int(np.argmax(viol[a:b + 1]))] = True
    return out


def _objective(sc: _Scaled, v: np.ndarray) -> float:
    return float(0.5 * v @ (sc.P @ v) + sc.c @ v)


def spline_solution(problem: TrackingProblem, qp: QP, v: np.ndarray, status: str) -> Solution:
    """The :class:`~gltrack.gls.problem.Solution` of the QP's unknowns ``v`` (layout
    ``qp.grid``): states and the written input derivatives at the knots (order ``m + 1`` as
    the mean of the adjacent intervals), the transition and boundary residuals."""
    grid = qp.grid
    n, p, q, m = grid.n, grid.p, grid.q, grid.m
    ref = problem.reference
    Z, W = grid.unpack(v)
    x = Z[:, :p].copy()
    du = [Z[:, p + k * q:p + (k + 1) * q].copy() for k in range(m + 1)]
    # order m + 1 is constant per interval: at a knot the mean of its two intervals
    wk = np.empty((n, q))
    wk[0], wk[-1] = W[0], W[-1]
    wk[1:-1] = 0.5 * (W[:-1] + W[1:])
    du.append(wk)
    while len(du) < max(4, 2 * m + 1):
        du.append(np.gradient(du[-1], ref.dt, axis=0))
    # residuals: the exact transition, scaled by each component's size
    dz = Z[1:] - Z[:-1] @ qp.Phi.T - W @ qp.Gamma.T
    size = np.maximum(np.abs(Z).max(axis=0), 1e-300)
    res = {"dynamics_rel": float((np.abs(dz) / size).max())}
    rc = rest_conditions(problem)
    bc = [x[0] - rc.x0, x[-1] - rc.xf, du[0][0] - rc.u0, du[0][-1] - rc.uf]
    bc += [du[k][i] for k in rc.orders for i in (0, -1)]
    res["boundary_max"] = float(max(np.abs(b).max() for b in bc))
    lam = np.full((n, p), np.nan)  # the QP has no co-state; see the dynamics multipliers
    return Solution(ref.t, x, lam, du[0], du, res, f"hard-qp ({status})")


def _runs(idx: np.ndarray) -> list[tuple[int, int]]:
    if len(idx) == 0:
        return []
    idx = np.sort(idx)
    breaks = np.nonzero(np.diff(idx) > 1)[0]
    starts = np.concatenate([[idx[0]], idx[breaks + 1]])
    ends = np.concatenate([idx[breaks], [idx[-1]]])
    return list(zip(starts.tolist(), ends.tolist()))


def _active_intervals(qp: QP, mask: np.ndarray, t: np.ndarray) -> list[dict]:
    groups: dict[tuple[str, str, str], list[int]] = {}
    for i in np.nonzero(mask & qp.written)[0]:  # where a written value is at its limit
        quantity, ax, side, k = qp.rows[i]
        groups.setdefault((quantity, ax, side), []).append(k)
    out = []
    for (quantity, ax, side), ks in groups.items():
        runs = _runs(np.array(ks))
        out.append({"quantity": quantity, "axis": ax, "side": "upper" if side == "+" else "lower",
                    "samples": len(ks), "intervals": [[float(t[a]), float(t[b])] for a, b in runs]})
    return out


def _active_cones(qp: QP, v: np.ndarray, t: np.ndarray) -> list[dict]:
    groups: dict[str, list[int]] = {}
    for (Ai, L), (quantity, k) in zip(qp.cones, qp.cone_rows):
        if np.linalg.norm(Ai @ v) >= L * (1 - 1e-6):
            groups.setdefault(quantity, []).append(k)
    return [{"quantity": qn, "axis": "norm", "side": "upper", "samples": len(ks),
             "intervals": [[float(t[a]), float(t[b])] for a, b in _runs(np.array(ks))]}
            for qn, ks in groups.items()]


def kkt_condition_estimate(problem: TrackingProblem, lset) -> float:
    """1-norm condition estimate (Hager–Higham, ``onenormest`` of the system and of its
    inverse) of the hard-limit QP's equality-constrained KKT system ``[P Aeqᵀ; Aeq -δI]``
    (the dynamics and the rest conditions; ``δ`` a 1e-14 relative regularisation, so a
    rank-deficient equality set gives a large figure instead of a failed factorisation).
    The active limit rows are left out: between samples they are dependent by construction.
    NaN when it cannot be estimated."""
    qp = build_qp(problem, lset)
    A = qp.Aeq.tocsr()
    scale = max(float(abs(qp.P).max()), float(abs(A).max()), 1e-300)
    K = sp.bmat([[qp.P, A.T], [A, -1e-14 * scale * sp.identity(A.shape[0])]], format="csc")
    state = np.random.get_state()  # onenormest draws random start vectors: keep reports reproducible
    try:
        np.random.seed(12345)
        lu = spla.splu(K)
        n = K.shape[0]
        inv = spla.LinearOperator((n, n), matvec=lu.solve, rmatvec=lambda b: lu.solve(b, trans="T"), dtype=float)
        return float(spla.onenormest(K) * spla.onenormest(inv))
    except (RuntimeError, ValueError):  # not factorable: no estimate
        return float("nan")
    finally:
        np.random.set_state(state)
