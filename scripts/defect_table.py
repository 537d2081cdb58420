"""The one-step defect-correction error estimate against the two-solve estimate it replaces:
``python scripts/defect_table.py``.

For the industrial suite (``tests/support/industrial.py``) and seeded random systems (those of
``tests/gls/test_defect.py``), at supports 7 and 9, prints the two-solve estimate (absolute and
relative to the motion), the one step, their ratio, the second step over the first (the check)
and whether the estimate is taken without the second solve.  The test asserts the agreement;
this prints the figures quoted for it.
"""

from __future__ import annotations

import pathlib
import sys
import tempfile
from dataclasses import replace

ROOT = pathlib.Path(__file__).resolve().parents[1]
sys.path[:0] = [str(ROOT / "tests"), str(ROOT / "tests" / "gls")]

from support.industrial import CASES  # noqa: E402
from test_defect import both_estimates, random_problem  # noqa: E402

from gltrack.spec.build import load_spec  # noqa: E402


def row(name: str, problem) -> str:
    raw, full, accepted = both_estimates(problem)
    fe, rel = full["discretisation_error_estimate"], full["discretisation_error_rel"]
    q1, q2 = raw["defect_u_change"], raw["defect_u_second"]
    taken = "one step" if "discretisation_error_defect_check" in accepted else "second solve"
    return (f"{name:24s} S={problem.support:2d}  two-solve {fe:.4e} (rel {rel:.2e})  one step {q1:.4e}  "
            f"ratio {q1 / fe:.4f}  check {q2 / q1:.3f}  -> {taken}")


def main() -> int:
    problems = []
    with tempfile.TemporaryDirectory() as tmp:
        for case in CASES:
            path = pathlib.Path(tmp) / f"{case.name}.yaml"
            path.write_text(case.spec())
            problems.append((case.name, load_spec(path).problem))
    for seed in range(4):
        for p, q in ((2, 1), (4, 2), (3, 3)):
            problems.append((f"random s{seed} p{p} q{q}", random_problem(seed, p, q)))
    for name, problem in problems:
        for support in (problem.support, problem.support + 2):
            try:
                print(row(name, replace(problem, support=support)), flush=True)
            except Exception as exc:  # noqa: BLE001 - a refused case is a row too
                print(f"{name:24s} S={support:2d}  refused: {str(exc)[:70]}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
