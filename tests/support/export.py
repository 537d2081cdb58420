"""Helpers for the export tests: spec texts and a cached compile."""

from __future__ import annotations

import functools
from pathlib import Path

from .paper import ROOT

CRANE = """\
name: {name}
model:
  type: crane2d
  params: {{length: 1.316, mass: 0.419, damping: 0.0, gravity: 9.81}}
reference:
  dt: 0.01
  dwell: [1.5, 1.5]
  waypoints: [[0, 0], [0.30, 0], [0.32, 0.16], [0.02, 0.16], [0, 0]]
  speeds: [0.25, 0.2, 0.25, 0.2]
weights: {{mu1: 0.5e-3, mu2: 0.5e-3}}
limits: {limits}
"""

AXIS1D = """\
name: {name}
model:
  type: linear
  params: {{tau: 0.05, wn: 12.0, zeta: 0.05}}
  states: [z, x, v]
  inputs: [u]
  A: [[-1/tau, 0, 0], [0, 0, 1], [wn**2, -wn**2, -2*zeta*wn]]
  B: [[1/tau], [0], [0]]
  outputs: [x]
reference:
  dt: 0.01
  dwell: [0.5, 1.0]
  waypoints: [[0], [0.40], [0.15], [0.25]]
  speeds: [0.5, 0.3, 0.2]
weights: {{mu1: 1.0e-3, mu2: 2.0e-4}}
limits: {{velocity: 1.5, acceleration: 20.0}}
"""


def crane_spec(export: str = "", name: str = "crane", limits: str = "{velocity: 1.0, acceleration: 8.0}") -> str:
    text = CRANE.format(name=name, limits=limits)
    if export:
        text += "export:\n" + "".join("  " + ln + "\n" for ln in export.strip("\n").split("\n"))
    return text


def axis_spec(export: str = "", name: str = "axis") -> str:
    text = AXIS1D.format(name=name)
    if export:
        text += "export:\n" + "".join("  " + ln + "\n" for ln in export.strip("\n").split("\n"))
    return text


def write(tmp: Path, text: str, fname: str = "spec.yaml") -> Path:
    p = Path(tmp) / fname
    p.write_text(text)
    return p


def compile_text(tmp: Path, text: str, fname: str = "spec.yaml"):
    from gltrack.compile.compiler import compile_problem
    from gltrack.spec.build import load_spec

    compiled = load_spec(write(tmp, text, fname))
    return compiled, compile_problem(compiled)


@functools.lru_cache(maxsize=None)
def robot_outputs() -> dict[str, str]:
    """The files of specs/paper-crane-robot.yaml (every format), compiled once."""
    from gltrack.compile.compiler import compile_problem
    from gltrack.compile.outputs import output_files
    from gltrack.spec.build import load_spec

    compiled = load_spec(ROOT / "specs" / "paper-crane-robot.yaml")
    result = compile_problem(compiled)
    files = output_files(result, compiled)
    return {k: (v.decode() if isinstance(v, bytes) else v) for k, v in files.items()}


@functools.lru_cache(maxsize=None)
def robot_result():
    from gltrack.compile.compiler import compile_problem
    from gltrack.spec.build import load_spec

    compiled = load_spec(ROOT / "specs" / "paper-crane-robot.yaml")
    return compiled, compile_problem(compiled)
