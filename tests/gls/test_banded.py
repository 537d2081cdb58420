"""The structure-exploiting banded solver against the generic sparse one.

Both solve the same discrete system (``gltrack.gls.assemble``), so their setpoints agree to
rounding; the banded one must also stay accurate for long paths and refuse singular ones.
"""

from __future__ import annotations

import numpy as np
import pytest
import scipy.sparse as sp

from gltrack.core.model import LinearModel, crane2d
from gltrack.core.reference import sample_path
from gltrack.errors import IllPosedError
from gltrack.gls import banded
from gltrack.gls.driver import METHODS, solve
from gltrack.gls.problem import TrackingProblem
from gltrack.gls.sparse import assemble, solve_sparse

WAYPOINTS = [[0, 0], [0.30, 0], [0.32, 0.16], [0.02, 0.16], [0, 0]]
SPEEDS = [0.25, 0.2, 0.25, 0.2]
TOL = 1e-8


def paper(support=7, mus=(0.5e-3, 0.5e-3), damping=0.0, dt=0.01, repeat=1):
    wp = [WAYPOINTS[0]] + [p for _ in range(repeat) for p in WAYPOINTS[1:]]
    ref = sample_path(wp, SPEEDS * repeat, (1.5, 1.5), dt)
    return TrackingProblem(crane2d(1.316, 0.419, damping), ref, tuple(mus), support)


def rel(a, b):
    return float(np.abs(a - b).max() / max(np.abs(b).max(), 1e-300))


def assert_agree(problem, tol=TOL):
    zb, info = banded.solve_banded(problem)
    zs, _ = solve_sparse(problem)
    p, q = problem.model.p, problem.model.q
    w = 2 * p + q
    Zb, Zs = zb.reshape(-1, w), zs.reshape(-1, w)
    assert rel(Zb[:, 2 * p:], Zs[:, 2 * p:]) < tol, "u"
    assert rel(Zb[:, :p], Zs[:, :p]) < tol, "x"
    assert info["backward_error"] < 1e-15
    return zb, info


def test_registered_and_default():
    assert "banded" in METHODS and "sparse" in METHODS
    sol = solve(paper())
    assert sol.method == "banded"
    assert sol.residuals["dynamics_rel"] < 1e-10
    assert sol.residuals["boundary_max"] < 1e-12


def test_paper_crane_agrees():
    assert_agree(paper())


def test_damped_crane_agrees():
    assert_agree(paper(damping=0.8))


@pytest.mark.parametrize("support", [5, 7, 9])
def test_supports_agree(support):
    assert_agree(paper(support=support))


def square_reference(problem):
    """An independent generic solve of the same system: SuperLU of the square scaled
    [G; E] from ``assemble`` (no augmented system, so no squared condition number)."""
    import scipy.sparse.linalg as spla

    sysm = assemble(problem)
    S = sp.diags(sysm.col_scale)
    E = sysm.E @ S
    en = sp.linalg.norm(E, axis=1)
    K = sp.vstack([sysm.G @ S, sp.diags(1 / en) @ E]).tocsc()
    y = spla.splu(K).solve(np.concatenate([sysm.h, sysm.e / en]))
    return sysm.col_scale * y


@pytest.mark.parametrize("support", [7, 9])
def test_mu3_agrees(support):
    """m = 3 (D_6 on a 7- or 9-point stencil): cond ~1e8.  Checked against the sparse path
    and against an independent square sparse LU of the same system."""
    prob = paper(support=support, mus=(0.5e-3, 0.5e-3, 1e-4))
    zb, _ = assert_agree(prob)
    zr = square_reference(prob)
    Zb, Zr = zb.reshape(-1, 10), zr.reshape(-1, 10)
    assert rel(Zb[:, 8:], Zr[:, 8:]) < TOL and rel(Zb[:, :4], Zr[:, :4]) < TOL


def test_chunked_path_agrees():
    """A path long enough for several chunks (and the chunk-to-chunk hand-over)."""
    _, info = assert_agree(paper(repeat=6))
    assert info["chunks"] >= 3


def test_recomputed_chunks_agree(monkeypatch):
    """With no room to keep the factors, the back substitution refactors the chunks from
    their checkpoints: the result must be the same to rounding."""
    prob = paper(repeat=8)
    monkeypatch.setattr(banded, "FACTOR_BUDGET", 0)  # the factor-and-solve sweep
    z_keep, info_keep = banded.solve_banded(prob)
    monkeypatch.setattr(banded, "STORE_BUDGET", 0)
    monkeypatch.setattr(banded, "CHUNK_SAMPLES", 512)
    z_re, info_re = banded.solve_banded(prob)
    assert info_re["recomputed_chunks"] >= 2
    assert rel(z_re, z_keep) < 1e-10


def test_partial_budget_keeps_the_last_factors(monkeypatch):
    """A budget for some of the factors: the earliest kept ones are dropped as later ones
    come in, the dropped ones are refactored, and the solution is the same bits (the same
    factorisations, and the stored factors lose only superdiagonals that are exactly zero)."""
    prob = paper(repeat=24)
    monkeypatch.setattr(banded, "FACTOR_BUDGET", 0)  # the factor-and-solve sweep
    monkeypatch.setattr(banded, "CHUNK_SAMPLES", 512)  # factors of ~1.6 MB
    monkeypatch.setattr(banded, "POOL_BYTES", 0)
    z_keep, info_keep = banded.solve_banded(prob)
    assert info_keep["recomputed_chunks"] == 0
    n_mid = info_keep["chunks"] - 2
    monkeypatch.setattr(banded, "STORE_BUDGET", 3 * 2**20)  # a few of the ~1.6 MB factors
    z_re, info_re = banded.solve_banded(prob)
    assert 0 < info_re["recomputed_chunks"] < n_mid
    assert np.array_equal(z_re, z_keep)


def random_problem(seed):
    """A random stable LTI system: q = r inputs and outputs, p = q or 2q states, A shifted
    so that its eigenvalues have real parts <= -0.3; random B, C, weights and stencil."""
    rng = np.random.default_rng(seed)
    q = int(rng.integers(1, 3))
    r = q  # r <= q: the rest state exists
    p = int(rng.choice([q, 2 * q]))
    A = rng.standard_normal((p, p))
    A -= (np.linalg.eigvals(A).real.max() + 0.3 + rng.random()) * np.eye(p)
    B = rng.standard_normal((p, q))
    C = rng.standard_normal((r, p))
    model = LinearModel(A, B, C, tuple(f"x{i}" for i in range(p)), tuple(f"u{i}" for i in range(q)),
                        tuple(f"y{i}" for i in range(r)))
    wp = np.vstack([np.zeros(r), rng.uniform(-0.3, 0.3, (3, r)), np.zeros(r)])
    ref = sample_path(wp, rng.uniform(0.15, 0.3, 4), (0.8, 0.8), 0.01)
    mus = (10 ** rng.uniform(-4, -3), 10 ** rng.uniform(-4, -3))
    return TrackingProblem(model, ref, mus, int(rng.choice([5, 7, 9])))


@pytest.mark.parametrize("seed", range(8))
def test_random_stable_systems_agree(seed):
    assert_agree(random_problem(seed))


@pytest.mark.slow
def test_same_system_as_assemble():
    """Row by row, the banded system is the scaled [G; E] of ``assemble``."""
    prob = paper(support=7, dt=0.02)
    sysm = banded.banded_system(prob)
    ref = assemble(prob)
    n, w = sysm.n, sysm.w
    S = sp.diags(ref.col_scale)
    G = (ref.G @ S).toarray()
    E = (ref.E @ S).toarray()
    E /= np.linalg.norm(E, axis=1)[:, None]
    K_ref = np.vstack([G, E])
    K = np.column_stack([sysm.matvec(e) for e in np.eye(n * w)])
    assert np.allclose(sysm.col_scale, ref.col_scale[:w], rtol=1e-14)
    # the same rows in another order: equal Gram matrices and equal sorted row signatures
    assert np.abs(K.T @ K - K_ref.T @ K_ref).max() < 1e-12
    idx = np.arange(n * w)
    sig = lambda M: np.sort(M @ np.sin(idx) + 1e3 * np.abs(M).sum(axis=1))  # noqa: E731
    assert np.abs(sig(K) - sig(K_ref)).max() < 1e-9


@pytest.mark.slow
def test_long_path_residuals():
    """n ~ 10^5: accuracy must not degrade with the length."""
    prob = paper(repeat=248)
    assert prob.reference.n > 99_000
    z, info = banded.solve_banded(prob)
    assert info["lsq_residual_rel"] < 1e-12
    sol = solve(prob)
    res = sol.residuals
    assert res["dynamics_rel"] < 1e-10 and res["costate_rel"] < 1e-9
    assert res["input_rel"] < 1e-8 and res["boundary_max"] < 1e-12
    # the repeated loops see the same solution away from the ends
    short = solve(paper(repeat=1))
    assert np.isfinite(sol.u).all() and np.abs(sol.u).max() < 2 * np.abs(short.u).max()


def singular_problem():
    """State b is decoupled from the input and from the output: its co-state is free."""
    A = np.array([[-1.0, 0.0], [0.0, 0.0]])
    B = np.array([[1.0], [0.0]])
    C = np.array([[1.0, 0.0]])
    model = LinearModel(A, B, C, ("a", "b"), ("u",), ("a",))
    ref = sample_path([[0.0], [0.3], [0.0]], [0.25, 0.25], (0.5, 0.5), 0.01)
    return TrackingProblem(model, ref, (0.01, 0.01))


@pytest.mark.parametrize("method", ["banded", "sparse"])
def test_singular_problem_is_ill_posed(method):
    with pytest.raises(IllPosedError):
        METHODS[method](singular_problem())
