"""Models made of parts that share no signal are solved part by part (issue 13): the parts
found, and the part-by-part solution against the coupled solve of the whole system."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from support.systems import random_stable_system

from gltrack.core.model import LinearModel, crane2d, independent_parts, sub_model
from gltrack.core.reference import sample_path
from gltrack.gls.driver import solve
from gltrack.gls.problem import TrackingProblem
from gltrack.spec.build import load_spec

DATA = Path(__file__).resolve().parents[1] / "data"


def block_model(seed: int) -> tuple[LinearModel, list[set]]:
    """Two random stable systems (3 states/1 input/1 output and 2/2/2) interleaved by a random
    permutation of the states, inputs and outputs; returns the model and its true parts."""
    A1, B1, C1 = random_stable_system(seed, 3, 1)
    A2, B2, C2 = random_stable_system(seed + 100, 2, 2)
    A = np.block([[A1, np.zeros((3, 2))], [np.zeros((2, 3)), A2]])
    B = np.block([[B1, np.zeros((3, 2))], [np.zeros((2, 1)), B2]])
    C = np.block([[C1, np.zeros((1, 2))], [np.zeros((2, 3)), C2]])
    rng = np.random.default_rng(seed)
    ps, pi, po = rng.permutation(5), rng.permutation(3), rng.permutation(3)
    A, B, C = A[np.ix_(ps, ps)], B[np.ix_(ps, pi)], C[np.ix_(po, ps)]
    inv = [np.argsort(v) for v in (ps, pi, po)]  # new index of each old one
    truth = [
        {("s", int(inv[0][k])) for k in range(3)} | {("i", int(inv[1][0]))} | {("o", int(inv[2][0]))},
        {("s", int(inv[0][k])) for k in (3, 4)} | {("i", int(inv[1][k])) for k in (1, 2)}
        | {("o", int(inv[2][k])) for k in (1, 2)},
    ]
    model = LinearModel(A, B, C, tuple(f"x{k}" for k in range(5)), tuple(f"u{k}" for k in range(3)),
                        tuple(f"y{k}" for k in range(3)))
    return model, truth


def as_sets(parts) -> list[set]:
    return [{("s", int(k)) for k in s} | {("i", int(k)) for k in i} | {("o", int(k)) for k in o}
            for s, i, o in parts]


@pytest.mark.parametrize("seed", range(3))
def test_parts_of_an_interleaved_block_model(seed):
    model, truth = block_model(seed)
    found = as_sets(independent_parts(model))
    assert sorted(map(sorted, found)) == sorted(map(sorted, truth))


def test_coupled_models_are_one_part():
    A, B, C = random_stable_system(1, 4, 2)
    model = LinearModel(A, B, C, ("a", "b", "c", "d"), ("u", "v"), ("y", "z"))
    assert len(independent_parts(model)) == 1
    assert [len(v) for v in independent_parts(crane2d(1.0, 1.0))[0]] == [2, 1, 1]
    # a part with an input and states but no tracked output: the whole model is kept together
    A = np.diag([-1.0, -2.0])
    lone = LinearModel(A, np.eye(2), np.array([[1.0, 0.0]]), ("a", "b"), ("u", "v"), ("y",))
    assert len(independent_parts(lone)) == 1


def test_sub_model_restricts_every_matrix():
    model, _ = block_model(0)
    s, i, o = independent_parts(model)[0]
    sub = sub_model(model, s, i, o)
    assert np.array_equal(sub.A, model.A[np.ix_(s, s)]) and np.array_equal(sub.B, model.B[np.ix_(s, i)])
    assert np.array_equal(sub.C, model.C[np.ix_(o, s)]) and sub.inputs == tuple(model.inputs[k] for k in i)


def assert_same(a, b, tol):
    for name in ("x", "lam", "u"):
        va, vb = getattr(a, name), getattr(b, name)
        assert np.abs(va - vb).max() <= tol * max(np.abs(vb).max(), 1e-300), name
    for k, (da, db) in enumerate(zip(a.du[:3], b.du[:3])):  # higher ones amplify roundoff as dt^-k
        assert np.abs(da - db).max() <= tol * max(np.abs(db).max(), 1e-300), f"u^({k})"


@pytest.mark.parametrize("method", ["banded", "sparse"])
def test_part_by_part_equals_the_coupled_solve_crane(method):
    ref = sample_path([[0, 0], [0.3, 0], [0.32, 0.16], [0.02, 0.16], [0, 0]], [0.25, 0.2, 0.25, 0.2], (1.5, 1.5), 0.01)
    prob = TrackingProblem(crane2d(1.316, 0.419), ref, (0.5e-3, 0.5e-3))
    split, whole = solve(prob, method), solve(prob, method, split=False)
    assert split.residuals["independent_parts"] == 2 and "independent_parts" not in whole.residuals
    assert_same(split, whole, 1e-9)


@pytest.mark.parametrize("seed", range(3))
def test_part_by_part_equals_the_coupled_solve_random(seed):
    model, _ = block_model(seed)
    rng = np.random.default_rng(seed)
    wp = np.vstack([np.zeros(3), rng.uniform(-1, 1, (3, 3))])
    prob = TrackingProblem(model, sample_path(wp, [0.5] * 3, (1.0, 1.0), 0.01), (0.02, 0.02))
    whole = solve(prob, split=False)
    # random systems can be ill-conditioned (1e10 here): agreement to roundoff times the condition
    assert_same(solve(prob), whole, max(1e-9, 1e-14 * whole.residuals["condition_estimate"]))


def test_part_by_part_equals_the_coupled_solve_time_varying():
    """crane3d: the horizontal motion is a time-varying model whose axes share the rope length
    (a schedule, not a signal): two parts, as the coupled solve."""
    problem = load_spec(DATA / "crane3d-hoist.yaml").problem
    assert problem.model.time_varying
    split, whole = solve(problem), solve(problem, split=False)
    assert split.residuals["independent_parts"] == 2
    assert_same(split, whole, 1e-8)
