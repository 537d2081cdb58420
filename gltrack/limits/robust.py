"""Robust programs (``robust:``): one input for a family of models, as one sparse convex QP.

The scenario models ``(A_s, B_s, C_s)``, ``s = 1..N`` (a grid over the ``robust.params``
ranges) share one input spline ``u`` (the hard-limit QP's discretisation,
:mod:`gltrack.limits.hard`: ``u^(m+1)`` constant per interval, exact transitions and exact
cost integrals); each has its own states ``x_s`` with the exact transition of its own model
and starts at rest.  The input is at rest at both ends (position and derivatives, as in the
nominal program).  The problem::

    min  J_pen(u) + mean_s J_s(u, x_s)          (objective: mean)
    min  J_pen(u) + t,  J_s(u, x_s) <= t         (objective: worst; a rotated cone per scenario)
    s.t. |C_s e^{A_s tau} (x_s(T) - xf_s)| <= residual  for all tau >= 0   (residual; see below)
         |u_j(t) - u_j(rest)| <= hold during the dwells                    (hold)
         the limits of ``limits:`` (velocity/acceleration/jerk/position), always as hard limits

``J_s = 1/2 int |C_s x_s - xi|^2`` (the tracking cost) and ``J_pen = sum_j mu_j^2/2 int
|u^(j)|^2`` (the same input derivative penalties).

End states.  Without ``residual`` every scenario also ends at its rest state (the nominal
program's conditions; with one scenario at the nominal values the program *is* the
hard-limit program without limits).  With ``residual`` the end states are free and their
residual motion is bounded instead (forcing every scenario to rest exactly is badly
conditioned).

Residual bound.  After the end the input stays at ``uf`` and the deviation from the rest
state ``e(tau) = x(T + tau) - xf`` obeys ``e' = A e``.  In the real modal basis of ``A``
(``x = T eta``, one 1x1 block per real eigenvalue, one 2x2 block ``[[s, w], [-w, s]]`` per
complex pair) each block ``eta_b`` rotates and decays, ``|eta_b(tau)| <= |eta_b(0)|`` when
``s <= 0``; so with ``sigma_b = ||C T_b||_2``::

    |C e(tau)| <= sum_G sqrt(sum_{b in G} sigma_b^2 |eta_b(0)|^2)

where the groups ``G`` collect blocks whose output images ``C T_b`` are mutually orthogonal
(then their contributions add in squares).  The right-hand side is a sum of Euclidean norms
of linear maps of ``x_s(T)``: second-order cones.  For the crane (x and y pendulums,
orthogonal outputs) it is ``sqrt(a_x^2 + a_y^2)``, ``a = sqrt(e^2 + (e'/omega)^2)`` the sway
amplitude of each axis: the exact bound of the load's distance from the final waypoint.
Models whose free response can grow (an eigenvalue with a positive real part, or a
defective one) are refused.

Over the whole range.  The bound is promised for every model of the parameter ranges, a
semi-infinite constraint; it is imposed at the scenarios and the midpoints between them,
then (an exchange method) verified on a dense grid over the ranges and, between its points,
at the vertex of the parabola through each high peak; the bumps above the limit become
constraint models (only their end states ``x(T) = G u + g``, a linear map of the shared
input: no states) and the program is solved again, at most
:data:`~gltrack.constants.ROBUST_EXCHANGE_ROUNDS` times, else refused.

Solved with Clarabel on scaled data (the sizes of the nominal problem's unconstrained
optimum); the interior point solution is kept (limits reduced by the relative
:data:`~gltrack.limits.hard.MARGIN`).  The KKT system is block banded (per knot: the shared
input and every scenario's states), so one solve is linear in ``n`` (and in ``N``).
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field

import clarabel
import numpy as np
import scipy.linalg as la
import scipy.sparse as sp
from scipy.sparse.csgraph import connected_components

from ..constants import (
    ROBUST_ACCURACY,
    ROBUST_EXCHANGE_ROUNDS,
    ROBUST_EXCHANGE_TOL,
    ROBUST_MOTION_TOL,
    ROBUST_REFINE_MAX,
    ROBUST_REFINE_NEAR,
    ROBUST_WORST_TOL,
)
from ..errors import IllPosedError, LimitUnattainable, SolveError
from ..gls.discretise import rest_conditions
from ..gls.problem import Solution, TrackingProblem
from .checks import LimitSet
from .hard import MARGIN, QP, build_qp, interval_cost_gram, natural_sizes, spline_solution, spline_transition

__all__ = ["RobustResult", "solve_robust", "residual_groups", "residual_bound", "free_residual",
           "simulate_spline", "end_deviations"]


@dataclass
class RobustResult:
    solution: Solution  # the shared input, with the nominal model's states
    status: str
    objective: float
    scenarios: list[dict]  # per scenario: values, tracking figures, residual
    nominal: dict
    info: dict = field(default_factory=dict)
    vector: np.ndarray | None = None  # the unknowns (input, then each scenario's states)

    def report(self) -> dict:
        return {"status": self.status, "objective_value": self.objective, "nominal": self.nominal,
                "scenarios": self.scenarios, **self.info}


# --------------------------------------------------------------------------- residual bound


def residual_groups(model) -> list[np.ndarray]:
    """Matrices ``M_G`` (``(k_G, p)``) with ``max_tau |C e^{A tau} e| <= sum_G |M_G e|``
    (the modal bound of the module docstring).  Raises :class:`IllPosedError` where the free
    response is not bounded."""
    A, C = np.asarray(model.A, float), np.asarray(model.C, float)
    p = A.shape[0]
    scale = max(float(np.abs(A).max()), 1e-300)
    ncomp, labels = connected_components(sp.csr_matrix((np.abs(A) + np.abs(A.T)) > 0), directed=False)
    blocks: list[tuple[np.ndarray, np.ndarray]] = []  # (rows of T^-1 embedded in p columns, C T_b)
    for c in range(ncomp):
        idx = np.nonzero(labels == c)[0]
        Ac = A[np.ix_(idx, idx)]
        lam, V = np.linalg.eig(Ac)
        if np.any(lam.real > 1e-9 * scale):
            raise IllPosedError("robust residual: the free response of a scenario model grows (an eigenvalue "
                                f"with real part {lam.real.max():.3g} > 0): no residual bound exists")
        cols, sizes = [], []
        for i, li in enumerate(lam):
            if li.imag > 1e-12 * scale:
                cols += [V[:, i].real, V[:, i].imag]; sizes.append(2)
            elif abs(li.imag) <= 1e-12 * scale:
                cols.append(V[:, i].real); sizes.append(1)
        T = np.column_stack(cols) if cols else np.zeros((len(idx), 0))
        if T.shape[1] != len(idx) or np.linalg.cond(T) > 1e10:
            raise IllPosedError("robust residual: a scenario model has a defective eigenvalue (a free "
                                "response that drifts, e.g. a double integrator): no residual bound exists")
        Tinv = np.linalg.inv(T)
        at = 0
        for d in sizes:
            R = np.zeros((d, p))
            R[:, idx] = Tinv[at:at + d]
            CT = C[:, idx] @ T[:, at:at + d]
            at += d
            sig = float(np.linalg.norm(CT, 2))
            if sig > 0:
                blocks.append((sig * R, CT))
    # greedy groups of blocks with mutually orthogonal output images
    groups: list[list[int]] = []
    for b, (_, CT) in enumerate(blocks):
        for g in groups:
            if all(np.linalg.norm(blocks[o][1].T @ CT) <= 1e-9 * np.linalg.norm(blocks[o][1]) * np.linalg.norm(CT)
                   for o in g):
                g.append(b)
                break
        else:
            groups.append([b])
    return [np.vstack([blocks[b][0] for b in g]) for g in groups]


def residual_bound(groups: list[np.ndarray], e: np.ndarray) -> float:
    """The bound ``sum_G |M_G e|`` on the residual motion of the deviation ``e``."""
    return float(sum(np.linalg.norm(M @ e) for M in groups))


def free_residual(model, e: np.ndarray, points: int = 4000) -> float:
    """``max_tau |C e^{A tau} e|``, sampled over twice the longest modal period (or five
    time constants): the residual motion itself (the bound's check).  Evaluated in the
    eigenbasis where it is well conditioned, else by stepping ``e^{A h}``."""
    A, C = np.asarray(model.A, float), np.asarray(model.C, float)
    lam, V = np.linalg.eig(A)
    spans = [2 * 2 * np.pi / abs(li.imag) for li in lam if abs(li.imag) > 1e-12]
    spans += [5.0 / abs(li.real) for li in lam if abs(li.imag) <= 1e-12 and abs(li.real) > 1e-12]
    horizon = max(spans) if spans else 1.0
    tau = np.linspace(0.0, horizon, points + 1)
    if np.linalg.cond(V) < 1e8:
        coef = np.linalg.solve(V, np.asarray(e, complex))
        Y = (C @ V) @ (np.exp(np.outer(lam, tau)) * coef[:, None])
        return float(np.linalg.norm(Y.real, axis=0).max())
    step = la.expm(A * (horizon / points))
    x, best = np.array(e, float), 0.0
    for _ in range(points + 1):
        best = max(best, float(np.linalg.norm(C @ x)))
        x = step @ x
    return best


def end_deviations(problem: TrackingProblem, models: list, inputs_z: np.ndarray, w: np.ndarray,
                   cache: dict | None = None) -> np.ndarray:
    """``x_s(T) - xf_s`` ``(len(models), p)``: each model driven from rest by the input
    spline (knot values ``inputs_z`` ``(n, (m+1) q)``, interval values ``w``), the exact
    transition (all models at once; ``cache`` keeps each model's transition)."""
    if not models:
        return np.zeros((0, problem.model.p))
    p = problem.model.p
    Pxx, Pxu, Gx, x0, xf = [], [], [], [], []
    cache = {} if cache is None else cache
    for md in models:
        key = ("transition", id(md))
        if key not in cache:
            pr = TrackingProblem(md, problem.reference, problem.mus, problem.support)
            Phi, Gam = spline_transition(pr)
            rc = rest_conditions(pr)
            cache[key] = (md, Phi[:p, :p], Phi[:p, p:], Gam[:p], rc.x0, rc.xf)
        _, a, b, g, r0, rf = cache[key]
        Pxx.append(a); Pxu.append(b); Gx.append(g); x0.append(r0); xf.append(rf)
    Pxx, Pxu, Gx = np.array(Pxx), np.array(Pxu), np.array(Gx)
    forced = np.einsum("mij,kj->mki", Pxu, inputs_z[:-1]) + np.einsum("mij,kj->mki", Gx, w)
    x = np.array(x0, float)
    for k in range(inputs_z.shape[0] - 1):
        x = np.einsum("mij,mj->mi", Pxx, x) + forced[:, k]
    return x - np.array(xf, float)


def simulate_spline(qp: QP, x0: np.ndarray, inputs_z: np.ndarray, w: np.ndarray) -> np.ndarray:
    """States ``(n, p)`` of ``qp``'s model for the input spline (knot values ``inputs_z``
    ``(n, (m+1) q)`` and interval values ``w``): the exact transition."""
    p = qp.grid.p
    n = qp.grid.n
    Phi, Gam = qp.Phi, qp.Gamma
    Pxx, Pxu, Gx = Phi[:p, :p], Phi[:p, p:], Gam[:p]
    forced = inputs_z[:-1] @ Pxu.T + w @ Gx.T
    x = np.empty((n, p))
    x[0] = x0
    for k in range(n - 1):
        x[k + 1] = Pxx @ x[k] + forced[k]
    return x


# --------------------------------------------------------------------------- the QP


def _remap(M: sp.spmatrix, rows: np.ndarray | None, cols: np.ndarray, shape: tuple[int, int]) -> sp.csr_matrix:
    M = M.tocoo()
    r = M.row if rows is None else rows[M.row]
    return sp.csr_matrix((M.data, (r, cols[M.col])), shape=shape)


def _interval_sum(G: np.ndarray, n: int, nz: int) -> sp.csc_matrix:
    """``sum_k [z_k; w_k]' G [z_k; w_k]`` as a matrix in the :class:`SplineGrid` layout."""
    mask = sp.diags(np.r_[np.ones(n - 1), 0.0])
    Pzz = sp.kron(mask, sp.csr_matrix(G[:nz, :nz]))
    Pzw = sp.kron(sp.eye(n, n - 1), sp.csr_matrix(G[:nz, nz:]))
    Pww = sp.kron(sp.identity(n - 1), sp.csr_matrix(G[nz:, nz:]))
    return sp.bmat([[Pzz, Pzw], [Pzw.T, Pww]], format="csc")


def _tracking_square(G: np.ndarray, c: np.ndarray, n: int, nz: int, size: int) -> tuple[sp.csr_matrix, np.ndarray, float]:
    """``F, d, delta`` with ``1/2 v'Pv + c.v = 1/2 |F v - d|^2 - delta`` for ``P =
    _interval_sum(G)`` (``G`` positive semidefinite, the tracking Gram): the cost as a sum
    of squares, interval by interval (the linear term of each interval lies in the range of
    its Gram: it is the reference against the same observable response)."""
    lam, U = np.linalg.eigh(0.5 * (G + G.T))
    keep = lam > 1e-13 * max(float(lam.max()), 1e-300)
    Fk = (np.sqrt(lam[keep])[:, None] * U[:, keep].T)  # (rank, ne)
    Pinv = (U[:, keep] / np.sqrt(lam[keep])).T  # pinv(Fk')
    rank, ne = Fk.shape
    q = ne - nz
    cz = np.arange(nz)
    cw = np.arange(q)
    cidx = np.concatenate([np.column_stack([k * nz + cz[None, :].repeat(1, 0), n * nz + k * q + cw[None, :]])
                           for k in range(n - 1)])  # (n - 1, ne)
    rows = (np.arange(n - 1)[:, None] * rank + np.arange(rank)[None, :])  # (n - 1, rank)
    R = np.repeat(rows[:, :, None], ne, axis=2).ravel()
    Cc = np.repeat(cidx[:, None, :], rank, axis=1).ravel()
    vals = np.broadcast_to(Fk, (n - 1, rank, ne)).ravel()
    F = sp.csr_matrix((vals, (R, Cc)), shape=((n - 1) * rank, size))
    ck = c[cidx]  # (n - 1, ne): each interval's linear term
    D = -(ck @ Pinv.T)  # (n - 1, rank)
    miss = ck + D @ Fk
    if np.abs(miss).max() > 1e-8 * max(float(np.abs(ck).max()), 1e-300):
        raise SolveError("robust (worst): the tracking cost is not a sum of squares to rounding "
                         f"(relative {np.abs(miss).max() / max(float(np.abs(ck).max()), 1e-300):.2g})")
    return F, D.ravel(), 0.5 * float(np.sum(D * D))


def solve_robust(problem: TrackingProblem, models: list, lset: LimitSet, *, objective: str = "mean",
                 residual: float | None = None, hold: float | None = None,
                 values: list[dict] | None = None, check_models: list | None = None,
                 check_values: list[dict] | None = None, dense_models: list | None = None,
                 dense_values: list[dict] | None = None, dense_shape: tuple[int, ...] | None = None,
                 model_at: Callable[[dict], object] | None = None, max_rounds: int = ROBUST_EXCHANGE_ROUNDS,
                 max_iter: int = 400) -> RobustResult:
    """The robust program of the module docstring for the scenario ``models`` (each a
    :class:`~gltrack.core.model.LinearModel` with the inputs and outputs of
    ``problem.model``, the nominal one); ``lset``'s limits are enforced.  ``check_models``:
    further models where only the residual bound is imposed (no tracking cost: the points
    between the scenarios).

    ``dense_models`` (with ``residual``; a grid of ``dense_shape``, C order, over the
    parameter ranges): the residual bound is a constraint for every model of the range, a
    semi-infinite one.  It is verified on the dense grid after each solve; the local maxima
    of the bound above ``residual`` become constraint models and the program is solved again
    (an exchange method), at most ``max_rounds`` times; a bound still broken then is refused
    (:class:`LimitUnattainable`): the program would not keep its promise.  With ``model_at``
    (parameter values -> model) the peaks of the bound are also refined between the grid
    points (the vertex of the parabola through a peak and its neighbours)."""
    check_models = list(check_models or [])
    check_values = list(check_values) if check_values else [{} for _ in check_models]
    dense_models = list(dense_models or []) if residual is not None else []
    cache: dict = {}
    kw = dict(objective=objective, residual=residual, hold=hold, max_iter=max_iter, cache=cache)
    models = list(models)
    active = _corners(values, len(models))
    worst_rounds = [0]

    def solve(cm: list, cv: list) -> RobustResult:
        if objective != "worst" or len(models) == 1:
            return _solve_once(problem, models, lset, values=values, check_models=cm, check_values=cv, **kw)
        # objective: worst, an exchange on the scenarios too: the epigraph J_s <= t only for an
        # active set (the others carry no states, only their end conditions); a scenario
        # whose cost is above t joins it, until none is (then t is the worst over all)
        while True:
            act = sorted(active)
            res = _solve_once(problem, [models[i] for i in act], lset,
                              values=[values[i] for i in act] if values else None, check_models=cm,
                              check_values=cv, passive=[md for i, md in enumerate(models) if i not in active],
                              **kw)
            scen = _scenario_figures(problem, models, values, res.vector, cache)
            costs = np.array([sc["tracking_cost"] for sc in scen])
            top = max(costs[i] for i in act)
            over = [i for i in range(len(models)) if i not in active and costs[i] > top * (1 + ROBUST_WORST_TOL)]
            if not over:
                break
            active.update(over)
            worst_rounds[0] += 1
        res.scenarios = scen
        res.info.update(mean_tracking_cost=float(costs.mean()), worst_tracking_cost=float(costs.max()),
                        scenario_count=len(models), active_scenarios=len(active), worst_rounds=worst_rounds[0],
                        worst_residual=max([res.info["worst_residual"]] + [sc["residual"] for sc in scen]))
        return res

    res = solve(check_models, check_values)
    if not dense_models:
        return res
    dense_values = list(dense_values) if dense_values else [{} for _ in dense_models]
    shape = tuple(dense_shape) if dense_shape else (len(dense_models),)
    groups = [residual_groups(md) for md in dense_models]
    coords = _axis_coords(dense_values, shape)
    # the end states are known to the solver's precision of the motion, not of the residual:
    # an absolute floor of ROBUST_MOTION_TOL of the path's extent
    floor = ROBUST_MOTION_TOL * max(float(np.ptp(problem.reference.xi, axis=0).max()), 1e-300)
    n, q, nuz = problem.reference.n, problem.model.q, (problem.m + 1) * problem.model.q
    added: list[dict] = []
    rounds = 0
    while True:
        V = res.vector
        u = (V[:n * nuz].reshape(n, nuz), V[n * nuz:n * nuz + (n - 1) * q].reshape(n - 1, q))
        ends = end_deviations(problem, dense_models, *u, cache=cache)
        bounds = np.array([residual_bound(g, e) for g, e in zip(groups, ends)])
        # between the grid points: the vertex of the parabola through each high peak and its
        # neighbours (per axis), evaluated on its own model
        vert_of: dict[int, int] = {}
        pts_values, pts_models, pts_groups = list(dense_values), list(dense_models), list(groups)
        if model_at is not None:
            high = [i for i in _local_maxima(bounds, np.ones(len(bounds), bool), shape)
                    if bounds[i] >= residual * (1 - ROBUST_REFINE_NEAR)]
            for i in sorted(high, key=lambda i: -bounds[i])[:ROBUST_REFINE_MAX]:
                vv = _vertex(bounds, shape, coords, i, dense_values[i])
                if vv is not None:
                    md = model_at(vv)
                    vert_of[i] = len(pts_values)
                    pts_values.append(vv); pts_models.append(md); pts_groups.append(residual_groups(md))
        vends = end_deviations(problem, pts_models[len(dense_models):], *u)
        ends = np.vstack([ends, vends])
        bounds = np.r_[bounds, [residual_bound(g, e) for g, e in zip(pts_groups[len(dense_models):], vends)]]
        over = bounds > residual * (1 + ROBUST_EXCHANGE_TOL) + floor
        fresh = over & ~_already(pts_values, list(values or []) + check_values)
        if not fresh.any():
            # a point that is already a constraint: a solver accuracy matter, not a gap
            # between the constraint points
            if over.any() and bounds.max() > residual * (1 + ROBUST_ACCURACY) + floor:
                j = int(np.argmax(bounds))
                raise SolveError(f"robust residual: the solver met the residual bound at {_where(pts_values[j])} "
                                 f"only to {bounds[j] / residual - 1:.2g} relative (a constraint point; status "
                                 f"{res.status})")
            break
        worst = int(np.argmax(bounds))
        if rounds >= max_rounds:
            raise LimitUnattainable(
                f"robust residual: the bound {residual:g} cannot be kept over the whole parameter range: after "
                f"{rounds} exchange rounds ({len(check_models)} constraint points between the scenarios) the "
                f"residual bound at {_where(pts_values[worst])} is {bounds[worst]:.4g} (residual "
                f"{free_residual(pts_models[worst], ends[worst]):.4g}), {int(over.sum())} of {len(bounds)} "
                "points checked break it; raise robust.residual, add scenarios or narrow robust.params")
        nd = len(dense_models)
        picks = _local_maxima(np.where(fresh[:nd], bounds[:nd], -np.inf), fresh[:nd], shape)
        # each bump of the bound above the limit: its peak, and where refined the vertex and the
        # grid neighbours that are over as well (the peak moves once it is held down)
        new = []
        for i in set(picks) | {i for i, j in vert_of.items() if fresh[j]}:
            j = vert_of.get(i)
            if j is not None and fresh[j]:
                new.append(j)
                new += [k for k in [i, *_neighbours(i, shape)] if fresh[k]]
            elif fresh[i]:
                new.append(i)
        new = list(dict.fromkeys(new))
        for i in new:
            check_models.append(pts_models[i]); check_values.append(dict(pts_values[i]))
            added.append(dict(pts_values[i]))
        rounds += 1
        res = solve(check_models, check_values)
    actual = np.array([free_residual(md, e) for md, e in zip(pts_models, ends)])
    i, j = int(np.argmax(actual)), int(np.argmax(bounds))
    res.info["worst_residual_range"] = {
        "residual": float(actual[i]), "params": dict(pts_values[i]),
        "bound": float(bounds[j]), "bound_params": dict(pts_values[j]),
        "points": len(pts_models), "grid": list(shape), "refined": len(pts_models) - len(dense_models),
        "exchange_rounds": rounds, "added": added}
    res.info["worst_residual"] = max(res.info["worst_residual"], float(actual[i]))
    return res


def _neighbours(i: int, shape: tuple[int, ...]) -> list[int]:
    """Flat indices of the axis neighbours of grid point ``i``."""
    idx = np.unravel_index(i, shape)
    out = []
    for d in range(len(shape)):
        for step in (-1, 1):
            k = idx[d] + step
            if 0 <= k < shape[d]:
                nb = list(idx)
                nb[d] = k
                out.append(int(np.ravel_multi_index(nb, shape)))
    return out


def _axis_coords(values: list[dict], shape: tuple[int, ...]) -> list[np.ndarray]:
    """The grid's coordinates along each axis (``values`` in C order over ``shape``)."""
    if not values or not values[0]:
        return [np.zeros(k) for k in shape]
    keys = list(values[0])
    P = np.array([[v[k] for k in keys] for v in values]).reshape(*shape, len(keys))
    out = []
    for d in range(len(shape)):
        sl = [0] * len(shape)
        sl[d] = slice(None)
        out.append(P[tuple(sl)][:, d])
    return out


def _vertex(bounds: np.ndarray, shape: tuple[int, ...], coords: list[np.ndarray], i: int,
            at: dict) -> dict | None:
    """The vertex of the parabola through grid point ``i`` (a local maximum) and its two
    neighbours, per axis (interior points only); None where it is the grid point."""
    b = bounds.reshape(shape)
    idx = np.unravel_index(i, shape)
    keys = list(at)
    out = dict(at)
    moved = False
    for d, key in enumerate(keys):
        k = idx[d]
        if not 0 < k < shape[d] - 1:
            continue
        lo, hi = list(idx), list(idx)
        lo[d], hi[d] = k - 1, k + 1
        bm, b0, bp = b[tuple(lo)], b[idx], b[tuple(hi)]
        curv = bm - 2 * b0 + bp
        if curv >= 0:
            continue
        h = 0.5 * (coords[d][k + 1] - coords[d][k - 1])
        off = float(np.clip(0.5 * h * (bm - bp) / curv, -0.5 * h, 0.5 * h))
        if off != 0.0:
            out[key] = float(coords[d][k] + off)
            moved = True
    return out if moved else None


def _already(points: list[dict], constrained: list[dict]) -> np.ndarray:
    """Which of ``points`` are among ``constrained`` (to rounding)."""
    if not constrained or not points:
        return np.zeros(len(points), bool)
    keys = list(points[0])
    P = np.array([[pt[k] for k in keys] for pt in points])
    Q = np.array([[pt.get(k, np.nan) for k in keys] for pt in constrained])
    close = np.isclose(P[:, None, :], Q[None, :, :], rtol=1e-12, atol=0.0).all(axis=2)
    return close.any(axis=1)


def _where(values: dict) -> str:
    return ", ".join(f"{k} = {v:.6g}" for k, v in values.items()) or "the nominal model"


def _local_maxima(bounds: np.ndarray, over: np.ndarray, shape: tuple[int, ...]) -> list[int]:
    """Flat indices of the grid points above the bound (``over``) that are not below any of
    their axis neighbours: one new constraint per bump of the bound."""
    b = bounds.reshape(shape)
    peak = over.reshape(shape).copy()
    for d in range(b.ndim):
        lo = [slice(None)] * b.ndim; hi = [slice(None)] * b.ndim
        lo[d], hi[d] = slice(0, -1), slice(1, None)
        peak[tuple(lo)] &= b[tuple(lo)] >= b[tuple(hi)]
        peak[tuple(hi)] &= b[tuple(hi)] >= b[tuple(lo)]
    return [int(i) for i in np.flatnonzero(peak.ravel())]


def _figures(problem: TrackingProblem, model, x: np.ndarray, groups_m) -> dict:
    """Tracking rms/max of the states ``x`` of ``model``, its residual and its bound."""
    ref = problem.reference
    err = np.linalg.norm(x @ model.C.T - ref.xi, axis=1)
    e = x[-1] - rest_conditions(TrackingProblem(model, ref, problem.mus, problem.support)).xf
    out = {"rms_error": float(np.sqrt(np.mean(err**2))), "max_error": float(err.max()),
           "residual": free_residual(model, e)}
    try:
        gm = groups_m if groups_m else residual_groups(model)
        out["residual_bound"] = residual_bound(gm, e)
    except IllPosedError:
        out["residual_bound"] = None
    return out


def _scenario_figures(problem: TrackingProblem, models: list, values: list[dict] | None, V: np.ndarray,
                      cache: dict) -> list[dict]:
    """Per scenario, from the shared input alone (its states by the exact transition, as the
    program's equalities have them): the figures and the tracking cost."""
    ref, m = problem.reference, problem.m
    n, q = ref.n, problem.model.q
    nuz = (m + 1) * q
    Uz, W = V[:n * nuz].reshape(n, nuz), V[n * nuz:n * nuz + (n - 1) * q].reshape(n - 1, q)
    empty = LimitSet(problem.model.inputs)
    out = []
    for s, md in enumerate(models):
        pr = TrackingProblem(md, ref, problem.mus, problem.support)
        if id(md) not in cache:
            cache[id(md)] = (md, build_qp(pr, empty))
        qp = cache[id(md)][1]
        x = simulate_spline(qp, rest_conditions(pr).x0, Uz, W)
        v = np.concatenate([np.hstack([x, Uz]).ravel(), W.ravel()])
        Ptr = _interval_sum(interval_cost_gram(TrackingProblem(md, ref, (0.0,) * m, problem.support)), n, qp.grid.nz)
        cost = float(0.5 * v @ (Ptr @ v) + qp.c @ v + qp.const)
        out.append({"params": dict(values[s]) if values else {}, **_figures(problem, md, x, None),
                    "tracking_cost": cost})
    return out


def _corners(values: list[dict] | None, count: int) -> set[int]:
    """The scenarios at a corner of the parameter grid (every parameter at an end of its
    range): where the worst tracking cost usually is, the first active set of ``worst``."""
    if not values or not values[0]:
        return set(range(count))
    P = np.array([[v[k] for k in values[0]] for v in values])
    at_end = np.isclose(P, P.min(axis=0)) | np.isclose(P, P.max(axis=0))
    return {int(i) for i in np.nonzero(at_end.all(axis=1))[0]} or set(range(count))


def _end_map(problem: TrackingProblem, x0: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """``G, g`` with ``x(T) = G u + g`` for the model of ``problem`` started at ``x0``: ``u``
    the input spline's unknowns (knot values, then interval values, as in the robust
    vector); ``x(T) = Pxx^(n-1) x0 + sum_k Pxx^(n-2-k) (Pxu z_k + Gx w_k)``."""
    n, p = problem.reference.n, problem.model.p
    Phi, Gam = spline_transition(problem)
    Pxx, Pxu, Gx = Phi[:p, :p], Phi[:p, p:], Gam[:p]
    nuz, q = Pxu.shape[1], Gx.shape[1]
    Gz = np.zeros((n, p, nuz))
    Gw = np.zeros((n - 1, p, q))
    Pk = np.eye(p)
    for k in range(n - 2, -1, -1):  # Pk = Pxx^(n-2-k)
        Gz[k] = Pk @ Pxu
        Gw[k] = Pk @ Gx
        Pk = Pk @ Pxx
    G = np.hstack([Gz.transpose(1, 0, 2).reshape(p, n * nuz), Gw.transpose(1, 0, 2).reshape(p, (n - 1) * q)])
    return G, Pk @ x0


def _solve_once(problem: TrackingProblem, models: list, lset: LimitSet, *, objective: str = "mean",
                residual: float | None = None, hold: float | None = None,
                values: list[dict] | None = None, check_models: list | None = None,
                check_values: list[dict] | None = None, max_iter: int = 400,
                cache: dict | None = None, passive: list | None = None) -> RobustResult:
    """One solve of the program with the residual imposed at the scenarios and at
    ``check_models``; ``cache`` keeps each model's QP pieces between exchange rounds.
    ``passive``: scenarios whose cost is left out (``objective: worst``, below the worst): no
    states, only their end conditions (the residual bound, or rest without one)."""
    if objective not in ("mean", "worst"):
        raise IllPosedError(f"robust objective must be 'mean' or 'worst', got {objective!r}")
    ref = problem.reference
    n, dt, m = ref.n, ref.dt, problem.m
    nominal = problem.model
    p, q = nominal.p, nominal.q
    n_obj = len(models)
    if n_obj == 0:
        raise IllPosedError("robust: no scenario")
    check_models = list(check_models or []) if residual is not None else []
    passive = list(passive or [])
    n_pass = len(passive) if residual is not None else 0
    if residual is not None:  # the passive scenarios' residual: like the check models'
        check_models = passive + check_models
        check_values = [{} for _ in passive] + list(check_values or [{} for _ in check_models[len(passive):]])
    models = list(models)
    N = n_obj  # the scenarios carry states; the check models only their end states (a linear map of u)
    cache = {} if cache is None else cache
    probs = [TrackingProblem(md, ref, problem.mus, problem.support) for md in models]
    empty = LimitSet(lset.axes)
    if "nominal" not in cache:
        cache["nominal"] = build_qp(problem, lset)
    qp_nom = cache["nominal"]
    qps = []
    for md, pr in zip(models, probs):
        if id(md) not in cache:
            cache[id(md)] = (md, build_qp(pr, empty))
        qps.append(cache[id(md)][1])
    grid = qp_nom.grid
    nz, gsize = grid.nz, grid.size
    nuz = (m + 1) * q
    NU = n * nuz + (n - 1) * q
    NX = NU + N * n * p
    # ---- where each scenario's unknowns live in the shared vector
    maps = []
    kk = np.arange(n)
    for s in range(N):
        idx = np.empty(gsize, np.int64)
        zi = np.arange(n * nz).reshape(n, nz)
        idx[zi[:, :p].ravel()] = (NU + s * n * p + kk[:, None] * p + np.arange(p)).ravel()
        idx[zi[:, p:].ravel()] = (kk[:, None] * nuz + np.arange(nuz)).ravel()
        idx[n * nz:] = n * nuz + np.arange((n - 1) * q)
        maps.append(idx)
    is_input = np.ones(gsize, bool)
    is_input[np.arange(n * nz).reshape(n, nz)[:, :p].ravel()] = False
    # ---- residual groups (needed before the variable count)
    groups = [residual_groups(md) for md in models] if residual is not None else [[] for _ in models]
    cgroups = [residual_groups(md) for md in check_models]
    naux = sum(len(g) for g in groups + cgroups if len(g) > 1)
    nt = 1 if objective == "worst" else 0
    NV = NX + naux + nt
    # ---- equalities: each scenario's dynamics and start; the input's rest conditions once;
    # the end states without a residual bound
    eq_blocks, eq_rhs = [], []
    rc0 = rest_conditions(problem)
    for s, qp in enumerate(qps):
        A = qp.Aeq.tocsr()
        keep = np.ones(A.shape[0], bool)
        for i in range(qp.dyn_rows, A.shape[0]):
            col = int(A.indices[A.indptr[i]:A.indptr[i + 1]][0])
            k, comp = divmod(col, nz) if col < n * nz else (None, None)
            if k is not None and comp < p:
                keep[i] = k == 0 or residual is None
            else:
                keep[i] = s == 0
                if s > 0 and abs(qp.beq[i] - qps[0].beq[i]) > 1e-9 * max(1.0, abs(qps[0].beq[i])):
                    raise IllPosedError("robust: the scenario models need different rest inputs at the ends of "
                                        "the path (their static gains differ); one shared input cannot rest "
                                        "at both")
        sel = np.nonzero(keep)[0]
        eq_blocks.append(_remap(A[sel], None, maps[s], (len(sel), NV)))
        eq_rhs.append(qp.beq[sel])
    def end_of(md):  # x(T) = G u + g (u: the shared input, the first NU unknowns), and xf
        key = ("end", id(md))
        if key not in cache:
            pr = TrackingProblem(md, ref, problem.mus, problem.support)
            rc = rest_conditions(pr)
            if (np.abs(rc.u0 - rc0.u0).max(initial=0) > 1e-9 * max(1.0, float(np.abs(rc0.u0).max(initial=0)))
                    or np.abs(rc.uf - rc0.uf).max(initial=0) > 1e-9 * max(1.0, float(np.abs(rc0.uf).max(initial=0)))):
                raise IllPosedError("robust: the models of the range need different rest inputs at the ends of "
                                    "the path (their static gains differ); one shared input cannot rest at both")
            cache[key] = (md, *_end_map(pr, rc.x0), rc.xf)
        return cache[key][1:]

    if residual is None:  # the passive scenarios end at rest
        for md in passive:
            G, g, xf = end_of(md)
            eq_blocks.append(sp.hstack([sp.csr_matrix(G), sp.csr_matrix((G.shape[0], NV - NU))]).tocsr())
            eq_rhs.append(xf - g)
    Aeq = sp.vstack(eq_blocks).tocsr()
    beq = np.concatenate(eq_rhs)
    ends = [end_of(md) for md in check_models]
    # ---- objective
    if objective == "mean":
        P = sp.csr_matrix((NV, NV))
        c = np.zeros(NV)
        const = 0.0
        for s, qp in enumerate(qps):
            Pc = qp.P.tocoo()
            if s >= n_obj:
                break
            P = P + sp.csr_matrix((Pc.data / n_obj, (maps[s][Pc.row], maps[s][Pc.col])), shape=(NV, NV))
            np.add.at(c, maps[s], qp.c / n_obj)
            const += qp.const / n_obj
    else:
        ptrack0 = _interval_sum(interval_cost_gram(TrackingProblem(models[0], ref, (0.0,) * m, problem.support)),
                                n, nz)
        pen = (qps[0].P - ptrack0).tocoo()
        ok = is_input[pen.row] & is_input[pen.col]
        P = sp.csr_matrix((pen.data[ok], (maps[0][pen.row[ok]], maps[0][pen.col[ok]])), shape=(NV, NV))
        c = np.zeros(NV)
        c[NV - 1] = 1.0
        const = 0.0
    # ---- inequalities (linear): limits (from the nominal QP, input rows only) and the hold
    lin_blocks, lin_rhs, lin_scale = [], [], []
    if qp_nom.Ain.shape[0]:
        lin_blocks.append(_remap(qp_nom.Ain, None, maps[0], (qp_nom.Ain.shape[0], NV)))
        lin_rhs.append(qp_nom.bin); lin_scale.append(qp_nom.rowscale)
    # the dwells: the knots at or before the first waypoint's time, at or after the last's
    t0, t1 = float(ref.waypoint_times[0]), float(ref.waypoint_times[-1])
    dwell_knots = [np.nonzero(ref.t <= t0 + 1e-9 * dt)[0], np.nonzero(ref.t >= t1 - 1e-9 * dt)[0]]
    # the hold bounds every interval that meets a dwell (the one straddling its end too) and its knots
    tk = ref.t
    i_first = np.nonzero(tk[:-1] < t0 - 1e-9 * dt)[0]
    i_last = np.nonzero(tk[1:] > t1 + 1e-9 * dt)[0]
    hold_sets = [(np.arange(i_first[-1] + 2) if len(i_first) else np.zeros(0, np.int64), i_first),
                 (np.arange(i_last[0], n) if len(i_last) else np.zeros(0, np.int64), i_last)]
    if hold is not None:
        uspan = max(float(np.abs(rc0.uf - rc0.u0).max()), float(np.abs(ref.xi - ref.xi[0]).max()), 1e-300)
        for (knots, ivals), urest in zip(hold_sets, (rc0.u0, rc0.uf)):
            if len(knots) == 0:
                continue
            for j in range(q):
                idx, _ = grid.order_index(0, j)
                rows = [sp.csr_matrix((np.ones(len(knots)), (np.arange(len(knots)), idx[knots])),
                                      shape=(len(knots), gsize))]
                rows += [Bm[ivals] for Bm in grid.bernstein_rows(0, j, dt)]
                for M in rows:
                    Mm = _remap(M, None, maps[0], (M.shape[0], NV))
                    for sgn in (1.0, -1.0):
                        lin_blocks.append(sgn * Mm)
                        lin_rhs.append(np.full(M.shape[0], hold + sgn * urest[j]))
                        lin_scale.append(np.full(M.shape[0], uspan))
    # ---- cones
    cones: list[tuple[sp.csr_matrix, np.ndarray, float]] = []  # rows (A, b) with b - A v in SOC, its scale
    for Ai, L in qp_nom.cones:
        Am = _remap(Ai, None, maps[0], (Ai.shape[0], NV))
        cones.append((sp.vstack([sp.csr_matrix((1, NV)), -Am]).tocsr(), np.r_[L * (1 - MARGIN), np.zeros(Ai.shape[0])],
                      L))
    aux = NX
    for s in range(N):
        if residual is None:
            break
        xsel = NU + s * n * p + (n - 1) * p + np.arange(p)
        xf = rest_conditions(probs[s]).xf
        gs = groups[s]
        taus = []
        for M in gs:
            k = M.shape[0]
            A = sp.lil_matrix((k + 1, NV))
            bvec = np.zeros(k + 1)
            if len(gs) == 1:
                bvec[0] = residual
            else:
                A[0, aux] = -1.0
                taus.append(aux)
                aux += 1
            A[1:, xsel] = -M
            bvec[1:] = -M @ xf
            cones.append((A.tocsr(), bvec, residual))
        if len(gs) > 1:
            row = sp.csr_matrix((np.ones(len(taus)), (np.zeros(len(taus), int), taus)), shape=(1, NV))
            lin_blocks.append(row); lin_rhs.append(np.array([residual])); lin_scale.append(np.array([residual]))
    for (G, g, xf), gs in zip(ends, cgroups):
        taus = []
        for M in gs:
            k = M.shape[0]
            head = sp.csr_matrix(([-1.0], ([0], [aux])), shape=(1, NV)) if len(gs) > 1 else sp.csr_matrix((1, NV))
            if len(gs) > 1:
                taus.append(aux)
                aux += 1
            body = sp.hstack([sp.csr_matrix(-M @ G), sp.csr_matrix((k, NV - NU))])
            cones.append((sp.vstack([head, body]).tocsr(), np.r_[residual if len(gs) == 1 else 0.0, M @ (g - xf)],
                          residual))
        if len(gs) > 1:
            row = sp.csr_matrix((np.ones(len(taus)), (np.zeros(len(taus), int), taus)), shape=(1, NV))
            lin_blocks.append(row); lin_rhs.append(np.array([residual])); lin_scale.append(np.array([residual]))
    kappa = max(qps[0].const, 1e-300)  # a cost scale: 1/2 int |xi|^2 (the cost of not moving)
    if objective == "worst":
        for s, qp in enumerate(qps[:n_obj]):
            G = interval_cost_gram(TrackingProblem(models[s], ref, (0.0,) * m, problem.support))
            Fs, d, delta = _tracking_square(G, qp.c, n, nz, gsize)
            Fm = _remap(Fs, None, maps[s], (Fs.shape[0], NV)) / np.sqrt(kappa)
            # J_s = 1/2 |g|^2 + k0, g = (F v - d) / sqrt(kappa) scaled, k0 = const - delta;
            # J_s <= t  <=>  1/2 |g|^2 <= a = (t - k0) / kappa  <=>  |(2 g, 2a - 1)| <= 2a + 1
            k0 = (qp.const - delta) / kappa
            et = sp.csr_matrix(([1.0 / kappa], ([0], [NV - 1])), shape=(1, NV))
            A = sp.vstack([-2 * et, -2 * Fm, -2 * et]).tocsr()
            bvec = np.r_[1.0 - 2 * k0, -2 * d / np.sqrt(kappa), -1.0 - 2 * k0]
            cones.append((A, bvec, 1.0))
    # ---- scaling: the nominal problem's natural sizes (states: the same for every scenario)
    s_nom = natural_sizes(problem, qp_nom)
    S = np.ones(NV)
    S[maps[0][is_input]] = s_nom[is_input]
    xs = s_nom[:nz][:p]
    for s in range(N):
        S[NU + s * n * p:NU + (s + 1) * n * p] = np.tile(xs, n)
    if naux:
        S[NX:NX + naux] = residual
    if nt:
        S[NV - 1] = kappa
    Sd = sp.diags(S)
    Ps = (Sd @ P @ Sd).tocsc()
    if objective == "worst":
        obj = max(float(abs(Ps).max()), kappa)
    else:
        obj = max(float(abs(Ps).max()), 1e-300)
    Aeq_s = (Aeq @ Sd).tocsr()
    req = np.asarray(abs(Aeq_s).max(axis=1).todense()).ravel()
    req = np.where(req > 0, req, 1.0)
    Ablocks = [sp.diags(1 / req) @ Aeq_s]
    b = [beq / req]
    ccones = [clarabel.ZeroConeT(Aeq.shape[0])]
    if lin_blocks:
        Ain = sp.vstack(lin_blocks).tocsr()
        bin_ = np.concatenate(lin_rhs)
        rsc = np.concatenate(lin_scale)
        Ablocks.append(sp.diags(1 / rsc) @ Ain @ Sd)
        b.append(bin_ / rsc - MARGIN)
        ccones.append(clarabel.NonnegativeConeT(Ain.shape[0]))
    else:
        Ain, bin_, rsc = sp.csr_matrix((0, NV)), np.zeros(0), np.zeros(0)
    for A, bvec, L in cones:
        Ablocks.append((A @ Sd) / L)
        b.append(bvec / L)
        ccones.append(clarabel.SecondOrderConeT(A.shape[0]))
    settings = clarabel.DefaultSettings()
    settings.verbose = False
    settings.max_iter = max_iter
    # 1e-8: on the example the figures agree with 1e-10's to 8 digits in 2-4 fewer iterations a solve
    tol = 1e-8
    settings.tol_gap_abs = tol
    settings.tol_gap_rel = tol
    settings.tol_feas = tol
    if objective == "worst":  # the epigraph cones stall at the default regularisation
        settings.static_regularization_constant = 1e-7
    solver = clarabel.DefaultSolver(sp.triu(Ps / obj).tocsc(), S * c / obj, sp.vstack(Ablocks).tocsc(),
                                    np.concatenate(b), ccones, settings)
    sol = solver.solve()
    status = str(sol.status).split(".")[-1]
    if status in ("PrimalInfeasible", "AlmostPrimalInfeasible"):
        raise LimitUnattainable("the robust program is infeasible: no input meets the residual bound, the hold "
                                "and the limits in every scenario (Clarabel: primal infeasible)")
    if status not in ("Solved", "AlmostSolved"):
        raise SolveError(f"the robust QP was not solved: Clarabel status {status}")
    V = S * np.asarray(sol.x)
    # ---- unpack: the shared input, the nominal model's states
    Uz = V[:n * nuz].reshape(n, nuz)
    W = V[n * nuz:NU].reshape(n - 1, q)
    x_nom = simulate_spline(qp_nom, rc0.x0, Uz, W)
    v_nom = np.concatenate([np.hstack([x_nom, Uz]).ravel(), W.ravel()])
    solution = spline_solution(problem, qp_nom, v_nom, f"robust ({status})")
    solution.method = f"robust-qp ({status})"
    if residual is not None:  # the end states are free: the boundary conditions are the input's
        bc = [solution.du[0][0] - rc0.u0, solution.du[0][-1] - rc0.uf, solution.x[0] - rc0.x0]
        bc += [solution.du[k][i] for k in rc0.orders for i in (0, -1)]
        solution.residuals["boundary_max"] = float(max(np.abs(v).max() for v in bc))
    # ---- figures
    def figures(model, x, groups_m):
        return _figures(problem, model, x, groups_m)

    scen = []
    costs = []
    checks = []
    for i, (md, (G, g, xf), gs) in enumerate(zip(check_models, ends, cgroups)):
        e = G @ V[:NU] + g - xf
        checks.append({"params": dict(check_values[i]) if check_values else {},
                       "residual": free_residual(md, e), "residual_bound": residual_bound(gs, e)})
    for s in range(n_obj):
        xs_ = V[NU + s * n * p:NU + (s + 1) * n * p].reshape(n, p)
        v_s = np.concatenate([np.hstack([xs_, Uz]).ravel(), W.ravel()])
        Ptr = _interval_sum(interval_cost_gram(TrackingProblem(models[s], ref, (0.0,) * m, problem.support)), n, nz)
        cost = float(0.5 * v_s @ (Ptr @ v_s) + qps[s].c @ v_s + qps[s].const)
        costs.append(cost)
        entry = {"params": dict(values[s]) if values else {}, **figures(models[s], xs_, groups[s]),
                 "tracking_cost": cost}
        scen.append(entry)
    checks = checks[n_pass:]
    nomfig = figures(nominal, x_nom, None)
    u = solution.du[0]
    excursion = 0.0
    for knots, urest in zip(dwell_knots, (rc0.u0, rc0.uf)):
        if len(knots):
            excursion = max(excursion, float(np.abs(u[knots] - urest).max()))
    nomfig["dwell_excursion"] = excursion
    objective_value = float(0.5 * V @ (P @ V) + c @ V + const)
    info = {"objective": objective, "scenario_count": n_obj, "residual_limit": residual, "hold": hold,
            "solver": f"clarabel {clarabel.__version__}", "iterations": int(sol.iterations),
            "dwell_excursion": excursion, "worst_residual": max(e["residual"] for e in scen + checks),
            "residual_checks": checks,
            "mean_tracking_cost": float(np.mean(costs)), "worst_tracking_cost": float(np.max(costs)),
            "end_states": "free (residual bounded)" if residual is not None else "at rest in every scenario"}
    return RobustResult(solution, status, objective_value, scen, nomfig, info, V)
