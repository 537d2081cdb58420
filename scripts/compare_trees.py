"""Whole-process `gltrack compile` times of two source trees side by side, in one run:
``python scripts/compare_trees.py BEFORE_TREE [AFTER_TREE]`` (AFTER default: this checkout).

Writes the long specs of ``bench/long_spec.py`` (1, 100 and 2490 loops: n = 703, 40 426,
1 001 007) to a temporary folder and alternates the two trees (``PYTHONPATH=<tree> python -m
gltrack compile``, run from the temporary folder so that the working directory does not shadow
the tree), with ``python -c "import numpy, scipy.linalg, yaml"`` interleaved with the small case;
prints medians of 7 / 3 / 1 runs and each child's peak memory (``ru_maxrss``).  A tree is a
checkout, e.g. ``git worktree add /tmp/before <commit>``.  ``--quick`` skips n = 1e6.
"""

from __future__ import annotations

import os
import sys
import tempfile
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


def main(argv: list[str]) -> int:
    quick = "--quick" in argv
    args = [a for a in argv if a != "--quick"]
    if not args:
        print(__doc__.splitlines()[0], file=sys.stderr)
        return 2
    trees = {"before": str(Path(args[0]).resolve()), "after": str(Path(args[1] if len(args) > 1 else ROOT).resolve())}
    sys.path.insert(0, str(ROOT / "bench"))
    from long_spec import spec  # noqa: PLC0415

    from bench import _timed as timed  # noqa: PLC0415 - the bench's own child timer and spec writer
    from bench import compile_bytecode  # noqa: PLC0415

    for tree in trees.values():  # both with their bytecode written, whatever the environment says
        compile_bytecode(Path(tree))

    env0 = {k: v for k, v in os.environ.items() if k not in ("OPENBLAS_NUM_THREADS", "PYTHONPATH")}
    cases = [(1, 7), (100, 3)] + ([] if quick else [(2490, 1)])
    with tempfile.TemporaryDirectory() as tmp:
        base, rows = [], {}
        for loops, reps in cases:
            path = Path(tmp) / f"long-{loops}.yaml"
            path.write_text(spec(loops))
            for _ in range(reps):
                if loops == 1:
                    base.append(timed([sys.executable, "-c", "import numpy, scipy.linalg, yaml"], env0, tmp)[0])
                for name, tree in trees.items():
                    cmd = [sys.executable, "-m", "gltrack", "compile", str(path), "-o", str(Path(tmp) / name), "-q"]
                    rows.setdefault((loops, name), []).append(timed(cmd, dict(env0, PYTHONPATH=tree), tmp))
    med = sorted(base)[len(base) // 2]
    print(f"import baseline (python -c 'import numpy, scipy.linalg, yaml'): median {med:.3f} s")
    for loops, _ in cases:
        for name, tree in trees.items():
            runs = rows[(loops, name)]
            t = sorted(r[0] for r in runs)[len(runs) // 2]
            extra = f"  {t / med:.2f}x the baseline" if loops == 1 else ""
            print(f"{loops:5d} loops  {name:6s} {t:7.2f} s  peak {max(r[1] for r in runs):6.0f} MB  "
                  f"exit {sorted({r[2] for r in runs})}{extra}   ({tree})")
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
