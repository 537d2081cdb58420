"""Helpers for the limit, hard-limit and gate tests: the paper's spec with other weights and limits."""

from __future__ import annotations

from pathlib import Path

import numpy as np

PAPER_MODEL = "model:\n  type: crane2d\n  params: {length: 1.316, mass: 0.419, damping: 0.0, gravity: 9.81}\n"
PAPER_REF = ("reference:\n  dt: 0.01\n  dwell: [1.5, 1.5]\n"
             "  waypoints: [[0, 0], [0.30, 0], [0.32, 0.16], [0.02, 0.16], [0, 0]]\n"
             "  speeds: [0.25, 0.2, 0.25, 0.2]\n")


def paper_spec(tmp: Path, name: str, weights: str, limits: str, dt: float = 0.01) -> Path:
    ref = PAPER_REF.replace("dt: 0.01", f"dt: {dt}")
    text = f"name: {name}\n{PAPER_MODEL}{ref}weights: {weights}\nlimits: {limits}\n"
    path = tmp / f"{name}.yaml"
    path.write_text(text)
    return path


def read_setpoints(folder: Path) -> tuple[list[str], np.ndarray]:
    lines = (folder / "setpoints.csv").read_text().splitlines()
    header = lines[0].split(",")
    data = np.array([[float(v) for v in ln.split(",")] for ln in lines[1:]])
    return header, data
