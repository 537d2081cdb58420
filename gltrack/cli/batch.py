"""Batch compiles for the CLI: many specs, optionally in worker processes, reported in input order.

``compile_one`` does the whole job for one spec (load, solve, write) and returns a small,
picklable :class:`Outcome`; ``run_batch`` runs it in-process (``jobs == 1``) or in a
``ProcessPoolExecutor`` (``jobs > 1``), prints each spec's messages on stderr in input order
as soon as everything before it has finished, and shows a rich progress bar on stderr when
that is a terminal and the batch is long (never in ``--quiet`` or non-terminal use); in
process, a compile that runs longer than two seconds shows its stage on stderr (in the
bar's description when there is one), on a terminal only and never with ``--quiet``.
Workers use one BLAS thread each (:data:`gltrack.constants.BLAS_THREADS`) and one solve
thread (:data:`~gltrack.constants.SOLVE_THREADS` is for a compile alone), so ``--jobs N``
runs N threads of numerical work in all.

Without ``keep_going`` the batch stops at the first spec that cannot be compiled (a bad
spec, a failed solve): specs not yet started are not compiled; with ``--jobs`` the ones
already running finish and are reported.  A limit violation is not a stop: its files are
written.  The exit status is the worst of all specs.
"""

from __future__ import annotations

import os
import sys
from pathlib import Path
from typing import Callable

from ..compile.batch import Outcome, compile_one
from ..constants import BLAS_THREADS, COMMAND_LINE, SOLVERS
from ..errors import ExitStatus, SpecError
from ..spec.build import resolve_memory_budget
from .console import StageLine, error_line, warning_line

__all__ = ["run_batch", "compile_specs", "default_jobs", "PROGRESS_MIN_SPECS"]

#: show the progress bar from this many specs on (and only on a terminal)
PROGRESS_MIN_SPECS = 4


def _stops(o: Outcome) -> bool:
    return o.status >= ExitStatus.INVALID_INPUT


def run_batch(specs: list[Path], out: Path, solver: str | None, *, keep_going: bool = False, jobs: int = 1,
              quiet: bool = False, raise_errors: bool = False,
              echo: Callable[[str], None] | None = None,
              memory_budget: int | None = None, blas_threads: int | None = BLAS_THREADS) -> tuple[list[Outcome], int]:
    """Compile ``specs``; return the outcomes (input order, compiled ones only) and the worst status.
    ``blas_threads``: the BLAS threads of each compile in this process (None: already set for the
    process, :func:`gltrack.cli.entry.main`); ``--jobs`` workers always set theirs."""
    echo = echo or error_line
    n = len(specs)
    jobs = max(1, min(jobs, n)) if n else 1
    progress = None
    if not quiet and n >= PROGRESS_MIN_SPECS and sys.stderr.isatty():
        from rich.console import Console
        from rich.progress import BarColumn, MofNCompleteColumn, Progress, TextColumn, TimeElapsedColumn

        progress = Progress(TextColumn("compiling"), BarColumn(), MofNCompleteColumn(), TimeElapsedColumn(),
                            TextColumn("{task.description}"), console=Console(stderr=True), transient=True)
    done: dict[int, Outcome] = {}
    printed = [0]

    def say(msg: str, warning: bool = False) -> None:
        if progress is not None:
            line = f"gltrack: warning: {msg}" if warning else error_line(msg, write=False).rstrip("\n")
            progress.console.print(line, markup=False, highlight=False, soft_wrap=True)
        elif warning:
            warning_line(msg)
        else:
            echo(msg)

    def flush(final: bool = False) -> None:
        # print messages in input order, as far as the outcomes are known
        while printed[0] < n and (printed[0] in done or final):
            o = done.get(printed[0])
            if o is not None:
                for w in o.warnings:
                    say(w, warning=True)
                for m in o.messages:
                    say(m)
            printed[0] += 1

    task = None
    if progress is not None:
        progress.start()
        task = progress.add_task("", total=n)
    try:
        if jobs == 1:
            for i, path in enumerate(specs):
                if progress is None and not quiet and sys.stderr.isatty():
                    # a long compile shows its stage (solve, error estimate, writing) on stderr
                    with StageLine(str(path)) as line:
                        o = compile_one(path, out, solver, raise_errors, memory_budget, line.stage, blas_threads)
                elif progress is not None:
                    def stage(name: str, path=path) -> None:
                        progress.update(task, description=f"{path}: {name}")
                    o = compile_one(path, out, solver, raise_errors, memory_budget, stage, blas_threads)
                else:
                    o = compile_one(path, out, solver, raise_errors, memory_budget, blas_threads=blas_threads)
                done[i] = o
                if task is not None:
                    progress.update(task, advance=1, description=str(path))
                flush()
                if _stops(o) and not keep_going:
                    break
        else:
            from concurrent.futures import FIRST_COMPLETED, ProcessPoolExecutor, wait  # only for --jobs

            with ProcessPoolExecutor(max_workers=jobs) as pool:
                # one BLAS thread and one solve thread per worker: N workers, N threads
                futs = {pool.submit(compile_one, path, out, solver, False, memory_budget, solve_threads=1): i
                        for i, path in enumerate(specs)}
                pending = set(futs)
                stop = False
                while pending:
                    finished, pending = wait(pending, return_when=FIRST_COMPLETED)
                    for f in finished:
                        if f.cancelled():
                            continue
                        i = futs[f]
                        o = f.result()
                        done[i] = o
                        if task is not None:
                            progress.update(task, advance=1, description=str(specs[i]))
                        if _stops(o) and not keep_going and not stop:
                            stop = True
                            for g in pending:
                                g.cancel()
                    flush()
        flush(final=True)
    finally:
        if progress is not None:
            progress.stop()
    outcomes = [done[i] for i in sorted(done)]
    worst = max((o.status for o in outcomes), default=int(ExitStatus.OK))
    return outcomes, worst


def compile_specs(specs: list[Path], out: Path, solver: str | None, *, keep_going: bool, quiet: bool, jobs: int,
                  memory_budget: str | None, traceback: bool,
                  blas_threads: int | None = BLAS_THREADS) -> tuple[list[Outcome], int]:
    """``gltrack compile``'s work after its arguments are parsed: check the options, run the
    batch (one-line messages on stderr).  Returns the outcomes and the worst exit status."""
    if solver is not None and solver not in SOLVERS:
        raise SpecError(f"--solver must be {' or '.join(repr(s) for s in SOLVERS)}, got {solver!r}", file=COMMAND_LINE)
    if jobs < 0:
        raise SpecError(f"--jobs must be >= 0, got {jobs}", file=COMMAND_LINE)
    budget = resolve_memory_budget(memory_budget)  # a bad value is exit 2 before any spec is read
    if traceback:
        jobs = 1  # errors are raised in this process, with their traceback
    return run_batch(specs, out, solver, keep_going=keep_going, jobs=jobs or default_jobs(), quiet=quiet,
                     raise_errors=traceback, echo=error_line, memory_budget=budget, blas_threads=blas_threads)


def default_jobs() -> int:
    return os.cpu_count() or 1
