"""Fixtures shared across the layers.  Helpers live in :mod:`support` (``tests/support``, on
``sys.path`` through pytest's ``pythonpath`` option in pyproject.toml)."""

from __future__ import annotations

import pytest
from support.cli import invoke
from support.paper import PAPER_MUS, PAPER_SPEEDS, PAPER_WAYPOINTS
from support.verify import compile_to

from gltrack.core.model import crane2d
from gltrack.core.reference import sample_path
from gltrack.gls.driver import solve
from gltrack.gls.problem import TrackingProblem


@pytest.fixture(scope="session")
def paper_problem():
    ref = sample_path(PAPER_WAYPOINTS, PAPER_SPEEDS, (1.5, 1.5), 0.01)
    return TrackingProblem(crane2d(1.316, 0.419), ref, PAPER_MUS, 7)


@pytest.fixture(scope="session")
def paper_solution(paper_problem):
    return solve(paper_problem, "sparse")


@pytest.fixture(scope="session")
def verified(tmp_path_factory):
    """One full ``gltrack verify`` run (plots, baseline, sweep) on a short crane, shared by the
    checks of its files (verify.json, the plots, report.html); read them, never change them."""
    tmp = tmp_path_factory.mktemp("verified")
    folder = compile_to(tmp)
    result = invoke("verify", folder, "--baseline", "zv", "--sweep", "length=-5%:+5%:3", "--settle", "3", "--quiet")
    return folder, result.code
