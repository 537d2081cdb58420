"""Industrial cases across the envelope of issue 11 (ropes 0.3-30 m, loads 0.1 kg-50 t, paths
0.1-100 m, speeds 0.05-4 m/s, dt 1-20 ms, stiff axes, drive lags, double pendulums), as spec
texts.  Each case is small enough (n <= ~2500 samples) for the test suite."""

from __future__ import annotations

from dataclasses import dataclass


@dataclass(frozen=True)
class Case:
    name: str
    model: str  # the YAML of the model block (indented 2)
    waypoints: str
    speeds: str
    dt: float
    dwell: float
    weights: str
    limits: str = "{}"

    def spec(self, weights: str | None = None, limits: str | None = None, dt: float | None = None) -> str:
        return (f"name: {self.name}\nmodel:\n{self.model}\n"
                f"reference:\n  dt: {dt or self.dt}\n  dwell: {self.dwell}\n  waypoints: {self.waypoints}\n"
                f"  speeds: {self.speeds}\n"
                f"weights: {weights or self.weights}\nlimits: {limits or self.limits}\n")


def crane(length: float, mass: float, damping: float = 0.0) -> str:
    return f"  type: crane2d\n  params: {{length: {length}, mass: {mass}, damping: {damping}}}"


CASES = [
    Case("lab-pendulum", crane(1.316, 0.419), "[[0, 0], [0.30, 0], [0.32, 0.16], [0.02, 0.16], [0, 0]]",
         "[0.25, 0.2, 0.25, 0.2]", 0.01, 1.5, "{mu1: 0.5e-3, mu2: 0.5e-3}", "{velocity: 1.0, acceleration: 8.0}"),
    Case("hoist-2.5m-50kg", crane(2.5, 50), "[[0, 0], [3, 0], [3, 2]]", "0.5", 0.01, 2.0,
         "{mu1: 0.1, mu2: 0.1}", "{velocity: 0.6, acceleration: 0.8}"),
    Case("hoist-mu0.3", crane(2.5, 50), "[[0, 0], [3, 0], [3, 2]]", "0.5", 0.01, 2.0,
         "{mu1: 0.3, mu2: 0.3}", "{velocity: 0.6, acceleration: 0.8}"),
    Case("gantry-8m-5t", crane(8.0, 5000, 50), "[[0, 0], [12, 0], [12, 6]]", "1.5", 0.02, 4.0,
         "{mu1: 0.3, mu2: 0.3}", "{velocity: 1.8, acceleration: 0.6}"),
    Case("trolley-25m-40t", crane(25.0, 40000), "[[0, 0], [40, 0], [40, 10]]", "2.0", 0.02, 5.0,
         "{mu1: 1.0, mu2: 1.0}", "{velocity: 2.5, acceleration: 0.5}"),
    Case("ship-loader-30m", crane(30.0, 50000, 200), "[[0, 0], [24, 0], [24, 8], [0, 8]]", "[1.0, 0.5, 1.0]",
         0.02, 8.0, "{mu1: 2.0, mu2: 3.0}", "{velocity: 1.5, acceleration: 0.3}"),
    Case("short-rope-0.3m", crane(0.3, 0.1), "[[0, 0], [0.1, 0], [0.1, 0.05]]", "0.05", 0.002, 0.5,
         "{mu1: 1.0e-4, mu2: 1.0e-4}", "{velocity: 0.2, acceleration: 2.0}"),
    Case("paper-crane-2ms", crane(1.316, 0.419), "[[0, 0], [0.30, 0], [0.32, 0.16], [0.02, 0.16], [0, 0]]",
         "[0.25, 0.2, 0.25, 0.2]", 0.002, 1.5, "{mu1: 0.02, mu2: 0.02}", "{velocity: 1.0, acceleration: 8.0}"),
    # a motor position-controlled axis driving a load through a stiff spring (k = 1e6 N/m, 5 kg: 71 Hz)
    Case("two-mass-k1e6", "  type: linear\n  params: {k: 1.0e6, m: 5.0, c: 40.0}\n  states: [x, v]\n  inputs: [u]\n"
         "  A: [[0, 1], [-k/m, -c/m]]\n  B: [[0], [k/m]]\n  outputs: [x]", "[[0], [0.5], [0.2]]", "0.5",
         0.001, 0.2, "{mu1: 1.0e-3, mu2: 1.0e-4}", "{velocity: 1.0, acceleration: 30.0}"),
    # XY linear-motor stage with 45 Hz and 70 Hz structural modes, 1 ms
    Case("xy-stage-45-70Hz", "  type: linear\n  params: {w1: 282.743, w2: 439.823, z: 0.02}\n"
         "  states: [x, vx, y, vy]\n  inputs: [ux, uy]\n"
         "  A: [[0, 1, 0, 0], [-w1**2, -2*z*w1, 0, 0], [0, 0, 0, 1], [0, 0, -w2**2, -2*z*w2]]\n"
         "  B: [[0, 0], [w1**2, 0], [0, 0], [0, w2**2]]\n  outputs: [x, y]",
         "[[0, 0], [0.2, 0], [0.2, 0.1]]", "0.4", 0.001, 0.2, "{mu1: 1.0e-3, mu2: 1.0e-4}",
         "{velocity: 0.6, acceleration: 20.0}"),
    # hook and load: a double pendulum below a trolley (1-D), small angles
    Case("hook-and-load", "  type: linear\n  params: {g: 9.81, l1: 2.0, l2: 1.0, m1: 50.0, m2: 500.0}\n"
         "  states: [xh, vh, xl, vl]\n  inputs: [u]\n"
         "  A: [[0, 1, 0, 0], [-g*(m1+m2)/(m1*l1) - g*m2/(m1*l2), 0, g*m2/(m1*l2), 0], [0, 0, 0, 1],"
         " [g/l2, 0, -g/l2, 0]]\n  B: [[0], [g*(m1+m2)/(m1*l1)], [0], [0]]\n  outputs: [xl]",
         "[[0], [4.0], [1.0]]", "0.8", 0.01, 3.0, "{mu1: 0.05, mu2: 0.05}", "{velocity: 1.2, acceleration: 1.5}"),
    # velocity-mode drive: the input is a velocity command, a 20 ms lag to the actual velocity
    Case("velocity-drive", "  type: linear\n  params: {tau: 0.02}\n  states: [x, v]\n  inputs: [vcmd]\n"
         "  A: [[0, 1], [0, -1/tau]]\n  B: [[0], [1/tau]]\n  outputs: [x]",
         "[[0], [1.0], [0.4]]", "0.5", 0.005, 0.5, "{mu1: 0.01, mu2: 0.001}", "{}"),
    # coupled XY-theta stage: three inputs, three outputs, cross-coupled lags
    Case("xytheta-stage", "  type: linear\n  params: {a: 40.0, c: 4.0}\n  states: [x, y, th]\n"
         "  inputs: [ux, uy, ut]\n  A: [[-a, 0, 0], [0, -a, 0], [c, -c, -a]]\n"
         "  B: [[a, 0, 0], [0, a, 0], [0, 0, a]]\n  outputs: [x, y, th]",
         "[[0, 0, 0], [0.3, 0.1, 0.2], [0.3, 0.3, -0.1]]", "0.3", 0.002, 0.3,
         "{mu1: 1.0e-3, mu2: 1.0e-4}", "{velocity: 1.0}"),
    # pick-and-place: fast short moves through a 5 ms second-order drive, 1 ms
    Case("pick-and-place", "  type: linear\n  params: {w: 200.0, z: 0.7}\n  states: [x, v]\n  inputs: [u]\n"
         "  A: [[0, 1], [-w**2, -2*z*w]]\n  B: [[0], [w**2]]\n  outputs: [x]",
         "[[0], [0.3], [0.05]]", "2.0", 0.001, 0.1, "{mu1: 1.0e-3, mu2: 1.0e-4}", "{velocity: 3.0, acceleration: 100.0}"),
]
