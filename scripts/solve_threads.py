"""A compile's solve stages with one solve thread and with two, side by side in one process:
``python scripts/solve_threads.py SPEC [REPEATS]`` (default 5).

Times :func:`gltrack.compile.compiler.compile_problem` (solve, error estimate, limits; no
reading, no writing) alternately with ``solve_threads`` 1 and 2, one BLAS thread each, and
prints the medians.  Used for issue 13's figure at n = 40 426
(``python bench/long_spec.py 100 > /tmp/l100.yaml``): the two-sided elimination's halves
run concurrently from 40 960 unknowns per independent part, so shorter programs show no
difference.
"""

from __future__ import annotations

import statistics
import sys
import time

from gltrack.compile.compiler import compile_problem
from gltrack.spec.build import load_spec


def main() -> int:
    if len(sys.argv) < 2:
        print(__doc__.splitlines()[0], file=sys.stderr)
        return 2
    compiled = load_spec(sys.argv[1])
    repeats = int(sys.argv[2]) if len(sys.argv) > 2 else 5
    times: dict[int, list[float]] = {1: [], 2: []}
    for _ in range(repeats):
        for threads in (1, 2):
            t0 = time.perf_counter()
            compile_problem(compiled, None, 1, threads)
            times[threads].append(time.perf_counter() - t0)
    for threads, ts in times.items():
        print(f"solve threads {threads}: median {statistics.median(ts):.3f} s over {repeats}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
