"""The Global Least Squares solve: problem types, discretisation, methods and the driver.

========================= ==========================================================
module                    what it holds
========================= ==========================================================
:mod:`.problem`           :class:`TrackingProblem` (in) and :class:`Solution` (out)
:mod:`.discretise`        stencils, derivative matrices, rest conditions, kink corrections
:mod:`.sparse`            the system assembled with scipy.sparse, factored by SuperLU
:mod:`.banded`            the same system as a band, factored in O(n) (the default)
:mod:`.driver`            :data:`METHODS`, :func:`solve`, the acceptance checks
========================= ==========================================================

The package imports nothing itself: the spec layer builds a :class:`~.problem.TrackingProblem`
without loading the solvers (``gltrack check`` never imports them).
"""
