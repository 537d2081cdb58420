"""Where a whole `gltrack compile` spends its time: ``python scripts/stage_times.py SPEC [OUT]``.

Runs one compile in this process the way the command does (``gltrack.compile.batch.compile_one``)
and prints the import time of the compile path, then the wall time of each stage the compile
reports through its progress callback (reading, solve, error estimate, limits, writing), and
the peak resident memory.  Used for the stage figures of issue 13's note; `make bench` gives
the whole-process medians.
"""

from __future__ import annotations

import resource
import sys
import tempfile
import time

t0 = time.perf_counter()
from gltrack.compile.batch import compile_one  # noqa: E402 - timed: the import is the first figure

t_import = time.perf_counter() - t0


def main() -> int:
    if len(sys.argv) < 2:
        print(__doc__.splitlines()[0], file=sys.stderr)
        return 2
    spec = sys.argv[1]
    out = sys.argv[2] if len(sys.argv) > 2 else tempfile.mkdtemp(prefix="gltrack-stages-")
    marks: list[tuple[str, float]] = []
    start = time.perf_counter()
    outcome = compile_one(spec, out, None, progress=lambda stage: marks.append((stage, time.perf_counter())))
    end = time.perf_counter()
    print(f"imports of the compile path  {t_import:8.3f} s")
    for (stage, t), nxt in zip(marks, [m[1] for m in marks[1:]] + [end]):
        print(f"{stage:28s} {nxt - t:8.3f} s")
    print(f"{'compile (after imports)':28s} {end - start:8.3f} s   exit {outcome.status}")
    print(f"{'peak resident memory':28s} {resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024:8.0f} MB")
    return 0 if outcome.status in (0, 1) else outcome.status


if __name__ == "__main__":
    sys.exit(main())
