"""Figures for issue 4's checks: paper crane, 0.5 m/s and 3 m/s^2 per axis, auto mu vs hard.

    PYTHONPATH=. python3 scripts/limits_figures.py
"""

from __future__ import annotations

import time
from dataclasses import replace

from gltrack.compile.compiler import compile_problem
from gltrack.gls.driver import solve
from gltrack.limits.checks import limit_checks, limit_set, violations
from gltrack.spec.build import load_spec


def peaks(checks):
    return ", ".join(f"{c.quantity[:3]} {c.axis} {c.peak:.4f}" for c in checks
                     if c.quantity in ("velocity", "acceleration"))


def main() -> None:
    base = load_spec("specs/paper-crane.yaml")
    t0 = time.perf_counter()
    solve(base.problem)
    print(f"one GLS solve (paper mu = 0.5e-3, n = {base.problem.reference.n}): {time.perf_counter() - t0:.3f} s")
    for path in ("specs/paper-crane-limited.yaml", "specs/paper-crane-hard.yaml"):
        c = load_spec(path)
        t0 = time.perf_counter()
        r = compile_problem(c)
        el = time.perf_counter() - t0
        m = r.metrics
        w = r.report["weights"]
        print(f"\n{c.name}: compile {el:.3f} s, ok = {r.ok}")
        print(f"  mu1 = {w['mu1']:.6g}, mu2 = {w['mu2']:.6g}" + (f", solves = {w['solves']}, binding = "
              f"{w['binding']['quantity']} {w['binding']['axis']} k={w['binding']['k']} t={w['binding']['t']:.3g} s"
              if w.get("mode") == "auto" else ""))
        print(f"  rms error {m['rms_error'] * 1e3:.4f} mm, max error {m['max_error'] * 1e3:.4f} mm, "
              f"max tilt {m['max_tilt_deg']:.3f} deg")
        print(f"  peaks: {peaks(r.limits)}")
        if "hard" in r.report:
            h = r.report["hard"]
            print(f"  QP: {h['solver']}, {h['status']}, {h['iterations']} iterations, interior point "
                  f"{h['ipm_seconds']:.3f} s, total hard solve {h['seconds']:.3f} s, polished = {h['polished']}")
            over = max(max(c.peak - c.limit, 0.0) for c in r.limits if c.limit is not None)
            print(f"  largest excess over a limit on the written values: {over:.3g}")
        if w.get("mode") == "auto":
            lset = limit_set(c.spec.limits, c.problem.model.inputs)
            sol = solve(replace(c.problem, mus=(0.95 * w["mu1"], 0.95 * w["mu2"])))
            ch = limit_checks(sol.t, sol.du, lset)
            print(f"  mu 5 % smaller: broken: {[f'{v.quantity} {v.axis} {v.peak:.4f}' for v in violations(ch)]}")


if __name__ == "__main__":
    main()
