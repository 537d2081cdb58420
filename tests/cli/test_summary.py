"""The compile summary table reads in an 80-column terminal (issue 12, section 2)."""

from __future__ import annotations

import re
from pathlib import Path

from rich.console import Console

from gltrack.cli.app import summary_table
from gltrack.compile.batch import compile_one

ROOT = Path(__file__).resolve().parents[2]


def test_table_fits_80_columns_with_units_and_the_export_samples(tmp_path):
    rows = [compile_one(ROOT / "specs" / f"{n}.yaml", tmp_path / "out", None).row
            for n in ("paper-crane-limited", "paper-crane-robot")]
    console = Console(width=80, record=True, color_system=None)
    console.print(summary_table(rows))
    text = console.export_text()
    lines = text.splitlines()
    assert max(len(ln) for ln in lines) <= 80
    assert "…" not in text, text
    assert "paper-crane-limited" in text and "paper-crane-robot" in text
    head = next(ln for ln in lines if ln.strip().startswith("spec"))
    for unit in ("err mm", "vel m/s", "acc m/s²", "time s"):
        assert unit in head, head
    robot = next(ln for ln in lines if "paper-crane-robot" in ln).split()
    assert robot[1] == "1756"  # the 4 ms stream written, not the 703 samples of the 10 ms grid
    rows_written = (tmp_path / "out" / "paper-crane-robot" / "setpoints.csv").read_text().count("\n") - 1
    assert rows_written == 1756
    assert re.fullmatch(r"\d+(\.\d+)?/\d+(\.\d+)?", robot[2]) and robot[3] == "0.666/1" and robot[4] == "5.86/8"
    assert not re.search(r"\de[-+]", text)  # no exponent at all here, let alone a cut one
    assert "n  " not in head  # the solve grid n is not shown as if it were the stream
