"""An independent hard-limit QP for the tests (no code shared with gltrack.limits.hard).

Same continuous problem as ``limits: {enforce: hard}``, discretised differently, on a finer
grid ``h``: the input is piecewise *linear* between fine samples (first-order hold) and the
state transition is exact for it (``x_{i+1} = Phi x_i + G0 u_i + G1 u_{i+1}``); the
velocity is the slope of each piece, the acceleration and jerk the second and third
divided differences of the samples; the costs are Riemann sums (trapezoidal for the
tracking term).  It converges to the continuous constrained optimum at O(h), O(h^2) in
the interior, so a fine grid is an independent yardstick for the rms tracking error, the
limits and the number of sign changes of the acceleration.  Solved with Clarabel.
"""

from __future__ import annotations

import clarabel
import numpy as np
import scipy.linalg as la
import scipy.sparse as sp


def foh(A, B, h):
    p, q = B.shape
    M = np.zeros((p + 2 * q, p + 2 * q))
    M[:p, :p] = A * h
    M[:p, p:p + q] = B * h
    M[p:p + q, p + q:] = np.eye(q)
    E = la.expm(M)
    Phi, G1s, G2s = E[:p, :p], E[:p, p:p + q], E[:p, p + q:]
    # u(s) = u_i + (u_{i+1} - u_i) s/h: G0 = G1s - G2s, G1 = G2s
    return Phi, G1s - G2s, G2s


def diff_matrix(N, k):
    """``(N - k) x N`` k-th forward difference."""
    D = sp.identity(N, format="csr")
    for _ in range(k):
        D = (D[1:] - D[:-1]).tocsr()
    return D


def fine_hard_qp(A, B, C, mus, t, xi, x0, u0, xf, uf, limits, rest_orders):
    """``limits = {order: L}`` (same limit on every input axis); the divided differences of
    ``rest_orders`` vanish at both ends (with ``x`` and ``u`` at rest).  Returns
    ``(x, u, acc)`` on the fine grid ``t`` (uniform).

    Unknowns: ``x``, ``u`` at the samples and the divided differences ``d_k`` of ``u``
    (orders 1 .. max(m, limited orders)) tied by ``h d_k[i] = d_{k-1}[i+1] - d_{k-1}[i]``,
    each scaled by its natural size (its limit, or the path's extent over its duration)."""
    A, B, C = (np.asarray(M, dtype=float) for M in (A, B, C))
    N = len(t)
    h = float(t[1] - t[0])
    p, q = B.shape
    m = len(mus)
    K = max([m] + list(limits))
    Y = max(float(np.ptp(xi, axis=0).max()), 1e-12)
    T = float(t[-1]) / 4
    sizes = [Y] + [limits.get(k, Y / T**k) for k in range(1, K + 1)]
    lens = [N - k for k in range(K + 1)]  # samples of d_k
    nx = N * p
    offs = np.cumsum([nx] + [ln * q for ln in lens])
    nv = int(offs[-1])

    def block(k):  # columns of d_k (d_0 = u)
        return slice(int(offs[k]), int(offs[k + 1]))

    Phi, G0, G1 = foh(A, B, h)
    # cost (in physical units), then scaled
    w = np.full(N, h)
    w[[0, -1]] = h / 2
    Pxx = sp.kron(sp.diags(w), C.T @ C)
    pad = sp.csr_matrix((nx, nv - nx))
    P = sp.bmat([[Pxx, pad], [pad.T, None]], format="csr")
    diag = np.zeros(nv)
    for j, mu in enumerate(mus, start=1):
        diag[block(j)] = mu**2 * h
    P = (P + sp.diags(diag)).tocsc()
    c = np.zeros(nv)
    c[:nx] = -((w[:, None] * xi) @ C).ravel()
    # equalities
    rows, rhs = [], []

    # FOH dynamics x_{i+1} = Phi x_i + G0 u_i + G1 u_{i+1}
    dynx = sp.kron(sp.eye(N - 1, N, k=1), sp.identity(p)) - sp.kron(sp.eye(N - 1, N), Phi)
    dynu = -sp.kron(sp.eye(N - 1, N), G0) - sp.kron(sp.eye(N - 1, N, k=1), G1)
    rows.append(sp.hstack([dynx, dynu, sp.csr_matrix((dynx.shape[0], nv - nx - N * q))]))
    rhs.append(np.zeros((N - 1) * p))
    Iq = sp.identity(q)
    for k in range(1, K + 1):  # h d_k = diff(d_{k-1})
        ln = lens[k]
        Dprev = sp.kron(sp.eye(ln, ln + 1, k=1) - sp.eye(ln, ln + 1), Iq)
        r = sp.hstack([sp.csr_matrix((ln * q, int(offs[k - 1]))), Dprev, -h * sp.identity(ln * q),
                       sp.csr_matrix((ln * q, nv - int(offs[k + 1])))])
        rows.append(r / h)
        rhs.append(np.zeros(ln * q))

    def pick(idx):
        return sp.csr_matrix((np.ones(len(idx)), (np.arange(len(idx)), idx)), shape=(len(idx), nv))

    # rest at both ends: x, u, and the divided differences of rest_orders vanish
    rows.append(pick(np.r_[np.arange(p), (N - 1) * p + np.arange(p)]))
    rhs.append(np.r_[x0, xf])
    rows.append(pick(nx + np.r_[np.arange(q), (N - 1) * q + np.arange(q)]))
    rhs.append(np.r_[u0, uf])
    for k in rest_orders:
        o, ln = int(offs[k]), lens[k]
        rows.append(pick(o + np.r_[np.arange(q), (ln - 1) * q + np.arange(q)]))
        rhs.append(np.zeros(2 * q))
    Aeq = sp.vstack(rows).tocsr()
    beq = np.concatenate(rhs)
    # scaling
    s = np.empty(nv)
    s[:nx] = Y
    for k in range(K + 1):
        s[block(k)] = sizes[k]
    S = sp.diags(s)
    Ps = (S @ P @ S).tocsc()
    sc = float(abs(Ps).max())
    Aeqs = (Aeq @ S).tocsr()
    rn = np.asarray(abs(Aeqs).max(axis=1).todense()).ravel()
    rn[rn == 0] = 1.0
    Aeqs = sp.diags(1 / rn) @ Aeqs
    # limits: bounds on the scaled d_k, reading <= 1
    lim_rows = []
    for k in limits:
        sel = pick(int(offs[k]) + np.arange(lens[k] * q)) * (sizes[k] / limits[k])
        lim_rows += [sel, -sel]
    Ains = sp.vstack(lim_rows).tocsr()
    settings = clarabel.DefaultSettings()
    settings.verbose = False
    settings.max_iter = 300
    for name in ("tol_gap_abs", "tol_gap_rel", "tol_feas"):
        setattr(settings, name, 1e-10)
    Aall = sp.vstack([Aeqs, Ains]).tocsc()
    ball = np.concatenate([beq / rn, np.ones(Ains.shape[0])])
    cones = [clarabel.ZeroConeT(Aeqs.shape[0]), clarabel.NonnegativeConeT(Ains.shape[0])]
    sol = clarabel.DefaultSolver(sp.triu(Ps / sc).tocsc(), (s * c) / sc, Aall, ball, cones, settings).solve()
    status = str(sol.status).split(".")[-1]
    assert status in ("Solved", "AlmostSolved"), status
    v = s * np.asarray(sol.x)
    x = v[:nx].reshape(N, p)
    u = v[block(0)].reshape(N, q)
    acc = np.zeros_like(u)
    acc[1:-1] = v[block(2)].reshape(N - 2, q)
    return x, u, acc


def sign_changes(a, limit, rel=1e-3):
    """Sign changes of ``a`` (one column) ignoring values within ``rel * limit`` of zero."""
    s = np.sign(a[np.abs(a) > rel * limit])
    return int(np.count_nonzero(np.diff(s)))
