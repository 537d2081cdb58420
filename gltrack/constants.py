"""Every shared constant, tolerance and name of the vocabulary, in one place.

Constants that belong to one algorithm only (chunk sizes of the banded solver, the QP's
margin) live with it; what two modules must agree on lives here.
"""

from __future__ import annotations

__all__ = [
    "QUANTITIES", "LIMIT_REL_TOL", "SOLVERS", "DEFAULT_SUPPORT", "MAX_SUPPORT",
    "RESIDUAL_TOLERANCE", "BOUNDARY_TOLERANCE", "LAMBDA_DT_MAX", "MAX_GRID_REFINEMENT",
    "DISCRETISATION_TOLERANCE", "ERROR_ESTIMATE_MAX_N",
    "DEFAULT_TAU_RANGE", "TAU_TOL", "TAU_GRID_RATIO", "TAU_COARSE_RATIO", "TAU_COARSE_ABOVE",
    "TAU_VALLEY_BELOW", "DEFAULT_TRACKING_TOLERANCE", "AUTO_MAX_REFINEMENT",
    "DEFAULT_MEMORY_BUDGET", "MEMORY_BUDGET_ENV", "BANDED_STORE_ENV", "STAGE_PREFIX",
    "COMMAND_LINE", "EXPORT_FORMATS", "CARTESIAN_FORMATS", "UR_PERIOD", "MAX_STREAM_SAMPLES",
    "SHAPERS", "SIMULATORS", "BLAS_THREADS", "SOLVE_THREADS",
]

#: limited quantity -> derivative order of the input it bounds (written as u_vel, u_acc, ...)
QUANTITIES = {"velocity": 1, "acceleration": 2, "jerk": 3}
#: a limit holds when ``peak <= limit * (1 + LIMIT_REL_TOL)`` (the written float format)
LIMIT_REL_TOL = 1e-9

#: solver methods of the GLS system; the first is the default
SOLVERS = ("banded", "sparse")
#: stencil support length of the differentiation matrices (odd)
DEFAULT_SUPPORT = 7
#: the longest stencil the a posteriori error estimate uses
MAX_SUPPORT = 15
#: the largest |lambda| * dt (lambda: eigenvalues of the Euler-Lagrange system) the solve
#: grid resolves; a coarser grid is refined internally (polynomial stencils cannot follow
#: exp(lambda t) faster than that: measured, a 27 m crane with mu2 = 2e-5 s^2 solved at
#: |lambda| dt = 4.5 gave spurious modes of 1e2..1e57 m with perfect residuals)
LAMBDA_DT_MAX = 1.0
#: at most this internal refinement; beyond it the weights are refused as too small for dt
MAX_GRID_REFINEMENT = 16

#: backward error or relative equation residual above which a solution is refused (exit 3);
#: a backward-stable solve reaches ~1e-16, so this catches only a solve that went wrong
RESIDUAL_TOLERANCE = 1e-7
#: boundary conditions must hold to this, relative to the size of the signals
BOUNDARY_TOLERANCE = 1e-9
#: refuse setpoints whose discretisation error estimate exceeds this fraction of the motion
DISCRETISATION_TOLERANCE = 1e-3
#: above this many samples the estimate runs only when the spec asks (error_estimate: true)
ERROR_ESTIMATE_MAX_N = 200_000

#: default search range of the time constant tau (s) of ``weights: auto`` (mu1 = ratio tau,
#: mu2 = tau**2): a 1 ms stage to a 30 s boom
DEFAULT_TAU_RANGE = (1e-4, 30.0)
#: the ``weights: auto`` bisection stops when hi / lo <= 1 + TAU_TOL
TAU_TOL = 0.01
#: spacing of the ``weights: auto`` scan (peaks are not monotonic in tau; measured in
#: bench/auto_grid.py: at 1.1 a grid scan misses a feasible tau > 5 % smaller on 0.2-2.5 % of
#: random limits, at 1.2 on 3-4.5 %, at 1.5 on 4-7 %)
TAU_GRID_RATIO = 1.1
#: ... and where every limit is exceeded TAU_COARSE_ABOVE-fold (tau far below dt), this spacing
TAU_COARSE_RATIO = 1.5
TAU_COARSE_ABOVE = 1e3
#: a scan valley (a grid point below both neighbours) whose worst limit ratio is under this
#: is searched for a feasible island by golden section
TAU_VALLEY_BELOW = 3.0
#: ``weights: auto`` skips (as refused, at the cost of one eigenvalue computation) a tau whose
#: optimal motion needs a grid more than this many times finer than dt; a smaller bound would
#: miss feasible tau (measured: a 0.3 m crane at 10 ms is feasible at tau = 0.0039 s, which
#: needs 3x)
AUTO_MAX_REFINEMENT = MAX_GRID_REFINEMENT
#: default tracking tolerance of ``weights: auto``: this fraction of the largest waypoint extent
#: (corner-cutting within it is tracking; a boom that moves 4 m of a 24 m path is not)
DEFAULT_TRACKING_TOLERANCE = 0.2

#: refuse grids that would need more memory than this (bytes), before allocating
DEFAULT_MEMORY_BUDGET = 8 * 1024**3
#: environment variable overriding the budget (``compile --memory-budget`` overrides both)
MEMORY_BUDGET_ENV = "GLTRACK_MEMORY_BUDGET"
#: BLAS threads of one compile (set by the compiler with threadpoolctl, not left to the
#: environment): the banded solve is a sequence of small LAPACK calls (band ~ 30-100) where
#: a second thread only adds synchronisation; measured 0.66x the time of two threads at
#: n = 40 000, 20x at n = 703 with the support-9 error estimate on a loaded 2-core machine.
#: ``--jobs N`` runs N processes of one thread each.
BLAS_THREADS = 1
#: threads of one compile's banded solve: a long system is eliminated from both ends at once
#: (:class:`gltrack.gls.banded.TwoSided`), its halves in two threads of one BLAS thread each
#: (the LAPACK calls release the GIL).  ``--jobs N`` workers use one each, so N processes
#: never run more than N threads of numerical work.
SOLVE_THREADS = 2
#: environment variable: MiB of banded factors kept before chunks are recomputed
BANDED_STORE_ENV = "GLTRACK_BANDED_STORE_MB"

#: prefix of the hidden staging folders next to ``OUT/<name>``
STAGE_PREFIX = ".gltrack-"
#: the "file" named by errors in command-line arguments
COMMAND_LINE = "<command line>"

#: export formats (``export.formats``); csv and json are always written
EXPORT_FORMATS = ("csv", "json", "cam", "ros2", "urscript")
#: export formats that need the position axes as Cartesian coordinates
CARTESIAN_FORMATS = ("urscript",)
#: UR controller cycle (s): servoj's t must be a multiple of it
UR_PERIOD = {"e-series": 0.002, "cb3": 0.008}
#: a controller stream longer than this is refused (memory, and no controller takes it)
MAX_STREAM_SAMPLES = 20_000_000

#: input shapers of the ``gltrack verify --baseline`` comparison
SHAPERS = ("zv", "zvd")
#: simulators of ``gltrack verify``
SIMULATORS = ("linear", "spherical", "mujoco")

#: ``robust.residual`` is verified on a dense grid over the parameter ranges: each interval
#: between neighbouring scenarios cut in this many ...
ROBUST_DENSE_PER_INTERVAL = 12
#: the residual bound is imposed from the start at the scenario grid refined this many times
#: (its new points: quarters between neighbours); the exchange adds what the dense grid finds
ROBUST_CHECK_REFINE = 4
#: ... fewer for several parameters, the grid product at most this many points
ROBUST_DENSE_MAX = 2000
#: exchange rounds (dense-grid violators added as constraints, solved again) before a robust
#: program that cannot keep its residual bound over the range is refused
ROBUST_EXCHANGE_ROUNDS = 4
#: relative excess of the residual bound over ``robust.residual`` that counts as a violation
#: (the solver meets the imposed cones to about 1e-9)
ROBUST_EXCHANGE_TOL = 1e-6
#: ... and at a point that is already a constraint, the excess accepted as the solver's
#: accuracy (an interior point method that ends AlmostSolved meets the cones to about 1e-5)
ROBUST_ACCURACY = 1e-4
#: the dense grid's peaks of the residual bound within this fraction of ``robust.residual``
#: are refined between the grid points (the vertex of a parabola), at most this many
ROBUST_REFINE_NEAR = 0.02
ROBUST_REFINE_MAX = 50
#: ``objective: worst``: a scenario outside the active set whose tracking cost exceeds the
#: worst of the active ones by more than this (relative) joins it
ROBUST_WORST_TOL = 1e-7
#: ... plus this fraction of the path's largest extent: the end states are known to the
#: solver's precision of the motion (measured: 2e-8 m on a 0.32 m path), which matters for
#: bounds of a fraction of a millimetre
ROBUST_MOTION_TOL = 1e-6
