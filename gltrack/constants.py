"""Every shared constant, tolerance and name of the vocabulary, in one place.

Constants that belong to one algorithm only (chunk sizes of the banded solver, the QP's
margin) live with it; what two modules must agree on lives here.
"""

from __future__ import annotations

__all__ = [
    "QUANTITIES", "LIMIT_REL_TOL", "SOLVERS", "DEFAULT_SUPPORT", "MAX_SUPPORT",
    "RESIDUAL_TOLERANCE", "INPUT_RESIDUAL_TOLERANCE", "BOUNDARY_TOLERANCE",
    "DISCRETISATION_TOLERANCE", "ERROR_ESTIMATE_MAX_N", "DEFAULT_MU_RANGE", "MU_TOL",
    "DEFAULT_MEMORY_BUDGET", "MEMORY_BUDGET_ENV", "BANDED_STORE_ENV", "STAGE_PREFIX",
    "COMMAND_LINE", "EXPORT_FORMATS", "CARTESIAN_FORMATS", "UR_PERIOD", "MAX_STREAM_SAMPLES",
    "SHAPERS", "SIMULATORS", "BLAS_THREADS",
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

#: relative equation residual above which a solution is refused (exit 3)
RESIDUAL_TOLERANCE = 1e-7
#: the same for the input equation (its terms cancel over many orders of magnitude)
INPUT_RESIDUAL_TOLERANCE = 1e-5
#: boundary conditions must hold to this, relative to the size of the signals
BOUNDARY_TOLERANCE = 1e-9
#: refuse setpoints whose discretisation error estimate exceeds this fraction of the motion
DISCRETISATION_TOLERANCE = 1e-3
#: above this many samples the estimate runs only when the spec asks (error_estimate: true)
ERROR_ESTIMATE_MAX_N = 200_000

#: default search range of mu for ``weights: auto``
DEFAULT_MU_RANGE = (1e-6, 10.0)
#: the ``weights: auto`` search stops when hi / lo <= 1 + MU_TOL
MU_TOL = 0.01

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
