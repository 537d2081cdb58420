"""The issue-14 table: a crane hoisting while it travels, simulated on the nonlinear spherical
pendulum with the varying rope (gltrack.verify.simulate.simulate_spherical, 3-axis path).

    PYTHONPATH=. python scripts/crane3d_table.py [spec.yaml]   (default tests/data/crane3d-hoist.yaml)

Plans compared, each driving the same hoist plan l(t) on the same nonlinear model:
  * crane3d: the time-varying model with l(t) and l''(t) (what `gltrack compile` writes);
  * fixed length at the mean: the crane2d plan for l = mean l(t) (the horizontal setpoints);
  * fixed length at the final rope length;
  * the time-varying model without the hoist's acceleration (xL'' = (g/l(t))(xT - xL)).
rms / max: horizontal load error against the horizontal reference on the program's grid;
residual sway: the largest horizontal distance of the load from the final waypoint in the
5 s after the program ends.
"""

from __future__ import annotations

import sys
from dataclasses import replace
from pathlib import Path

import numpy as np

from gltrack.compile.compiler import compile_problem
from gltrack.core.hermite import SetpointPath
from gltrack.core.model import crane2d, crane3d
from gltrack.gls.driver import solve_accepted
from gltrack.spec.build import load_spec
from gltrack.verify.simulate import simulate_spherical

SETTLE = 5.0


class _NoAcceleration:
    """A hoist plan whose l'' the model does not see (the g/l(t) model)."""

    def __init__(self, plan):
        self.plan = plan

    def derivatives(self, t, count=5):
        d = self.plan.derivatives(t, count)
        if count > 2:
            d[2] = np.zeros_like(d[2])
        return d


def simulate(t, xy, dxy, ddxy, hoist, params, ref_xy):
    l, dl, ddl = hoist
    dt = t[1] - t[0]
    pos = np.column_stack([xy, l])
    vel = np.column_stack([dxy, dl])
    acc = np.column_stack([ddxy, ddl])
    path = SetpointPath(dt, pos, vel, acc, "quintic")
    n_settle = int(round(SETTLE / dt))
    t_eval = np.arange(len(t) + n_settle) * dt
    res = simulate_spherical(path, t_eval, length=float(l[0]), mass=params["mass"], damping=params["damping"],
                             gravity=params["gravity"])
    err = np.linalg.norm(res.y[:len(t)] - ref_xy, axis=1)
    sway = np.linalg.norm(res.y[len(t):] - ref_xy[-1], axis=1)
    return float(np.sqrt(np.mean(err**2))), float(err.max()), float(sway.max()), res.extra["constraint_max"]


def main(argv: list[str]) -> int:
    spec = Path(argv[0]) if argv else Path(__file__).resolve().parents[1] / "tests/data/crane3d-hoist.yaml"
    compiled = load_spec(spec)
    res = compile_problem(compiled)
    horizontal = compiled.problem
    ref_xy = horizontal.reference.xi
    t = res.solution.t
    du = res.solution.du
    hoist = (du[0][:, 2], du[1][:, 2], du[2][:, 2])
    params = horizontal.model.params
    rows = [("time-varying model (crane3d)", du[0][:, :2], du[1][:, :2], du[2][:, :2])]
    for label, length in (("fixed length, the mean", float(np.mean(hoist[0]))),
                          ("fixed length, the final", float(hoist[0][-1]))):
        m2 = crane2d(length, params["mass"], params["damping"], params["gravity"])
        sol = solve_accepted(replace(horizontal, model=m2, hoist=None, reference3=None), compiled.solver)
        rows.append((f"{label} ({length:.3f} m)", sol.du[0], sol.du[1], sol.du[2]))
    horizon = float(t[-1])
    m_g = crane3d(_NoAcceleration(horizontal.hoist), horizon, params["height"], params["mass"], params["damping"],
                  params["gravity"])
    sol = solve_accepted(replace(horizontal, model=m_g), compiled.solver)
    rows.append(("time-varying model without l'' (g/l(t))", sol.du[0], sol.du[1], sol.du[2]))
    print(f"{spec.name}: rope {hoist[0][0]:.3f} -> {hoist[0][-1]:.3f} m, n = {len(t)}")
    print("| plan | rms / max horizontal error (mm) | residual sway (mm) | constraint drift (m) |")
    print("|---|---|---|---|")
    out = []
    for label, u, v, a in rows:
        rms, mx, sway, drift = simulate(t, u, v, a, hoist, params, ref_xy)
        out.append((rms, sway))
        print(f"| {label} | {1e3 * rms:.2f} / {1e3 * mx:.2f} | {1e3 * sway:.2f} | {drift:.1e} |")
    print(f"gain over the fixed-mean plan: rms x{out[1][0] / out[0][0]:.1f}, sway x{out[1][1] / out[0][1]:.1f}")
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
