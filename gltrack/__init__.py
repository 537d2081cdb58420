"""gltrack: a batch trajectory compiler for optimal path tracking (Global Least Squares).

The public API, for use from Python (the command line is :mod:`gltrack.cli`)::

    import gltrack
    compiled = gltrack.load_spec("specs/paper-crane.yaml")
    result = gltrack.compile_problem(compiled)      # solve, limits, metrics
    gltrack.write_outputs(result, compiled, "out")  # OUT/<name>/ as one atomic set

    # or the math directly: a model, a sampled path, the weights
    problem = gltrack.TrackingProblem(gltrack.crane2d(1.316, 0.419),
                                      gltrack.sample_path(waypoints, speeds, (1.5, 1.5), 0.01),
                                      (5e-4, 5e-4))
    solution = gltrack.solve(problem)

Names are loaded on first use, so ``import gltrack`` stays cheap.
"""

from __future__ import annotations

import importlib
from typing import TYPE_CHECKING, Any

from ._version import __version__

#: public name -> module that defines it
_EXPORTS = {
    "LinearModel": "gltrack.core.model",
    "crane2d": "gltrack.core.model",
    "augmented_system": "gltrack.core.model",
    "rest_state": "gltrack.core.model",
    "Reference": "gltrack.core.reference",
    "sample_path": "gltrack.core.reference",
    "differentiation_matrix": "gltrack.core.diffmat",
    "SetpointPath": "gltrack.core.hermite",
    "TrackingProblem": "gltrack.gls.problem",
    "Solution": "gltrack.gls.problem",
    "solve": "gltrack.gls.driver",
    "METHODS": "gltrack.gls.driver",
    "LimitCheck": "gltrack.limits.checks",
    "LimitSet": "gltrack.limits.checks",
    "limit_set": "gltrack.limits.checks",
    "limit_checks": "gltrack.limits.checks",
    "auto_weights": "gltrack.limits.auto",
    "solve_hard": "gltrack.limits.hard",
    "CompiledSpec": "gltrack.spec.build",
    "load_spec": "gltrack.spec.build",
    "parse_spec": "gltrack.spec.build",
    "json_schema": "gltrack.spec.schema",
    "CompileResult": "gltrack.compile.result",
    "compile_problem": "gltrack.compile.compiler",
    "write_outputs": "gltrack.compile.outputs",
    "load_output": "gltrack.io.outdir",
    "check_folder": "gltrack.verify.gate",
    "verify_output": "gltrack.verify.run",
    "ExitStatus": "gltrack.errors",
    "GltrackError": "gltrack.errors",
    "SpecError": "gltrack.errors",
    "OptionError": "gltrack.errors",
    "IllPosedError": "gltrack.errors",
    "SolveError": "gltrack.errors",
    "LimitUnattainable": "gltrack.errors",
    "OutputError": "gltrack.errors",
    "GateError": "gltrack.errors",
}

__all__ = ["__version__", *_EXPORTS]


def __getattr__(name: str) -> Any:
    module = _EXPORTS.get(name)
    if module is None:
        raise AttributeError(f"module 'gltrack' has no attribute {name!r}")
    value = getattr(importlib.import_module(module), name)
    globals()[name] = value
    return value


def __dir__() -> list[str]:
    return sorted(__all__)


if TYPE_CHECKING:  # for type checkers and editors: the same names, imported eagerly
    from .compile.compiler import compile_problem
    from .compile.outputs import write_outputs
    from .compile.result import CompileResult
    from .core.diffmat import differentiation_matrix
    from .core.hermite import SetpointPath
    from .core.model import LinearModel, augmented_system, crane2d, rest_state
    from .core.reference import Reference, sample_path
    from .errors import (
        ExitStatus,
        GateError,
        GltrackError,
        IllPosedError,
        LimitUnattainable,
        OptionError,
        OutputError,
        SolveError,
        SpecError,
    )
    from .gls.driver import METHODS, solve
    from .gls.problem import Solution, TrackingProblem
    from .io.outdir import load_output
    from .limits.auto import auto_weights
    from .limits.checks import LimitCheck, LimitSet, limit_checks, limit_set
    from .limits.hard import solve_hard
    from .spec.build import CompiledSpec, load_spec, parse_spec
    from .spec.schema import json_schema
    from .verify.gate import check_folder
    from .verify.run import verify_output
