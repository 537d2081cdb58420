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

Solved with Clarabel on scaled data (the sizes of the nominal problem's unconstrained
optimum); the interior point solution is kept (limits reduced by the relative
:data:`~gltrack.limits.hard.MARGIN`).  The KKT system is block banded (per knot: the shared
input and every scenario's states), so one solve is linear in ``n`` (and in ``N``).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import clarabel
import numpy as np
import scipy.linalg as la
import scipy.sparse as sp
from scipy.sparse.csgraph import connected_components

from ..errors import IllPosedError, LimitUnattainable, SolveError
from ..gls.discretise import rest_conditions
from ..gls.problem import Solution, TrackingProblem
from .checks import LimitSet
from .hard import MARGIN, QP, build_qp, interval_cost_gram, natural_sizes, spline_solution

__all__ = ["RobustResult", "solve_robust", "residual_groups", "residual_bound", "free_residual",
           "simulate_spline"]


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
    time constants): the residual motion itself (the bound's check)."""
    lam = np.linalg.eigvals(model.A)
    spans = [2 * 2 * np.pi / abs(li.imag) for li in lam if abs(li.imag) > 1e-12]
    spans += [5.0 / abs(li.real) for li in lam if abs(li.imag) <= 1e-12 and abs(li.real) > 1e-12]
    horizon = max(spans) if spans else 1.0
    h = horizon / points
    step = la.expm(model.A * h)
    x, best = np.array(e, float), 0.0
    for _ in range(points + 1):
        best = max(best, float(np.linalg.norm(model.C @ x)))
        x = step @ x
    return best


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
                 check_values: list[dict] | None = None, max_iter: int = 400) -> RobustResult:
    """The robust program of the module docstring for the scenario ``models`` (each a
    :class:`~gltrack.core.model.LinearModel` with the inputs and outputs of
    ``problem.model``, the nominal one); ``lset``'s limits are enforced.  ``check_models``:
    further models where only the residual bound is imposed (no tracking cost: the points
    between the scenarios, so that the bound holds across the range)."""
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
    obj_models = list(models)
    models = obj_models + check_models
    N = len(models)
    probs = [TrackingProblem(md, ref, problem.mus, problem.support) for md in models]
    empty = LimitSet(lset.axes)
    qp_nom = build_qp(problem, lset)
    qps = [build_qp(pr, empty) for pr in probs]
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
    naux = sum(len(g) for g in groups if len(g) > 1)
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
    Aeq = sp.vstack(eq_blocks).tocsr()
    beq = np.concatenate(eq_rhs)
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
    tol = 1e-10 if objective == "mean" else 1e-8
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

    scen = []
    costs = []
    checks = []
    for s in range(n_obj, N):
        xs_ = V[NU + s * n * p:NU + (s + 1) * n * p].reshape(n, p)
        fig = figures(models[s], xs_, groups[s])
        checks.append({"params": dict(check_values[s - n_obj]) if check_values else {},
                       "residual": fig["residual"], "residual_bound": fig["residual_bound"]})
    for s in range(n_obj):
        xs_ = V[NU + s * n * p:NU + (s + 1) * n * p].reshape(n, p)
        v_s = np.concatenate([np.hstack([xs_, Uz]).ravel(), W.ravel()])
        Ptr = _interval_sum(interval_cost_gram(TrackingProblem(models[s], ref, (0.0,) * m, problem.support)), n, nz)
        cost = float(0.5 * v_s @ (Ptr @ v_s) + qps[s].c @ v_s + qps[s].const)
        costs.append(cost)
        entry = {"params": dict(values[s]) if values else {}, **figures(models[s], xs_, groups[s]),
                 "tracking_cost": cost}
        scen.append(entry)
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
