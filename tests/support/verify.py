"""Shared helpers for the verification tests: a short crane spec compiled into a folder."""

from __future__ import annotations

from pathlib import Path

from gltrack.compile.compiler import compile_problem
from gltrack.compile.outputs import write_outputs
from gltrack.spec.build import load_spec

SHORT_CRANE = """\
name: {name}
model:
  type: crane2d
  params: {{length: 1.0, mass: 0.5, damping: {damping}, gravity: 9.81}}
reference:
  dt: 0.02
  dwell: [0.8, 1.0]
  waypoints: [[0, 0], [{a}, 0], [{a}, {b}]]
  speeds: 0.25
weights: {{mu1: 0.5e-3, mu2: 0.5e-3}}
limits: {{velocity: 1.5, acceleration: 12.0}}
"""

SHORT_LINEAR = """\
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
  dwell: [0.3, 0.5]
  waypoints: [[0], [0.2]]
  speeds: 0.4
weights: {{mu1: 1.0e-3, mu2: 2.0e-4}}
limits: {{velocity: 1.5, acceleration: 20.0}}
"""


def write_spec(tmp: Path, text: str, name: str = "short", **kw) -> Path:
    kw = {"damping": 0.0, "a": 0.2, "b": 0.1, **kw}
    p = Path(tmp) / f"{name}.yaml"
    p.write_text(text.format(name=name, **kw))
    return p


def compile_to(tmp: Path, text: str = SHORT_CRANE, name: str = "short", **kw) -> Path:
    """Compile a spec into ``tmp/out/<name>`` and return that folder."""
    spec = write_spec(tmp, text, name, **kw)
    compiled = load_spec(spec)
    result = compile_problem(compiled)
    return write_outputs(result, compiled, Path(tmp) / "out")
