"""The two-sided elimination of long systems (issue 13): the banded system eliminated from
both ends towards a small dense middle, the halves in two threads (LAPACK called without the
GIL, :mod:`gltrack.gls.lapack_nogil`).

Truth is the generic sparse solve of the same discrete system (``solve_sparse``: SuperLU of
the assembled KKT system, another method), on the paper's crane, seeded random systems and a
time-varying (hoisting) model; two threads and one give the same bits; the reversed system
is the same operator read backwards."""

from __future__ import annotations

import threading

import numpy as np
import pytest
from scipy.linalg import lapack

from gltrack.core.hoist import blend_plan
from gltrack.core.model import crane3d
from gltrack.core.reference import sample_path
from gltrack.gls import banded, lapack_nogil
from gltrack.gls.problem import TrackingProblem
from gltrack.gls.sparse import solve_sparse

from .test_banded import paper, random_problem, rel
from .test_ltv import DWELL, MASS, MUS, V, W


@pytest.fixture
def two_sided(monkeypatch):
    """Short systems take the two-sided path, in chunks of 64 samples (several per half)."""
    monkeypatch.setattr(banded, "TWO_SIDED_FROM", 0)
    monkeypatch.setattr(banded, "CHUNK_SAMPLES", 64)
    old = banded.set_threads(2)
    yield
    banded.set_threads(old)


def _agree(problem, tol=1e-8):
    sysm = banded.banded_system(problem)
    plan = banded._plan_for(sysm)
    assert isinstance(plan, banded.TwoSided) and len(plan.front) >= 2 and len(plan.back) >= 2
    zb, info = banded.solve_banded(problem)
    zs, _ = solve_sparse(problem)
    p = problem.model.p
    w = sysm.w
    Zb, Zs = zb.reshape(-1, w), zs.reshape(-1, w)
    assert rel(Zb[:, 2 * p:], Zs[:, 2 * p:]) < tol, "u"
    assert rel(Zb[:, :p], Zs[:, :p]) < tol, "x"
    assert info["backward_error"] < 1e-15
    assert info["backward_error_componentwise"] <= banded.REFINE_ABOVE * 10
    return zb, info


def test_paper_crane_two_sided_agrees_with_sparse(two_sided):
    _agree(paper(repeat=2))


@pytest.mark.parametrize("seed", range(6))
def test_random_systems_two_sided_agree_with_sparse(two_sided, seed):
    _agree(random_problem(seed))


def test_time_varying_two_sided_agrees_with_sparse(two_sided):
    """A crane hoisting while it travels: every sample has its own rows (``A(t)``, ``B(t)``)."""
    ref = sample_path(W, V, DWELL, 0.01)
    T = float(ref.t[-1])
    plan = blend_plan(np.array([1.0, 2.0, T - 1.0]), np.array([0.15, 0.15, -0.3]), 1.0, T, 0.5)
    _agree(TrackingProblem(crane3d(plan, T, 3.0, MASS), ref, MUS))


@pytest.mark.parametrize("budget", [None, 0])
def test_one_thread_and_two_give_the_same_bits(two_sided, monkeypatch, budget):
    """The halves share nothing, so running them concurrently changes no bit; with no
    factor budget (the sweep, chunks refactored from checkpoints) neither."""
    prob = paper(repeat=3)
    if budget is not None:
        monkeypatch.setattr(banded, "FACTOR_BUDGET", budget)
        monkeypatch.setattr(banded, "STORE_BUDGET", budget)
    z2, i2 = banded.solve_banded(prob)
    banded.set_threads(1)
    z1, i1 = banded.solve_banded(prob)
    assert np.array_equal(z1, z2)
    if budget == 0:
        assert i1["recomputed_chunks"] > 0


def test_two_sided_and_one_sided_agree(two_sided):
    """Two eliminations of one system, in other orders: the same solution to rounding, from
    the kept factors and from the sweep alike."""
    prob = paper(repeat=3)
    sysm = banded.banded_system(prob)
    one = banded._plan(sysm.n, sysm.w, sysm.bw, sysm.support)
    two = banded._plan_for(sysm)
    rng = np.random.default_rng(5)
    for f in (sysm.f, rng.normal(size=sysm.f.shape)):
        y1, _, _ = banded._pass(sysm, one, f, banded.STORE_BUDGET)
        y2, _, _ = banded._pass(sysm, two, f, banded.STORE_BUDGET)
        y3 = banded.Factors(sysm, two).solve(f)
        assert rel(y2, y1) < 1e-10 and rel(y3, y2) < 1e-12
        for y in (y2, y3):  # backward stable
            assert np.abs(sysm.matvec(y) - f).max() <= 1e-13 * sysm.norm_inf() * np.abs(y).max()


def test_reversed_system_is_the_same_operator_backwards():
    prob = paper(repeat=1)
    sysm = banded.banded_system(prob)
    rsys = sysm.reversed()
    y = np.random.default_rng(1).normal(size=sysm.n * sysm.w)
    assert np.allclose(rsys.matvec(y[::-1].copy()), sysm.matvec(y)[::-1], rtol=0, atol=1e-13)
    assert rsys.reversed() is rsys.reversed()  # kept
    back = rsys.reversed()
    assert np.array_equal(back.interior, sysm.interior) and np.array_equal(back.f, sysm.f)
    assert all(np.array_equal(back.special[k], sysm.special[k]) for k in sysm.special)
    assert rsys.norm_inf() == pytest.approx(sysm.norm_inf(), rel=1e-15)


def test_a_singular_system_is_refused_two_sided(two_sided):
    """A system with no solution is refused (zero pivot) on the two-sided path too."""
    prob = paper(repeat=2)
    sysm = banded.banded_system(prob)
    sysm.interior[:, :] = 0.0  # every interior row empty: singular
    sysm.__dict__.pop("_reversed", None)
    with pytest.raises(Exception, match="singular"):
        banded.solve_banded_system(sysm)


def _band(rng, n, kl, ku):
    ab = np.asfortranarray(rng.normal(size=(2 * kl + ku + 1, n)))
    ab[:kl] = 0.0
    return ab


@pytest.mark.parametrize("kl,ku", [(3, 5), (15, 30), (33, 30)])
def test_nogil_lapack_is_scipys(kl, ku):
    """The ctypes calls are the same LAPACK as scipy's f2py wrappers: the same bits."""
    rng = np.random.default_rng(kl)
    n = 700
    ab = _band(rng, n, kl, ku)
    lu_ref, piv_ref, info_ref = lapack.dgbtrf(ab.copy(order="F"), kl, ku)
    lu = ab.copy(order="F")
    piv, info = lapack_nogil.gbtrf(lu, kl, ku, n, n)
    assert info == info_ref == 0
    assert np.array_equal(lu, lu_ref) and np.array_equal(piv, piv_ref + 1)  # LAPACK's one-based pivots
    b = rng.normal(size=n)
    x_ref, _ = lapack.dgbtrs(lu_ref, kl, ku, b.copy(), piv_ref)
    x = lapack_nogil.gbtrs(lu, kl, ku, b.copy(), piv)
    assert np.array_equal(x, x_ref)
    # a column slice (leading dimension from the strides) and a rectangular factorisation
    wide = np.asfortranarray(np.hstack([ab, _band(rng, 50, kl, ku)]))
    lu2 = wide.copy(order="F")
    piv2, _ = lapack_nogil.gbtrf(lu2[:, :n], kl, ku, n, n)
    assert np.array_equal(lu2[:, :n], lu_ref) and np.array_equal(lu2[:, n:], wide[:, n:])


def test_nogil_lapack_releases_the_gil():
    """Another thread runs while a factorisation is in LAPACK (it could not, holding the GIL)."""
    if not lapack_nogil.AVAILABLE:
        pytest.skip("this scipy exports no LAPACK capsules")
    rng = np.random.default_rng(0)
    n, kl, ku = 100_000, 15, 30
    ab = _band(rng, n, kl, ku)
    ab[kl + ku] += 60.0  # diagonally dominant: no breakdown
    ticks = []
    done = threading.Event()

    def count():
        while not done.is_set():
            ticks.append(1)

    t = threading.Thread(target=count)
    t.start()
    try:
        before = len(ticks)
        lapack_nogil.gbtrf(ab, kl, ku, n, n)
        during = len(ticks) - before
    finally:
        done.set()
        t.join()
    assert during > 1000


def test_scipy_wrappers_stand_in_where_no_capsules(monkeypatch):
    """Without the capsules the f2py wrappers are used: the same factors and solutions, the
    pivots in LAPACK's convention all the same."""
    rng = np.random.default_rng(2)
    n, kl, ku = 300, 5, 10
    ab = _band(rng, n, kl, ku)
    b = rng.normal(size=n)
    lu1 = ab.copy(order="F")
    piv1, _ = lapack_nogil.gbtrf(lu1, kl, ku, n, n)
    x1 = lapack_nogil.gbtrs(lu1, kl, ku, b.copy(), piv1)
    monkeypatch.setattr(lapack_nogil, "AVAILABLE", False)
    lu2 = ab.copy(order="F")
    piv2, _ = lapack_nogil.gbtrf(lu2, kl, ku, n, n)
    x2 = lapack_nogil.gbtrs(lu2, kl, ku, b.copy(), piv2)
    assert np.array_equal(lu1, lu2) and np.array_equal(piv1, piv2) and np.array_equal(x1, x2)
