"""Independent reference solutions for the tests (no code shared with gltrack.gls).

``zoh_tracking`` solves the same continuous tracking problem by direct transcription in a
different function space: the highest input derivative ``u^(m+1)`` is piecewise constant
(zero-order hold) on the grid, the reference is linear between samples, and every cost
integral and the dynamics are integrated exactly with matrix exponentials (Van Loan).  Its
solution converges to the continuous optimum as the grid is refined, independently of the
GLS discretisation.
"""

from __future__ import annotations

import numpy as np
import scipy.linalg as la
import scipy.sparse as sp
import scipy.sparse.linalg as spla


def zoh_tracking(A, B, C, mus, xi, dt, x0, u0, xf, uf):
    """A linear time-invariant model: see :func:`zoh_tracking_ltv`, which it calls with the
    same ``A, B`` on every interval.

    Return ``(x, derivs)``: states ``(n, p)`` and ``[u, u', ..., u^(m)]`` each ``(n, q)``.

    Minimises ``1/2 int |Cx - xi|^2 + sum_j mu_j^2/2 int |u^(j)|^2`` over inputs whose
    ``(m+1)``-th derivative is piecewise constant, with rest at both ends: ``x, u`` given and
    ``u^(1..m-1) = 0``, the conditions of the problem as stated (its Euler-Lagrange equation
    is of order 2m in u); ``u^(m)`` at the ends is left to the optimum (natural boundary
    condition).  Imposing ``u^(m) = 0`` as well would over-determine the continuous problem,
    whose infimum is then approached through a one-sample boundary layer at first order.
    """
    A, B = np.asarray(A, dtype=float), np.asarray(B, dtype=float)
    n = len(xi)
    return zoh_tracking_ltv(np.broadcast_to(A, (n - 1,) + A.shape), np.broadcast_to(B, (n - 1,) + B.shape),
                            C, mus, xi, dt, x0, u0, xf, uf)


def zoh_tracking_ltv(As, Bs, C, mus, xi, dt, x0, u0, xf, uf):
    """:func:`zoh_tracking` for a linear time-varying model, frozen on each interval: ``As
    (n-1, p, p)`` and ``Bs (n-1, p, q)`` are ``A, B`` at the interval midpoints
    ``t_k + dt/2``, and each interval's dynamics and cost are integrated exactly for the frozen
    matrices (Van Loan, one matrix exponential per interval).  The midpoint freeze is a
    second-order approximation of the time-varying dynamics, so the solution converges to the
    continuous optimum at second order in ``dt`` (checked in tests/gls/test_ltv.py)."""
    As, Bs = np.asarray(As, dtype=float), np.asarray(Bs, dtype=float)
    C = np.asarray(C, dtype=float)
    xi = np.asarray(xi, dtype=float)
    n, r = xi.shape
    p, q = Bs.shape[1:]
    m = len(mus)
    exps = {}
    for k in range(n - 1):
        key = (As[k].tobytes(), Bs[k].tobytes())
        if key not in exps:
            exps[key] = _interval(As[k], Bs[k], C, mus, dt, p, q, r, m)
    pieces = [exps[(As[k].tobytes(), Bs[k].tobytes())] for k in range(n - 1)]
    return _transcribe(pieces, mus, xi, dt, x0, u0, xf, uf, p, q, m)


def _interval(A, B, C, mus, dt, p, q, r, m):
    """``(Fd, Gd, Qd)`` of one interval with frozen ``A, B`` (Van Loan)."""
    nz = p + (m + 1) * q  # z = [x, u, u', ..., u^(m)]
    F = np.zeros((nz, nz))
    F[:p, :p] = A
    F[:p, p:p + q] = B
    for k in range(m):
        F[p + k * q:p + (k + 1) * q, p + (k + 1) * q:p + (k + 2) * q] = np.eye(q)
    Gw = np.zeros((nz, q))
    Gw[p + m * q:, :] = np.eye(q)
    ny = nz + q + 2 * r  # y = [z, w, xi_k, slope]
    Ay = np.zeros((ny, ny))
    Ay[:nz, :nz] = F
    Ay[:nz, nz:nz + q] = Gw
    Ay[nz + q:nz + q + r, nz + q + r:] = np.eye(r)
    # integrand 1/2 y^T Q y
    H = np.zeros((r, ny))
    H[:, :p] = C
    H[:, nz + q:nz + q + r] = -np.eye(r)
    Q = H.T @ H
    for j in range(1, m + 1):
        sl = slice(p + j * q, p + (j + 1) * q)
        Q[sl, sl] += mus[j - 1] ** 2 * np.eye(q)
    big = np.zeros((2 * ny, 2 * ny))
    big[:ny, :ny] = -Ay.T
    big[:ny, ny:] = Q
    big[ny:, ny:] = Ay
    Eb = la.expm(big * dt)
    Phi = Eb[ny:, ny:]
    Qd = Phi.T @ Eb[:ny, ny:]
    Qd = 0.5 * (Qd + Qd.T)
    Fd = Phi[:nz, :nz]
    Gd = Phi[:nz, nz:nz + q]
    return Fd, Gd, Qd


def _transcribe(pieces, mus, xi, dt, x0, u0, xf, uf, p, q, m):
    """The direct transcription on the grid, interval ``k`` with ``pieces[k] = (Fd, Gd, Qd)``."""
    n, r = xi.shape
    nz = p + (m + 1) * q

    # variables v = [z_0..z_{n-1}, w_0..w_{n-2}]
    nv = n * nz + (n - 1) * q
    zi = lambda k: np.arange(k * nz, (k + 1) * nz)  # noqa: E731
    wi = lambda k: n * nz + np.arange(k * q, (k + 1) * q)  # noqa: E731
    Hrows, Hcols, Hvals = [], [], []
    f = np.zeros(nv)
    for k in range(n - 1):
        Fd, Gd, Qd = pieces[k]
        Qvv = Qd[:nz + q, :nz + q]
        Qve = Qd[:nz + q, nz + q:]
        idx = np.concatenate([zi(k), wi(k)])
        Hrows.append(np.repeat(idx, len(idx)))
        Hcols.append(np.tile(idx, len(idx)))
        Hvals.append(Qvv.ravel())
        ext = np.concatenate([xi[k], (xi[k + 1] - xi[k]) / dt])
        f[idx] += Qve @ ext
    Hm = sp.csr_matrix((np.concatenate(Hvals), (np.concatenate(Hrows), np.concatenate(Hcols))),
                       shape=(nv, nv))
    # dynamics and boundary conditions
    Ar, Ac, Av, beq = [], [], [], []
    row = 0
    for k in range(n - 1):
        Fd, Gd, _ = pieces[k]
        for i in range(nz):
            Ar += [row] * (2 * nz + q)
            Ac += list(zi(k)) + list(wi(k)) + list(zi(k + 1))
            Av += list(Fd[i]) + list(Gd[i]) + list(-np.eye(nz)[i])
            beq.append(0.0)
            row += 1
    nfix = p + m * q  # x, u, ..., u^(m-1): the conditions of the problem as stated
    zf0 = np.concatenate([x0, u0, np.zeros(m * q)])
    zff = np.concatenate([xf, uf, np.zeros(m * q)])
    for k, val in ((0, zf0), (n - 1, zff)):
        for i in range(nfix):
            Ar.append(row); Ac.append(zi(k)[i]); Av.append(1.0); beq.append(val[i]); row += 1
    Aeq = sp.csr_matrix((Av, (Ar, Ac)), shape=(row, nv))
    # scale variables for conditioning
    d = np.sqrt(np.abs(Hm.diagonal()) + np.asarray(abs(Aeq).power(2).sum(axis=0)).ravel())
    d[d == 0] = 1.0
    S = sp.diags(1.0 / d)
    K = sp.bmat([[S @ Hm @ S, (Aeq @ S).T], [Aeq @ S, None]], format="csc")
    rhs = np.concatenate([-(S @ f), np.array(beq)])
    lu = spla.splu(K)
    sol = lu.solve(rhs)
    sol += lu.solve(rhs - K @ sol)
    v = S @ sol[:nv]
    Z = v[:n * nz].reshape(n, nz)
    x = Z[:, :p]
    derivs = [Z[:, p + k * q:p + (k + 1) * q] for k in range(m + 1)]
    return x, derivs
