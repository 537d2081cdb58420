"""The entry point: ``gltrack compile`` of plain arguments without the typer application.

Building the typer application costs about as much as the rest of a short compile (typer
and its pydantic adapters, the option types of every command), so :func:`main` parses the
common form of ``compile`` itself: ``[--traceback] compile SPEC... [--out DIR] [--solver S]
[--jobs N] [--memory-budget M] [--keep-going] [--quiet]`` (the long options also as
``--opt=value``).  Anything else (help, another command, ``--verify``, an unknown or
malformed option) goes to :mod:`gltrack.cli.app`, which gives the usage errors; both paths
run the same :func:`gltrack.cli.batch.compile_specs`, and a test checks that the options
here are those the typer command declares.
"""

from __future__ import annotations

import os
import sys
from pathlib import Path

from ..constants import BLAS_THREADS
from .console import failure_status

__all__ = ["main", "run", "app_module", "parse_compile", "VALUE_OPTIONS", "FLAG_OPTIONS"]

#: ``compile`` options that take a value -> keyword
VALUE_OPTIONS = {"--out": "out", "-o": "out", "--solver": "solver", "--jobs": "jobs", "-j": "jobs",
                 "--memory-budget": "memory_budget"}
#: the environment variables the BLAS libraries numpy and scipy load read their thread count from
BLAS_THREAD_VARIABLES = ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS")
#: ``compile`` switches -> keyword
FLAG_OPTIONS = {"--quiet": "quiet", "-q": "quiet", "--keep-going": "keep_going", "-k": "keep_going"}


def parse_compile(argv: list[str]) -> dict | None:
    """The arguments of a plain ``compile`` command line, or None (typer then parses it)."""
    args = list(argv)
    traceback = bool(args) and args[0] == "--traceback"
    if traceback:
        args = args[1:]
    if not args or args[0] != "compile":
        return None
    opts: dict = {"specs": [], "out": "out", "solver": None, "jobs": "1", "memory_budget": None,
                  "quiet": False, "keep_going": False, "traceback": traceback}
    i = 1
    while i < len(args):
        a = args[i]
        if a in FLAG_OPTIONS:
            opts[FLAG_OPTIONS[a]] = True
        elif a in VALUE_OPTIONS:
            if i + 1 >= len(args):
                return None
            opts[VALUE_OPTIONS[a]] = args[i + 1]
            i += 1
        elif a.startswith("--") and a.split("=", 1)[0] in VALUE_OPTIONS and "=" in a:
            key, val = a.split("=", 1)
            opts[VALUE_OPTIONS[key]] = val
        elif a.startswith("-"):
            return None
        else:
            opts["specs"].append(a)
        i += 1
    if not opts["specs"]:
        return None
    try:
        opts["jobs"] = int(opts["jobs"])
    except ValueError:
        return None
    return opts


def _compile(opts: dict) -> int:
    from .batch import compile_specs

    outcomes, worst = compile_specs([Path(s) for s in opts["specs"]], Path(opts["out"]), opts["solver"],
                                    keep_going=opts["keep_going"], quiet=opts["quiet"], jobs=opts["jobs"],
                                    memory_budget=opts["memory_budget"], traceback=opts["traceback"],
                                    blas_threads=opts.get("blas_threads", BLAS_THREADS))
    if not opts["quiet"]:
        app_module()._summary([o.row for o in outcomes])  # the table (rich), only when it is printed
    return int(worst)


def app_module():
    """:mod:`gltrack.cli.app`, imported on first use; ``gltrack.cli.app`` (the package
    attribute) stays the typer application, as it was when the package imported it eagerly."""
    import importlib

    mod = importlib.import_module(".app", __package__)
    sys.modules[__package__].app = mod.app
    return mod


def main(argv: list[str] | None = None) -> int:
    """Run the command line ``argv`` (default ``sys.argv[1:]``); returns the exit status."""
    args = sys.argv[1:] if argv is None else list(argv)
    opts = parse_compile(args)
    if opts is None:
        return app_module().main(args)
    # pydantic's plugin scan (entry points of every installed package) is not needed here
    os.environ.setdefault("PYDANTIC_DISABLE_PLUGINS", "1")
    opts["blas_threads"] = BLAS_THREADS
    if not any(m in sys.modules for m in ("numpy", "scipy")):
        # the BLAS libraries read their thread count when they are loaded: set it for this
        # process now (the compiler's own setting, whatever the environment said), instead of
        # threadpoolctl's scan of the loaded libraries for every compile (about 10 ms)
        for var in BLAS_THREAD_VARIABLES:
            os.environ[var] = str(BLAS_THREADS)
        opts["blas_threads"] = None
    try:
        return _compile(opts)
    except (Exception, KeyboardInterrupt) as exc:  # noqa: BLE001 - one line, as the typer path does
        return failure_status(exc, opts["traceback"])


def run() -> None:
    sys.exit(main())
