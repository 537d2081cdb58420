"""The industrial-suite table of issue 11: each case of ``tests/support/industrial.py`` with
its fixed weights (exit, rms/max error, setpoints against the truth on a 4x finer grid, the
error estimate) and with ``weights: auto`` (exit, tau found, solves, whole-process time).

    PYTHONPATH=. python scripts/industrial_table.py [CASE ...]
"""

from __future__ import annotations

import json
import pathlib
import subprocess
import sys
import tempfile
import time

import numpy as np

ROOT = pathlib.Path(__file__).resolve().parents[1]
sys.path[:0] = [str(ROOT / "tests"), str(ROOT / "tests" / "gls")]

from support.industrial import CASES  # noqa: E402
from test_industrial import compiled_case, truth_for  # noqa: E402

from gltrack.compile.compiler import compile_problem  # noqa: E402
from gltrack.errors import GltrackError  # noqa: E402


def fixed(tmp: pathlib.Path, case) -> str:
    c = compiled_case(tmp, case)
    t0 = time.perf_counter()
    try:
        res = compile_problem(c)
    except GltrackError as exc:
        return f"exit {int(exc.exit_status)}: {exc}"
    seconds = time.perf_counter() - t0
    _, d = truth_for(c)
    err = float(np.abs(res.solution.u - d[0]).max())
    span = float(np.ptp(d[0], axis=0).max())
    est = res.solution.residuals.get("discretisation_error_estimate", float("nan"))
    m = res.metrics
    return (f"exit {0 if res.ok else 1}, rms {m['rms_error']:.3g} / max {m['max_error']:.3g}, vs truth {err:.2e} "
            f"({err / span:.1e} of range), estimate {est:.2e}, support {res.report['solver']['support']}, "
            f"{seconds:.2f} s")


def auto(tmp: pathlib.Path, case) -> str:
    path = tmp / f"{case.name}-auto.yaml"
    path.write_text(case.spec(weights="auto", limits=case.limits if case.limits != "{}" else "{velocity: 1.0}"))
    t0 = time.perf_counter()
    r = subprocess.run([sys.executable, "-m", "gltrack", "compile", str(path), "--out", str(tmp / "auto"), "-q"],
                       capture_output=True, text=True)
    seconds = time.perf_counter() - t0
    report = tmp / "auto" / case.name / "report.json"
    if r.returncode > 1 or not report.exists():
        return f"exit {r.returncode}: {r.stderr.strip()}"
    w = json.loads(report.read_text())["weights"]
    return f"exit {r.returncode}, tau {w['tau']:.4g} s, {w['solves']} solves, {seconds:.1f} s"


if __name__ == "__main__":
    names = sys.argv[1:] or [c.name for c in CASES]
    with tempfile.TemporaryDirectory() as d:
        tmp = pathlib.Path(d)
        for case in CASES:
            if case.name in names:
                print(f"{case.name}: fixed: {fixed(tmp, case)}; auto: {auto(tmp, case)}", flush=True)
