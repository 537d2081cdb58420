"""The command line as the tests run it: one result type, two ways.

:func:`invoke` calls :func:`gltrack.cli.main` in this process (fast; stdout and stderr
captured); :func:`run_cli` starts ``python -m gltrack`` as a real process (exit status,
stderr and start-up of the installed program).  Arguments may be paths or numbers.
"""

from __future__ import annotations

import contextlib
import io
import os
import subprocess
import sys
from pathlib import Path
from typing import NamedTuple

from gltrack.cli import main

from .paper import ROOT

__all__ = ["CliResult", "invoke", "run_cli", "one_line_error"]


class CliResult(NamedTuple):
    """Exit status and captured output (a tuple too: ``code, out, err = invoke(...)``)."""

    code: int
    stdout: str
    stderr: str


def invoke(*args: object) -> CliResult:
    """Run ``gltrack ARGS`` in-process through :func:`gltrack.cli.main`."""
    out, err = io.StringIO(), io.StringIO()
    with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
        code = main([str(a) for a in args])
    return CliResult(code, out.getvalue(), err.getvalue())


def run_cli(*args: object, cwd: str | Path | None = None, env: dict[str, str] | None = None,
            timeout: float = 300) -> CliResult:
    """Run ``python -m gltrack ARGS`` as a process, with this checkout first on PYTHONPATH.

    ``env`` adds to (or overrides) this process's environment."""
    full_env = dict(os.environ, **(env or {}))
    full_env["PYTHONPATH"] = str(ROOT)
    p = subprocess.run([sys.executable, "-m", "gltrack", *map(str, args)], capture_output=True, text=True,
                       errors="replace", cwd=cwd, env=full_env, timeout=timeout)
    return CliResult(p.returncode, p.stdout, p.stderr)


def one_line_error(result: CliResult) -> str:
    """The single ``gltrack: error:`` line of ``result.stderr`` (asserted), without a traceback."""
    err = result.stderr
    lines = [ln for ln in err.splitlines() if ln.strip()]
    assert len(lines) == 1 and lines[0].startswith("gltrack: error:"), err
    assert "Traceback" not in err, err
    return lines[0]
