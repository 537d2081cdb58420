"""Hard machine limits (``limits: {enforce: hard}``): the minimum-tracking-error trajectory
subject to inequality constraints on the written input derivatives, as a sparse convex QP.

Same problem as the GLS solve, discretised on the same grid with the same operators:

    min 1/2 int |C x - xi|^2 dt + sum_j mu_j^2/2 int |u^(j)|^2 dt
    s.t. x' = A x + B u,  rest at both ends (x, u given, u^(1..m) = 0),
         |u^(k)| <= L_k (k = 1, 2, 3: velocity, acceleration, jerk), lo <= u <= hi,

* unknowns: the samples of ``x`` and ``u``; every input derivative is ``D_k u`` with the
  local-polynomial matrices of the GLS solve (:func:`gltrack.gls.discretise.chain_matrices`), so the
  constraints bound exactly the values written to ``setpoints.csv``;
* dynamics: collocation ``D_1 x = A x + B u`` at every sample but the two ends, whose rows
  the state boundary conditions replace (as in the GLS system); the GLS's centred stencil
  in the interior, shorter centred stencils next to the ends (:func:`centred_d1` says why);
* cost: quadrature of the continuous cost: the trapezoidal rule for the quadratic terms
  (smooth integrands whose derivative vanishes at the rest ends, so O(dt^4)), and for the
  linear term ``-int xi . C x`` an exact integral against the piecewise-linear reference
  (:func:`tracking_load`);
* per-axis limits are linear inequalities per sample; ``norm: true`` limits are second-order
  cones ``|D_k u (t_i)|_2 <= L``.

This is "discretise, then optimise"; the GLS solve is "optimise, then discretise".  Both
converge to the continuous optimum; with no limit active they agree to their discretisation
error (on the paper's crane at 10 ms: setpoints within 6e-6 m, accelerations within 6e-3
m/s^2; the tests pin these).

Solved with Clarabel (interior point).  Per-axis solutions are then *polished*: the active
set the interior point method found is imposed as equalities and the equality-constrained
QP is solved directly (sparse LU), its multipliers checked for sign and the other
inequalities for feasibility (a few primal-dual active-set steps if not), so active limits
hold to rounding and the dynamics and boundary conditions exactly.  Norm (cone) limits keep
the interior-point solution, solved against limits reduced by a relative 1e-7 so that its
feasibility tolerance cannot put a written value over the limit.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
import scipy.sparse as sp

from ..constants import QUANTITIES
from ..core.diffmat import fornberg_weights
from ..core.model import rest_state
from ..errors import LimitUnattainable, SolveError
from ..gls.discretise import chain_matrices, rest_conditions
from ..gls.problem import Solution, TrackingProblem
from .checks import LimitSet

__all__ = ["solve_hard", "HardResult", "build_qp", "QP", "MARGIN"]

#: limits are reduced by this relative margin in the interior-point solve
MARGIN = 1e-7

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


@dataclass
class QP:
    """``min 1/2 v'Pv + c'v  s.t.  Aeq v = beq,  Ain v <= bin,  cones``; ``v = [x, u]``
    time-major per signal block (all x samples, then all u samples)."""

    P: sp.csc_matrix
    c: np.ndarray
    const: float
    Aeq: sp.csr_matrix
    beq: np.ndarray
    Ain: sp.csr_matrix
    bin: np.ndarray  # the exact limits
    bin_margin: np.ndarray  # the limits reduced by the margin (for the interior-point solve)
    rows: list[tuple[str, str, str, int]]  # (quantity, axis, side, sample) per row of Ain
    cones: list[tuple[sp.csr_matrix, float]]  # |Ai v|_2 <= Li, one per sample and quantity
    cone_rows: list[tuple[str, int]]
    n: int
    p: int
    q: int
    chain: list[sp.csr_matrix]
    dyn_rows: int  # the first dyn_rows rows of Aeq are the dynamics


@dataclass
class HardResult:
    solution: Solution
    status: str
    verdict: str
    active: list[dict]
    info: dict = field(default_factory=dict)

    def report(self) -> dict:
        return {"enforce": "hard", "status": self.status, "verdict": self.verdict,
                "active": self.active, **self.info}


def trapezoid_weights(n: int, dt: float) -> np.ndarray:
    w = np.full(n, dt)
    w[0] = w[-1] = dt / 2
    return w


def centred_d1(n: int, dt: float, support: int) -> sp.csr_matrix:
    """First-derivative matrix for the dynamics rows: the GLS's centred stencil of
    ``support`` points in the interior; next to the ends the widest *centred* stencil that
    fits (3, 5, ... points) instead of the one-sided one.  Rows 0 and n-1 (replaced by the
    boundary conditions) are left empty.

    Why: in the QP the co-state is the multiplier of these rows, so it is governed by the
    *transpose* of this matrix.  The transpose of a centred stencil is (minus) a centred
    stencil, a consistent derivative; the transpose of the one-sided boundary rows is not,
    and on the paper's crane it put a 1e-4 m boundary layer into the setpoints (5e-6 m
    with centred rows, the GLS solve's own discretisation error being 3e-6 m).
    """
    half = support // 2
    rows, cols, vals = [], [], []
    for k in range(1, n - 1):
        h = min(half, k, n - 1 - k)
        offs = np.arange(-h, h + 1)
        w = fornberg_weights(offs.astype(float), 1) / dt
        rows += [k] * len(offs)
        cols += (k + offs).tolist()
        vals += w.tolist()
    return sp.csr_matrix((vals, (rows, cols)), shape=(n, n))


_GAUSS_X, _GAUSS_W = np.polynomial.legendre.leggauss(3)


def tracking_load(ref) -> np.ndarray:
    """``g_k = int xi(t) psi_k(t) dt``, shape ``(n, r)``: the linear term of the tracking cost
    ``-int xi . C x dt`` for ``x`` interpolated by local cubics (``psi_k`` their cardinal
    functions), integrated exactly against the piecewise-linear reference (Gauss-Legendre on
    each piece between samples and kinks).

    The trapezoidal rule would be O(dt^2) here: the reference has a kink between samples at
    every waypoint.  With the cubic interpolant the error is O(dt^4).
    """
    n, dt = ref.n, ref.dt
    t = ref.t
    if ref.kink_times is None:
        return trapezoid_weights(n, dt)[:, None] * ref.xi
    kt = np.asarray(ref.kink_times, dtype=float)
    kj = np.asarray(ref.kink_jumps, dtype=float)
    x0 = ref.xi[0]

    def xi_at(tt: np.ndarray) -> np.ndarray:
        return x0[None, :] + np.maximum(tt[:, None] - kt[None, :], 0.0) @ kj

    g = np.zeros_like(ref.xi)
    for i in range(n - 1):
        a, b = t[i], t[i + 1]
        cuts = kt[(kt > a) & (kt < b)]
        edges = np.concatenate([[a], np.sort(cuts), [b]])
        j0 = min(max(i - 1, 0), n - 4)
        nodes = t[j0:j0 + 4]
        for lo, hi in zip(edges[:-1], edges[1:]):
            tg = 0.5 * (hi - lo) * _GAUSS_X + 0.5 * (hi + lo)
            wg = 0.5 * (hi - lo) * _GAUSS_W
            # Lagrange basis of the 4 window nodes at the Gauss points
            L = np.ones((4, 3))
            for aa in range(4):
                for bb in range(4):
                    if aa != bb:
                        L[aa] *= (tg - nodes[bb]) / (nodes[aa] - nodes[bb])
            g[j0:j0 + 4] += (L * wg[None, :]) @ xi_at(tg)
    return g


def build_qp(problem: TrackingProblem, lset: LimitSet, margin: float = MARGIN) -> QP:
    model, ref = problem.model, problem.reference
    A, B, C = model.A, model.B, model.C
    p, q, n, dt = model.p, model.q, ref.n, ref.dt
    m = problem.m
    chain = chain_matrices(n, dt, problem.support, m)
    W = trapezoid_weights(n, dt)
    Wd = sp.diags(W)
    nx, nu = n * p, n * q
    Iq = sp.identity(q, format="csr")
    # cost
    Pxx = sp.kron(Wd, sp.csr_matrix(C.T @ C))
    Puu = sp.csr_matrix((nu, nu))
    for j, mu in enumerate(problem.mus, start=1):
        if mu:
            Dj = chain[j]
            Puu = Puu + mu**2 * sp.kron(Dj.T @ Wd @ Dj, Iq)
    P = sp.block_diag([Pxx, Puu]).tocsc()
    c = np.concatenate([-(tracking_load(ref) @ C).ravel(), np.zeros(nu)])
    const = 0.5 * float(np.sum(W[:, None] * ref.xi**2))
    # dynamics at the inner samples: dt (D1 x - A x - B u) = 0
    inner = sp.identity(n, format="csr")[1:n - 1]
    Gx = sp.kron(centred_d1(n, dt, problem.support)[1:n - 1], sp.identity(p)) - sp.kron(inner, sp.csr_matrix(A))
    Gu = -sp.kron(inner, sp.csr_matrix(B))
    dyn = dt * sp.hstack([Gx, Gu])
    # boundary conditions
    rc = rest_conditions(problem)
    bc_rows, bc_rhs = [], []

    def unit(col: int) -> sp.csr_matrix:
        return sp.csr_matrix(([1.0], ([0], [col])), shape=(1, nx + nu))

    for k, xv, uv in rc.ends:
        for i in range(p):
            bc_rows.append(unit(k * p + i)); bc_rhs.append(xv[i])
        for i in range(q):
            bc_rows.append(unit(nx + k * q + i)); bc_rhs.append(uv[i])
        for order in rc.orders:
            row = chain[order].getrow(k) * dt**order
            for i in range(q):
                cols = nx + row.indices * q + i
                bc_rows.append(sp.csr_matrix((row.data, (np.zeros(len(cols), int), cols)), shape=(1, nx + nu)))
                bc_rhs.append(0.0)
    Aeq = sp.vstack([dyn] + bc_rows).tocsr()
    beq = np.concatenate([np.zeros(dyn.shape[0]), bc_rhs])
    # inequalities
    blocks, rhs, rhs_m, rows = [], [], [], []
    cones, cone_rows = [], []
    zx = sp.csr_matrix((n, nx))
    for quantity, lims in lset.rates.items():
        k = QUANTITIES[quantity]
        Dk = chain[k] * dt**k  # rows scaled to O(1)
        if lset.norm:
            L = lims["norm"] * dt**k * (1 - margin)  # cones: only the reduced limit is used
            Dfull = sp.hstack([sp.csr_matrix((nu, nx)), sp.kron(Dk, Iq)]).tocsr()
            for i in range(n):
                cones.append((Dfull[i * q:(i + 1) * q], L))
                cone_rows.append((quantity, i))
            continue
        for j, ax in enumerate(lset.axes):
            if ax not in lims:
                continue
            L = lims[ax] * dt**k
            sel = sp.csr_matrix((np.ones(n), (np.arange(n), np.arange(n) * q + j)), shape=(n, nu))
            Dj = sp.hstack([zx, Dk @ sel]).tocsr()
            for side, sgn in (("+", 1.0), ("-", -1.0)):
                blocks.append(sgn * Dj)
                rhs.append(np.full(n, L))
                rhs_m.append(np.full(n, L * (1 - margin)))
                rows += [(quantity, ax, side, i) for i in range(n)]
    for j, ax in enumerate(lset.axes):
        if ax not in lset.position:
            continue
        lo, hi = lset.position[ax]
        span = hi - lo
        sel = sp.csr_matrix((np.ones(n), (np.arange(n), nx + np.arange(n) * q + j)), shape=(n, nx + nu))
        shrink = margin * span
        blocks += [sel, -sel]
        rhs += [np.full(n, hi), np.full(n, -lo)]
        rhs_m += [np.full(n, hi - shrink), np.full(n, -(lo + shrink))]
        rows += [("position", ax, "+", i) for i in range(n)] + [("position", ax, "-", i) for i in range(n)]
    if blocks:
        Ain = sp.vstack(blocks).tocsr()
        bin_, bin_m = np.concatenate(rhs), np.concatenate(rhs_m)
    else:
        Ain = sp.csr_matrix((0, nx + nu))
        bin_ = bin_m = np.zeros(0)
    return QP(P, c, const, Aeq, beq, Ain, bin_, bin_m, rows, cones, cone_rows, n, p, q, chain, dyn.shape[0])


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


def solve_hard(problem: TrackingProblem, lset: LimitSet, *, polish: bool = True, max_iter: int = 200) -> HardResult:
    """The minimum-tracking-error trajectory within the hard limits of ``lset``."""
    import clarabel  # noqa: PLC0415 (loaded only for hard limits)

    _precheck(problem, lset)
    qp = build_qp(problem, lset)
    nv = qp.P.shape[0]
    # objective scaling: the tracking Hessian to O(1)
    s_obj = 1.0 / problem.reference.dt
    Ablocks = [qp.Aeq]
    b = [qp.beq]
    cones = [clarabel.ZeroConeT(qp.Aeq.shape[0])]
    if qp.Ain.shape[0]:
        Ablocks.append(qp.Ain)
        b.append(qp.bin_margin)
        cones.append(clarabel.NonnegativeConeT(qp.Ain.shape[0]))
    for Ai, L in qp.cones:
        Ablocks.append(sp.vstack([sp.csr_matrix((1, nv)), -Ai]))
        b.append(np.concatenate([[L], np.zeros(Ai.shape[0])]))
        cones.append(clarabel.SecondOrderConeT(Ai.shape[0] + 1))
    Aall = sp.vstack(Ablocks).tocsc()
    ball = np.concatenate(b)
    settings = clarabel.DefaultSettings()
    settings.verbose = False
    settings.max_iter = max_iter
    settings.tol_gap_abs = 1e-10
    settings.tol_gap_rel = 1e-10
    settings.tol_feas = 1e-10
    settings.tol_ktratio = 1e-8
    P = sp.triu(qp.P * s_obj).tocsc()
    solver = clarabel.DefaultSolver(P, qp.c * s_obj, Aall, ball, cones, settings)
    sol = solver.solve()
    status = str(sol.status).split(".")[-1]
    verdict = _STATUS_WORDS.get(status, status)
    if status in ("PrimalInfeasible", "AlmostPrimalInfeasible"):
        raise LimitUnattainable(f"hard limits cannot be met: the QP solver (Clarabel) reports the problem "
                                f"{verdict}")
    if status not in ("Solved", "AlmostSolved"):
        raise SolveError(f"the hard-limit QP was not solved: Clarabel {verdict} (status {status})")
    v = np.asarray(sol.x)
    z = np.asarray(sol.z)
    neq, nin = qp.Aeq.shape[0], qp.Ain.shape[0]
    y_in = z[neq:neq + nin]
    info = {"solver": f"clarabel {clarabel.__version__}", "iterations": int(sol.iterations)}
    polished = False
    if polish and not qp.cones:
        v2, act, msg = _polish(qp, v, y_in)
        if v2 is not None:
            v, polished = v2, True
            active_mask = act
        else:
            info["polish_failed"] = msg
            active_mask = _active_from_ipm(qp, v, y_in)
    else:
        active_mask = _active_from_ipm(qp, v, y_in)
    info["polished"] = polished
    obj = 0.5 * v @ (qp.P @ v) + qp.c @ v + qp.const
    info["objective"] = float(obj)
    solution = _solution(problem, qp, v, status)
    active = _active_intervals(qp, active_mask, problem.reference.t)
    if qp.cones:
        active += _active_cones(qp, v, problem.reference.t)
    return HardResult(solution, status, verdict, active, info)


def _active_from_ipm(qp: QP, v: np.ndarray, y: np.ndarray) -> np.ndarray:
    if not qp.Ain.shape[0]:
        return np.zeros(0, bool)
    # the interior point method ends with the slack of an active inequality at its tolerance
    # (~1e-10 relative) and of an inactive one at a macroscopic value
    slack = qp.bin_margin - qp.Ain @ v
    scale = np.maximum(np.abs(qp.bin), 1e-12)
    return slack <= 1e-6 * scale


def _polish(qp: QP, v: np.ndarray, y: np.ndarray, max_rounds: int = 20):
    """Primal-dual active-set refinement from the interior-point guess: solve the KKT system
    with the active inequalities as equalities (at the full limit, no margin)."""
    import scipy.sparse.linalg as spla  # noqa: PLC0415 (loaded only for hard limits)

    nin = qp.Ain.shape[0]
    if nin == 0:
        act = np.zeros(0, bool)
    else:
        act = _active_from_ipm(qp, v, y)
    b_full = qp.bin  # the exact limits
    nv = qp.P.shape[0]
    Pn = qp.P / max(abs(qp.P).max(), 1e-300)
    sc = 1.0 / max(abs(qp.P).max(), 1e-300)
    for _ in range(max_rounds):
        Aact = qp.Ain[act]
        A = sp.vstack([qp.Aeq, Aact]).tocsc()
        rhs_b = np.concatenate([qp.beq, b_full[act]])
        K = sp.bmat([[Pn, A.T], [A, None]], format="csc")
        rhs = np.concatenate([-qp.c * sc, rhs_b])
        try:
            lu = spla.splu(K, permc_spec="COLAMD", diag_pivot_thresh=0.1)
        except RuntimeError:
            return None, act, "singular KKT system for the active set"
        s = lu.solve(rhs)
        s += lu.solve(rhs - K @ s)
        if not np.all(np.isfinite(s)):
            return None, act, "non-finite KKT solution"
        vv = s[:nv]
        # P v + c + A' s = 0: the multipliers of the active inequalities are >= 0 at the optimum
        lam_act = s[nv + qp.Aeq.shape[0]:]
        viol = qp.Ain @ vv - b_full if nin else np.zeros(0)
        tol = 1e-9 * np.maximum(np.abs(b_full), 1e-12)
        add = (~act) & (viol > tol)
        lam_full = np.zeros(nin)
        lam_full[act] = lam_act
        lam_scale = max(float(np.abs(lam_act).max()) if lam_act.size else 0.0, 1e-300)
        drop = act & (lam_full < -1e-9 * lam_scale)
        if not add.any() and not drop.any():
            return vv, act, ""
        act = (act | add) & ~drop
    return None, act, "active set did not settle"


def _solution(problem: TrackingProblem, qp: QP, v: np.ndarray, status: str) -> Solution:
    n, p, q = qp.n, qp.p, qp.q
    model, ref = problem.model, problem.reference
    x = v[:n * p].reshape(n, p)
    u = v[n * p:].reshape(n, q)
    du = [np.asarray(Dk @ u) for Dk in qp.chain]
    dx = centred_d1(n, ref.dt, problem.support) @ x  # the QP's dynamics rows
    fx = x @ model.A.T + u @ model.B.T
    scale = max(float(np.abs(dx).max()), float(np.abs(fx).max()), 1e-300)
    res = {"dynamics_rel": float(np.abs((dx - fx)[1:n - 1]).max() / scale)}
    rc = rest_conditions(problem)
    bc = [x[0] - rc.x0, x[-1] - rc.xf, u[0] - rc.u0, u[-1] - rc.uf]
    bc += [du[k][i] for k in rc.orders for i in (0, -1)]
    res["boundary_max"] = float(max(np.abs(b).max() for b in bc))
    lam = np.full((n, p), np.nan)  # the QP has no co-state; see the dynamics multipliers
    return Solution(ref.t, x.copy(), lam, u.copy(), du, res, f"hard-qp ({status})")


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
    for i in np.nonzero(mask)[0]:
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
