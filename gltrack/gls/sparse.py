"""Generic method: the GLS system assembled with ``scipy.sparse`` and factored by SuperLU.

Unknowns are ordered time-major (all signals of sample 0, then sample 1, ...), so every
matrix here is banded; :mod:`gltrack.gls.banded` solves the same system exploiting that.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import scipy.sparse as sp

from ..core.model import augmented_system, model_matrices
from ..errors import IllPosedError
from .discretise import RestConditions, chain_matrices, input_equation_coeffs, kink_corrections, rest_conditions
from .problem import TrackingProblem

__all__ = ["GLSSystem", "assemble", "solve_sparse"]


@dataclass
class GLSSystem:
    """The discretised problem ``min |W (G z - h)|  s.t.  E z = e`` in time-major order.

    ``z`` holds ``[x, lambda, u]`` (``w = 2p + q`` values) for each of the ``n`` samples.
    ``G`` has ``n w`` minus one row per boundary condition (they take those rows' places), so
    ``[G; E]`` is square; the row weighting ``W`` is applied already.
    """

    G: sp.csr_matrix
    h: np.ndarray
    E: sp.csr_matrix
    e: np.ndarray
    n: int
    width: int
    col_scale: np.ndarray  # z = col_scale * y: the solver works on y


def assemble(problem: TrackingProblem, kinks: np.ndarray | None = None) -> GLSSystem:
    """Build the sparse weighted system and the boundary conditions (generic path)."""
    model, ref = problem.model, problem.reference
    A, B, C = model.A, model.B, model.C
    p, q = model.p, model.q
    n, dt = ref.n, ref.dt
    m = problem.m
    if n < problem.support:
        raise IllPosedError(f"the path has {n} samples, fewer than the stencil support {problem.support}")
    augmented_system(A, B, C, problem.mus)  # refuses weights that leave the input undetermined
    w = 2 * p + q
    chain = chain_matrices(n, dt, problem.support, m)
    D1 = chain[1]
    In = sp.identity(n, format="csr")
    coeffs = input_equation_coeffs(problem.mus)
    sgn = (-1) ** m

    # unknown z (n, w) = [x | lam | u] per sample; blocks as kron(time, signal)
    def sel(rows: int, start: int, cols: int) -> sp.csr_matrix:
        S = sp.lil_matrix((rows, w))
        for i in range(cols):
            S[i, start + i] = 1.0
        return S.tocsr()

    Px, Pl, Pu = sel(p, 0, p), sel(p, p, p), sel(q, 2 * p, q)
    Du = sum(coeffs[k] * chain[k] for k in range(2 * m + 1) if coeffs[k] != 0.0)
    if model.time_varying:  # A(t_k), B(t_k) at each sample: block-diagonal couplings
        At, Bt = model_matrices(model, ref.t)
        CtC = C.T @ C
        bx = np.zeros((n, p, w))
        bx[:, :, :p] = At
        bx[:, :, 2 * p:] = Bt
        bl = np.zeros((n, p, w))
        bl[:, :, :p] = CtC
        bl[:, :, p:2 * p] = np.transpose(At, (0, 2, 1))
        bu = np.zeros((n, q, w))
        bu[:, :, p:2 * p] = sgn * np.transpose(Bt, (0, 2, 1))
        Gx = sp.kron(D1, Px) - _block_diag(bx)
        Gl = sp.kron(D1, Pl) + _block_diag(bl)
        Gu = sp.kron(Du, Pu) + _block_diag(bu)
    else:
        # x rows: D x - A x - B u = 0
        Gx = sp.kron(D1, Px) - sp.kron(In, sp.csr_matrix(A) @ Px + sp.csr_matrix(B) @ Pu)
        # lambda rows: D lam + C^T C x + A^T lam = C^T xi
        Gl = sp.kron(D1, Pl) + sp.kron(In, sp.csr_matrix(C.T @ C) @ Px + sp.csr_matrix(A.T) @ Pl)
        # input rows: sum_k c_k D_k u + (-1)^m B^T lam = 0
        Gu = sp.kron(Du, Pu) + sp.kron(In, sgn * sp.csr_matrix(B.T) @ Pl)
    hx = np.zeros((n, p))
    hl = ref.xi @ C
    hu = np.zeros((n, q))
    G = sp.vstack([Gx, Gl, Gu]).tocsr()
    h = np.concatenate([hx, hl, hu], axis=1)  # (n, w): time-major, like the rows below
    h += kink_corrections(problem, chain, coeffs) if kinks is None else kinks
    # reorder rows time-major: row block k holds the x-, lambda- and u-rows of sample k
    perm = _time_major_rows(n, (p, p, q))
    G = G[perm]
    h = h.ravel()
    # Each boundary condition takes the place of one collocation row (as in any collocation
    # BVP solver): the x-rows at the end samples and the input rows at the m samples next
    # to each end.  The constrained least-squares problem is then consistent; keeping those
    # rows makes it trade incompatible conditions against each other, and its solution
    # converges to a different function (4e-5 m off on the paper's case instead of 3e-6 m).
    keep = np.ones(n * w, dtype=bool)
    for k in (0, n - 1):
        keep[k * w:k * w + p] = False
    for k in list(range(m)) + list(range(n - m, n)):
        keep[k * w + 2 * p:(k + 1) * w] = False
    G = G[keep]
    h = h[keep]

    # boundary conditions (paper eq. 23, generalised): rest at both ends
    E_rows, e_vals = _boundary_rows(rest_conditions(problem), w, p, q, chain)

    # scaling: columns by the natural size of each signal, rows equilibrated
    col_scale = _column_scales(G, n, w)
    Gs = G @ sp.diags(col_scale)
    row_norm = np.sqrt(np.asarray(Gs.multiply(Gs).sum(axis=1)).ravel())
    if not np.all(row_norm > 0):
        raise IllPosedError("an equation of the discretised problem is empty")
    row_weight = 1.0 / row_norm
    G = sp.diags(row_weight) @ G
    return GLSSystem(G.tocsr(), row_weight * h, E_rows, e_vals, n, w, col_scale)


def _block_diag(blocks: np.ndarray) -> sp.csr_matrix:
    """``blockdiag(blocks[0], ..., blocks[n-1])`` of ``(n, a, b)`` dense blocks, as CSR."""
    n, a, b = blocks.shape
    return sp.bsr_matrix((np.ascontiguousarray(blocks), np.arange(n), np.arange(n + 1)),
                         shape=(n * a, n * b)).tocsr()


def _time_major_rows(n: int, sizes: tuple[int, ...]) -> np.ndarray:
    """Row permutation from block-major (all x-rows, all lambda-rows, ...) to time-major."""
    offs = np.concatenate([[0], np.cumsum([n * s for s in sizes])])
    per = []
    for b, s in enumerate(sizes):
        per.append(offs[b] + np.arange(n)[:, None] * s + np.arange(s)[None, :])
    return np.concatenate(per, axis=1).ravel()


def _boundary_rows(rc: RestConditions, w: int, p: int, q: int,
                   chain: list[sp.csr_matrix]) -> tuple[sp.csr_matrix, np.ndarray]:
    """``E z = e``: x and u at rest at both ends, u^(k) = 0 for k = 1..m."""
    rows, cols, vals, rhs = [], [], [], []
    r = 0
    n = rc.n
    for k_t, xv, uv in rc.ends:
        for i in range(p):
            rows.append(r); cols.append(k_t * w + i); vals.append(1.0); rhs.append(xv[i]); r += 1
        for i in range(q):
            rows.append(r); cols.append(k_t * w + 2 * p + i); vals.append(1.0); rhs.append(uv[i]); r += 1
        for order in rc.orders:
            Dk = chain[order].getrow(k_t)
            for i in range(q):
                for j, v in zip(Dk.indices, Dk.data):
                    rows.append(r); cols.append(j * w + 2 * p + i); vals.append(v)
                rhs.append(0.0)
                r += 1
    E = sp.csr_matrix((vals, (rows, cols)), shape=(r, n * w))
    return E, np.array(rhs)


def _column_scales(G: sp.csr_matrix, n: int, w: int) -> np.ndarray:
    """One scale per signal (not per sample), so the scaling is a change of units."""
    G2 = G.multiply(G).tocsc()
    colnorm = np.sqrt(np.asarray(G2.sum(axis=0)).ravel()).reshape(n, w)
    per_signal = np.sqrt(np.mean(colnorm**2, axis=0))
    per_signal[per_signal == 0] = 1.0
    return np.tile(1.0 / per_signal, n)


def solve_sparse(problem: TrackingProblem, kinks: np.ndarray | None = None) -> tuple[np.ndarray, dict[str, float]]:
    """Generic path: assemble with scipy.sparse and factor with SuperLU.

    The boundary conditions replace as many collocation rows as there are conditions, so
    the equality-constrained least-squares problem ``min |G z - h| s.t. E z = e`` has a
    consistent square system ``[G; E] z = [h; e]``: its solution is the constrained
    least-squares solution with zero residual.  It is factored directly; the normal
    equations or the augmented system ``[I G; G^T 0]`` would square the condition number
    (1/mu^2 and 1/dt^4 make that fatal on fine grids).

    Returns ``z`` (time-major ``[x, lambda, u]`` per sample) and solver figures.
    """
    import scipy.sparse.linalg as spla  # noqa: PLC0415 (loaded only by this method)

    sysm = assemble(problem, kinks)
    G = sysm.G @ sp.diags(sysm.col_scale)
    E = sysm.E @ sp.diags(sysm.col_scale)
    e_norm = sp.linalg.norm(E, axis=1)
    Es = sp.diags(1.0 / e_norm) @ E
    es = sysm.e / e_norm
    K = sp.vstack([G, Es], format="csc")
    if K.shape[0] != K.shape[1]:
        raise IllPosedError(f"internal: the discretised system is {K.shape[0]} x {K.shape[1]}, not square")
    rhs = np.concatenate([sysm.h, es])
    try:
        lu = spla.splu(K, permc_spec="COLAMD")
    except RuntimeError as exc:  # exactly singular
        raise IllPosedError(
            "the discretised tracking problem is singular: the tracked outputs cannot be "
            "moved by the inputs, or the weights leave the input undetermined"
        ) from exc
    piv = np.abs(lu.U.diagonal())
    if piv.min() < 1e-14 * piv.max():  # numerically singular: a direction K cannot see
        raise IllPosedError(
            "the discretised tracking problem is singular (relative pivot %.1e): the tracked "
            "outputs cannot be moved by the inputs, or the weights leave the input "
            "undetermined" % (piv.min() / piv.max()))
    y = lu.solve(rhs)
    y += lu.solve(rhs - K @ y)  # one step of iterative refinement
    r = K @ y - rhs
    ar = np.abs(r)
    info = {
        "lsq_residual_rel": float(np.linalg.norm(r) / max(np.linalg.norm(rhs), 1e-300)),
        "condition_estimate": float(_condest(lu, K)),
        "backward_error": float(ar.max() / (spla.norm(K, np.inf) * np.abs(y).max() + np.abs(rhs).max())),
        "backward_error_componentwise": float((ar / np.maximum(abs(K) @ np.abs(y) + np.abs(rhs), 1e-300)).max()),
    }
    return sysm.col_scale * y, info


def _condest(lu, K) -> float:
    """1-norm condition estimate of the factored system (Hager/Higham, via onenormest)."""
    import scipy.sparse.linalg as spla  # noqa: PLC0415 (loaded only by this method)

    n = K.shape[0]
    inv = spla.LinearOperator((n, n), matvec=lu.solve, rmatvec=lambda v: lu.solve(v, trans="T"),
                              dtype=float)
    state = np.random.get_state()  # onenormest draws random start vectors: keep reports reproducible
    try:
        np.random.seed(12345)
        return spla.onenormest(K) * spla.onenormest(inv)
    except Exception:  # noqa: BLE001 - the estimate is informative only
        return float("nan")
    finally:
        np.random.set_state(state)
