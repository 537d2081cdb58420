"""Linear machine models and the paper's augmented optimal-tracking system.

Pure math: arrays in, arrays out.  Shapes: ``A (p, p)``, ``B (p, q)``, ``C (r, p)``.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np

from ..constants import LAMBDA_DT_MAX
from ..errors import IllPosedError
from .hoist import HoistPlan

__all__ = [
    "LinearModel",
    "crane2d",
    "crane3d",
    "crane3d_view",
    "model_matrices",
    "augmented_system",
    "AugmentedLayout",
    "rest_state",
    "uncontrollable_outputs",
    "grid_refinement",
    "independent_parts",
    "sub_model",
]


@dataclass(frozen=True)
class LinearModel:
    """``x' = A x + B u``, tracked outputs ``y = C x``, with names for every signal."""

    A: np.ndarray
    B: np.ndarray
    C: np.ndarray
    states: tuple[str, ...]
    inputs: tuple[str, ...]
    outputs: tuple[str, ...]
    kind: str = "linear"
    params: dict[str, float] = field(default_factory=dict)
    #: a linear time-varying model: ``t (n,) -> (A (n, p, p), B (n, p, q))``; ``A, B`` above
    #: are then its nominal (fastest) matrices, used for rank and grid decisions only
    schedule: Callable[[np.ndarray], tuple[np.ndarray, np.ndarray]] | None = field(
        default=None, compare=False, repr=False)

    @property
    def time_varying(self) -> bool:
        return self.schedule is not None

    @property
    def p(self) -> int:
        return self.A.shape[0]

    @property
    def q(self) -> int:
        return self.B.shape[1]

    @property
    def r(self) -> int:
        return self.C.shape[0]


def crane2d(length: float, mass: float, damping: float = 0.0, gravity: float = 9.81) -> LinearModel:
    """The paper's overhead crane, eq. (5): load (xL, yL) on a rope of ``length`` below the
    trolley (xT, yT), small-angle linearisation, viscous damping ``damping`` (kg/s)."""
    w2 = gravity / length
    d = damping / mass
    A = np.array([[0, 1, 0, 0], [-w2, -d, 0, 0], [0, 0, 0, 1], [0, 0, -w2, -d]], dtype=float)
    B = np.array([[0, 0], [w2, 0], [0, 0], [0, w2]], dtype=float)
    C = np.array([[1, 0, 0, 0], [0, 0, 1, 0]], dtype=float)
    params = {"length": length, "mass": mass, "damping": damping, "gravity": gravity}
    return LinearModel(A, B, C, ("xL", "vxL", "yL", "vyL"), ("xT", "yT"), ("xL", "yL"), "crane2d", params)


def model_matrices(model: LinearModel, t: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """``A (n, p, p)`` and ``B (n, p, q)`` at the times ``t`` (constant for an LTI model)."""
    t = np.asarray(t, dtype=float)
    if model.schedule is None:
        n = len(t)
        return (np.broadcast_to(model.A, (n,) + model.A.shape),
                np.broadcast_to(model.B, (n,) + model.B.shape))
    return model.schedule(t)


def crane3d(plan: HoistPlan, horizon: float, height: float, mass: float, damping: float = 0.0,
            gravity: float = 9.81) -> LinearModel:
    """The horizontal motion of a crane hoisting while it travels: the load (xL, yL) on a rope
    of length ``l(t)`` (the hoist plan) below the trolley (xT, yT), small-angle linearisation
    of the spherical pendulum with a varying length,

        xL'' = ((g - l''(t)) / l(t)) (xT - xL) - (d/m) xL',   the same for y.

    This is the exact linearisation of the spherical pendulum on a rope of varying length:
    with ``xL - xT = l theta``, ``(l theta)'' = l'' theta + 2 l' theta' + l theta''`` and the
    angular equation ``l theta'' + 2 l' theta' + g theta = -xT''`` leave
    ``xL'' = -(g - l'') theta``: the Coriolis term cancels in the load's own coordinate.
    A linear time-varying model: ``schedule`` gives ``A(t), B(t)``; the nominal ``A, B`` are
    those of the shortest rope (the fastest pendulum)."""
    d = damping / mass

    def matrices(t: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        lv, _, la = plan.derivatives(np.asarray(t, dtype=float), 3)
        w2 = (gravity - la) / lv
        n = len(w2)
        A = np.zeros((n, 4, 4))
        B = np.zeros((n, 4, 2))
        A[:, 0, 1] = A[:, 2, 3] = 1.0
        A[:, 1, 0] = A[:, 3, 2] = -w2
        A[:, 1, 1] = A[:, 3, 3] = -d
        B[:, 1, 0] = B[:, 3, 1] = w2
        return A, B

    An, _ = matrices(np.linspace(0.0, horizon, 2001))
    w2max = float(-An[:, 1, 0].min())
    base = crane2d(gravity / max(w2max, 1e-300), mass, damping, gravity)
    params = {"height": height, "mass": mass, "damping": damping, "gravity": gravity}
    return LinearModel(base.A, base.B, base.C, base.states, ("xT", "yT"), ("xL", "yL"), "crane3d",
                       params, matrices)


def crane3d_view(length: float, height: float, mass: float, damping: float = 0.0,
                 gravity: float = 9.81) -> LinearModel:
    """The crane3d model as the writers see it: inputs (xT, yT, l), states (xL, vxL, yL, vyL,
    zL), tracked outputs (xL, yL, zL); ``A, B`` the horizontal motion's at rope ``length``
    (zL = height - l is not a dynamic state: its row is zero).  Names and shapes only: the
    motion itself is solved with :func:`crane3d` (time-varying) and the hoist plan."""
    base = crane2d(length, mass, damping, gravity)
    A = np.zeros((5, 5))
    A[:4, :4] = base.A
    B = np.zeros((5, 3))
    B[:4, :2] = base.B
    C = np.zeros((3, 5))
    C[0, 0] = C[1, 2] = C[2, 4] = 1.0
    params = {"height": height, "mass": mass, "damping": damping, "gravity": gravity}
    return LinearModel(A, B, C, base.states + ("zL",), ("xT", "yT", "l"), ("xL", "yL", "zL"), "crane3d", params)


@dataclass(frozen=True)
class AugmentedLayout:
    """Where each signal sits in the augmented vector ``gamma`` (paper eq. 14).

    ``gamma = [x (p), lambda (p), u, u', ..., u^(2m-1) (q each)]`` where ``m`` is the
    highest penalised derivative order (m = 2 in the paper: u, u', u'', u''').
    """

    p: int
    q: int
    m: int

    @property
    def size(self) -> int:
        return 2 * self.p + 2 * self.m * self.q

    @property
    def x(self) -> slice:
        return slice(0, self.p)

    @property
    def lam(self) -> slice:
        return slice(self.p, 2 * self.p)

    def u(self, order: int = 0) -> slice:
        """Slice of the ``order``-th derivative of the input (0 <= order < 2m)."""
        if not 0 <= order < 2 * self.m:
            raise IndexError(order)
        start = 2 * self.p + order * self.q
        return slice(start, start + self.q)


def augmented_system(
    A: np.ndarray, B: np.ndarray, C: np.ndarray, mus: tuple[float, ...]
) -> tuple[np.ndarray, np.ndarray, AugmentedLayout]:
    """Euler-Lagrange system ``gamma' = M gamma + N xi`` of the tracking problem

        min 1/2 int |C x - xi|^2 + sum_j mu_j^2/2 int |u^(j)|^2,  x' = A x + B u,

    with ``mus = (mu1, mu2, ...)`` the weights of derivative orders 1, 2, ... (the paper:
    ``(mu1, mu2)``, eq. 12).  The highest weight must be positive.  Returns ``M (s, s)``,
    ``N (s, r)`` and the layout of ``gamma``.
    """
    A = np.asarray(A, dtype=float)
    B = np.asarray(B, dtype=float)
    C = np.asarray(C, dtype=float)
    p, q = B.shape
    r = C.shape[0]
    m = len(mus)
    if m < 1 or not mus[-1] > 0:
        raise IllPosedError(
            "the highest derivative weight must be positive (mu%d = %r): without it the "
            "optimal input is not unique" % (m, mus[-1] if mus else None)
        )
    lay = AugmentedLayout(p, q, m)
    s = lay.size
    M = np.zeros((s, s))
    N = np.zeros((s, r))
    M[lay.x, lay.x] = A
    M[lay.x, lay.u(0)] = B
    M[lay.lam, lay.x] = -C.T @ C
    M[lay.lam, lay.lam] = -A.T
    N[lay.lam, :] = C.T
    eye = np.eye(q)
    for k in range(2 * m - 1):
        M[lay.u(k), lay.u(k + 1)] = eye
    # Euler-Lagrange for u:  B^T lam + sum_j (-1)^j mu_j^2 u^(2j) = 0, solved for u^(2m).
    top = lay.u(2 * m - 1)
    sign = (-1) ** m
    scale = 1.0 / mus[-1] ** 2
    M[top, lay.lam] = -sign * scale * B.T
    for j in range(1, m):
        mu = mus[j - 1]
        if mu:
            M[top, lay.u(2 * j)] = -sign * scale * (-1) ** j * mu**2 * eye
    return M, N, lay


def rest_state(model: LinearModel, y: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Equilibrium ``(x, u)`` with ``A x + B u = 0`` and ``C x = y``.

    Where the equilibrium is not unique (more inputs than outputs), the minimum-norm one;
    where none exists, :class:`IllPosedError`.
    """
    p, q, r = model.p, model.q, model.r
    K = np.block([[model.A, model.B], [model.C, np.zeros((r, q))]])
    rhs = np.concatenate([np.zeros(p), np.asarray(y, dtype=float)])
    sol, *_ = np.linalg.lstsq(K, rhs, rcond=None)
    scale = max(1.0, float(np.abs(rhs).max()))
    if np.abs(K @ sol - rhs).max() > 1e-9 * scale:
        raise IllPosedError(
            f"the tracked outputs cannot be held at rest at {np.asarray(y).tolist()}: "
            "no equilibrium A x + B u = 0 with C x = waypoint"
        )
    return sol[:p], sol[p:]


def uncontrollable_outputs(model: LinearModel, tol: float = 1e-9) -> tuple[list[str], int]:
    """The tracked outputs the inputs cannot move, and the rank of the output-controllable part.

    The controllable subspace is spanned by ``B, A B, A^2 B, ...``; it is built with
    orthonormal bases (block Arnoldi, ``A`` scaled to unit norm: only directions matter), so
    a stiff model (``k = 1e6 N/m``) does not swamp the rank decision.  Returns the names of
    the outputs ``y_i`` with ``e_i^T C Q = 0`` (Q: basis of the subspace) and
    ``rank(C Q)``: below ``r`` the outputs cannot follow every path even where each one
    alone can move.
    """
    A, B, C = model.A, model.B, model.C
    p = model.p
    an = max(float(np.abs(A).max()), 1e-300)
    As = A / an
    Q = np.zeros((p, 0))
    V = B / max(float(np.linalg.norm(B)), 1e-300)
    for _ in range(p):
        V = V - Q @ (Q.T @ V)
        V = V - Q @ (Q.T @ V)  # twice is enough (Kahan)
        if V.size == 0:
            break
        U, s, _ = np.linalg.svd(V, full_matrices=False)
        keep = s > tol * max(1.0, float(s.max()) if s.size else 1.0)
        if not np.any(keep):
            break
        Q = np.hstack([Q, U[:, keep]])
        if Q.shape[1] >= p:
            break
        V = As @ U[:, keep]
    CQ = C @ Q
    cn = np.linalg.norm(C, axis=1)
    dead = [name for i, name in enumerate(model.outputs) if np.linalg.norm(CQ[i]) <= tol * max(cn[i], 1e-300)]
    if CQ.size:
        s = np.linalg.svd(CQ / np.maximum(cn, 1e-300)[:, None], compute_uv=False)
        rank = int(np.sum(s > tol * max(1.0, float(s.max()))))
    else:
        rank = 0
    return dead, rank


def grid_refinement(A: np.ndarray, B: np.ndarray, C: np.ndarray, mus: tuple[float, ...], dt: float) -> int:
    """How many times finer than ``dt`` the grid must be to resolve the optimal motion: the
    eigenvalues ``lambda`` of the Euler-Lagrange system (``M`` of :func:`augmented_system`) are
    its exponents, and the stencils follow ``exp(lambda t)`` only up to
    ``|lambda| dt <= LAMBDA_DT_MAX``.  Small weights on a slow machine (or a fast mode on a
    coarse grid) need more; 1 for every case of the industrial suite."""
    M, _, _ = augmented_system(A, B, C, mus)
    try:
        lam = float(np.abs(np.linalg.eigvals(M)).max()) if M.size else 0.0
    except (np.linalg.LinAlgError, ValueError):  # non-finite entries
        lam = math.inf
    ratio = lam * dt / LAMBDA_DT_MAX
    if not math.isfinite(ratio) or ratio > 1e9:
        return 10**9  # beyond any refinement
    return max(1, math.ceil(ratio - 1e-9))


def independent_parts(model: LinearModel, t: np.ndarray | None = None) -> list[tuple[np.ndarray, np.ndarray, np.ndarray]]:
    """The model split into parts that share no signal: ``[(states, inputs, outputs)]`` index
    arrays, one per connected component of the graph whose edges are the nonzero entries of
    ``A`` (state-state), ``B`` (state-input) and ``C`` (output-state); for a time-varying
    model, of ``A(t), B(t)`` at any of the times ``t``.

    The tracking cost is a sum over outputs and over inputs (the weights ``mu_j`` multiply
    each input's own derivatives), so the optimal tracking problem of such a model is the
    independent problems of its parts, exactly: a two-axis crane is two one-axis cranes.
    One part (the whole model) where a part would have no input or no tracked output
    (those are refused or decided by the whole-model checks)."""
    p, q, r = model.p, model.q, model.r
    whole = [(np.arange(p), np.arange(q), np.arange(r))]
    if p + q + r == 0:
        return whole
    A, B = np.abs(model.A), np.abs(model.B)
    if model.schedule is not None and t is not None and len(t):
        t = np.asarray(t, dtype=float)
        A, B = A.copy(), B.copy()
        for lo in range(0, len(t), 65536):  # bounded temporaries for long grids
            At, Bt = model.schedule(t[lo:lo + 65536])
            A = np.maximum(A, np.abs(At).max(axis=0))
            B = np.maximum(B, np.abs(Bt).max(axis=0))
    parent = list(range(p + q + r))  # nodes: states 0..p-1, inputs p..p+q-1, outputs p+q..

    def find(a: int) -> int:
        while parent[a] != a:
            parent[a] = parent[parent[a]]
            a = parent[a]
        return a

    def join(a: int, b: int) -> None:
        ra, rb = find(a), find(b)
        if ra != rb:
            parent[max(ra, rb)] = min(ra, rb)

    for i, j in zip(*np.nonzero(A)):
        join(int(i), int(j))
    for i, j in zip(*np.nonzero(B)):
        join(int(i), p + int(j))
    for o, i in zip(*np.nonzero(model.C)):
        join(p + q + int(o), int(i))
    roots = sorted({find(a) for a in range(p + q + r)})
    if len(roots) < 2:
        return whole
    labels = np.array([find(a) for a in range(p + q + r)])
    parts = []
    for root in roots:
        idx = np.nonzero(labels == root)[0]
        s, i, o = idx[idx < p], idx[(idx >= p) & (idx < p + q)] - p, idx[idx >= p + q] - p - q
        if not len(i) or not len(o):
            return whole
        parts.append((s, i, o))
    return parts


def sub_model(model: LinearModel, states: np.ndarray, inputs: np.ndarray, outputs: np.ndarray) -> LinearModel:
    """The model restricted to a part of :func:`independent_parts` (its schedule too)."""
    s, i, o = (np.asarray(v, dtype=int) for v in (states, inputs, outputs))
    schedule = None
    if model.schedule is not None:
        full = model.schedule

        def schedule(t: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
            At, Bt = full(t)
            return At[:, s][:, :, s], Bt[:, s][:, :, i]

    return LinearModel(model.A[np.ix_(s, s)], model.B[np.ix_(s, i)], model.C[np.ix_(o, s)],
                       tuple(model.states[k] for k in s), tuple(model.inputs[k] for k in i),
                       tuple(model.outputs[k] for k in o), model.kind, dict(model.params), schedule)
