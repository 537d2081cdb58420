"""Where things are, and the paper's case (Handler, Harker, Rath: the 2-D crane)."""

from __future__ import annotations

from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]
SPECS_DIR = ROOT / "specs"
SPECS = sorted(SPECS_DIR.glob("*.yaml"))
DATA = ROOT / "tests" / "data"
PAPER = SPECS_DIR / "paper-crane.yaml"

PAPER_WAYPOINTS = [[0, 0], [0.30, 0], [0.32, 0.16], [0.02, 0.16], [0, 0]]
PAPER_SPEEDS = [0.25, 0.2, 0.25, 0.2]
PAPER_MUS = (0.5e-3, 0.5e-3)
