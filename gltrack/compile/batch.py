"""One spec, start to end: load, compile, write; errors become a small picklable
:class:`Outcome` (what a worker process sends back).  The batch around it, with its
ordering of messages and its progress bar, is the CLI's (:mod:`gltrack.cli.batch`)."""

from __future__ import annotations

import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Callable

from ..constants import BLAS_THREADS, SOLVE_THREADS
from ..errors import ExitStatus, GltrackError
from ..io.memory import release_memory
from ..limits.checks import LimitCheck
from ..spec.build import load_spec
from .compiler import compile_problem
from .outputs import write_outputs

__all__ = ["Outcome", "compile_one", "violation_message"]


@dataclass
class BriefCompiled:
    name: str


@dataclass
class BriefResult:
    """What the summary table needs of a CompileResult (small, picklable)."""

    limits: list
    metrics: dict
    report: dict


@dataclass
class Outcome:
    path: str
    status: int
    messages: list[str] = field(default_factory=list)  # one-line stderr messages
    data: tuple | None = None  # (BriefCompiled, BriefResult, elapsed) when compiled
    warnings: list[str] = field(default_factory=list)  # one-line stderr warnings (the report's)

    @property
    def row(self) -> tuple:
        return (self.path, self.data, ExitStatus(self.status))


def _robust_brief(rb: dict) -> dict:
    """The summary line's part of report.json's robust block."""
    rng = rb.get("worst_residual_range")
    return {"params": dict(rb["params"]), "scenario_count": rb["scenario_count"], "objective": rb["objective"],
            "residual_limit": rb["residual_limit"],
            "worst_residual_range": None if rng is None else {k: rng[k] for k in ("residual", "params", "points",
                                                                                    "exchange_rounds")}}


def violation_message(path: str, c: LimitCheck) -> str:
    where = f" on the {c.cycle:g} s controller stream" if getattr(c, "cycle", 0.0) else ""
    return f"{path}: limit violated: {c.describe()}{where}"


#: programs from this many samples give the solve's freed memory back before writing
RELEASE_MEMORY_FROM = 100_000


def _quiet(stage: str) -> None:
    pass


def compile_one(path: str | Path, out: str | Path, solver: str | None, raise_errors: bool = False,
                memory_budget: int | None = None, progress: Callable[[str], None] | None = None,
                blas_threads: int | None = BLAS_THREADS, solve_threads: int = SOLVE_THREADS) -> Outcome:
    """Load, compile and write one spec; errors become an Outcome (unless ``raise_errors``).

    ``progress`` is called with each stage's name as it starts (``"reading"``, the stages of
    :func:`~gltrack.compile.compiler.compile_problem`, ``"writing"``)."""
    t0 = time.perf_counter()
    say = progress or _quiet
    try:
        say("reading")
        compiled = load_spec(path, solver=solver, memory_budget=memory_budget)
        result = compile_problem(compiled, say, blas_threads, solve_threads)
        if result.report.get("n", 0) >= RELEASE_MEMORY_FROM:
            release_memory()  # the solve's freed factors, before the files are made
        say("writing")
        write_outputs(result, compiled, Path(out))
    except GltrackError as exc:
        if raise_errors:
            raise
        msg = str(exc)
        if exc.exit_status != ExitStatus.INVALID_INPUT and not msg.startswith(str(path)):
            # a solve that failed or limits that cannot be met: say which spec (spec and output
            # errors name their file or folder themselves)
            msg = f"{path}: {msg}"
        return Outcome(str(path), int(exc.exit_status), [msg])
    except Exception as exc:  # noqa: BLE001 - one line per spec, the batch goes on
        if raise_errors:
            raise
        return Outcome(str(path), int(ExitStatus.SOLVE_FAILED),
                       [f"{path}: internal error: {type(exc).__name__}: {exc} (run with --traceback for details)"])
    status = ExitStatus.OK if result.ok else ExitStatus.LIMIT_VIOLATED
    msgs = [violation_message(str(path), c) for c in result.limits if not c.ok]
    rep = result.report
    ex = rep.get("export") or {}
    brief = BriefResult(list(result.limits), dict(result.metrics),
                        {"n": rep["n"], "dt": rep["dt"], "model": rep.get("model"),
                         "samples": ex.get("samples", rep["n"]), "cycle": ex.get("cycle", rep["dt"]),
                         **({"robust": _robust_brief(rep["robust"])} if "robust" in rep else {})})
    warns = [f"{path}: {w}" for w in rep.get("hard", {}).get("warnings", [])]
    return Outcome(str(path), int(status), msgs, (BriefCompiled(compiled.name), brief, time.perf_counter() - t0),
                   warns)
