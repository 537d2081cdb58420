"""Regenerate tests/data/golden.sha256: the sha256 of every file that compiling each shipped
spec (specs/*.yaml) writes, one ``<name>/<file> <sha256>`` line each, sorted.

tests/compile/test_golden.py compiles the same specs and compares byte for byte.  After an
*intended* change of the output files, run this one command and say why in the commit:

    .venv/bin/python scripts/update_golden.py

It compiles with this checkout's gltrack (``python -m gltrack`` with the repository first on
PYTHONPATH), not whatever gltrack the interpreter would otherwise import.
"""

from __future__ import annotations

import hashlib
import os
import subprocess
import sys
import tempfile
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
GOLDEN = ROOT / "tests" / "data" / "golden.sha256"


def output_hashes(out: Path) -> dict[str, str]:
    """``<name>/<file>`` -> sha256 of every file in ``out/<name>/``."""
    return {f"{p.parent.name}/{p.name}": hashlib.sha256(p.read_bytes()).hexdigest()
            for p in sorted(out.glob("*/*")) if p.is_file()}


def main() -> int:
    specs = sorted((ROOT / "specs").glob("*.yaml"))
    env = dict(os.environ, PYTHONPATH=str(ROOT))
    with tempfile.TemporaryDirectory() as tmp:
        r = subprocess.run([sys.executable, "-m", "gltrack", "compile", *map(str, specs), "--out", tmp, "-q"],
                           env=env, capture_output=True, text=True)
        if r.returncode != 0:
            sys.stderr.write(r.stderr)
            print(f"update_golden: gltrack compile exited {r.returncode}; {GOLDEN} not changed", file=sys.stderr)
            return 1
        hashes = output_hashes(Path(tmp))
    GOLDEN.parent.mkdir(parents=True, exist_ok=True)
    GOLDEN.write_text("".join(f"{name} {digest}\n" for name, digest in sorted(hashes.items())))
    print(f"{GOLDEN.relative_to(ROOT)}: {len(hashes)} files of {len(specs)} specs")
    return 0


if __name__ == "__main__":
    sys.exit(main())
