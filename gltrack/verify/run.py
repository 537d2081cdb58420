"""``gltrack verify``: simulate the written setpoints before a robot plays them.

The setpoints of ``OUT/<name>/setpoints.csv`` are interpolated as a position controller
would (:class:`gltrack.simulate.SetpointPath`) and driven through

* ``linear``: the spec's own linear model (any model type); its deviation from the written
  prediction is a consistency check of the solve and of the files;
* ``spherical``: for crane models, the exact nonlinear spherical pendulum;
* ``mujoco`` (optional): the MuJoCo multibody crane (:mod:`gltrack.mjsim`).

Each run is sampled on the setpoint grid ``t_k = k dt`` and continued ``settle`` seconds
past the last sample with the trolley at rest.  Metrics (:func:`motion_metrics`) are taken
on the setpoint grid; residual sway is the largest tilt in the settle window.

``--baseline zv|zvd`` adds the reference shaped with a ZV/ZVD shaper sent straight to the
trolley (:mod:`gltrack.shaping`); ``--sweep PARAM=LO:HI:N`` simulates the nominal
setpoints on perturbed models.  Pure computation here; files and plots are assembled by
:func:`verify_files`.
"""

from __future__ import annotations

import dataclasses
import math
import re
from dataclasses import dataclass, field, replace

import numpy as np

from .._version import __version__
from ..compile.compiler import compile_problem
from ..constants import SIMULATORS
from ..core.diffmat import differentiation_matrix
from ..core.hermite import INTERPOLATIONS, SetpointPath
from ..core.model import LinearModel, crane2d
from ..errors import OptionError, SpecError
from ..gls.driver import solve_accepted
from ..io.outdir import CompiledOutput
from ..io.text import csv_text, json_dumps
from ..limits.checks import limit_checks, limit_set
from ..report.plots import verify_plots
from ..spec.build import compile_spec
from . import mjsim
from .shaping import crane_mode, design, shape_samples
from .simulate import SimResult, simulate_hoist_linear, simulate_linear, simulate_spherical

__all__ = ["VerifyOptions", "VerifyResult", "verify_output", "verify_files", "motion_metrics", "parse_sweep",
           "SIMULATORS", "contour_distance", "SweepSpec"]

CRANE_PARAMS = ("length", "mass", "damping", "gravity")


@dataclass
class SweepSpec:
    param: str
    values: np.ndarray
    nominal: float
    text: str


@dataclass
class VerifyOptions:
    interp: str = "quintic"
    simulators: tuple[str, ...] = ("linear", "spherical")
    settle: float = 5.0  # s simulated after the last sample, trolley at rest
    tol_prediction: float = 1e-3  # m: linear-model simulation vs the written prediction
    tol_model: float = 1e-2  # m: nonlinear/multibody simulation vs the written prediction
    tol_reference: float | None = None  # m: any simulation vs the reference
    tol_sway: float | None = 1.0  # deg: residual sway after the motion
    tilt_bound: float = 10.0  # deg: small-angle assumption (warning)
    baselines: tuple[str, ...] = ()
    sweeps: tuple[SweepSpec, ...] = ()
    sweep_simulators: tuple[str, ...] = ("linear", "spherical")
    #: crane3d: add the baseline planned for a fixed rope at the mean length
    hoist_baseline: bool = True


@dataclass
class RunSet:
    """The simulations of one command (the GLS setpoints or a baseline)."""

    label: str
    path: SetpointPath
    t: np.ndarray  # sample grid of the command (0..t_end)
    t_sim: np.ndarray  # t plus the settle window
    ref: np.ndarray  # reference on t_sim (held at its end)
    pred: np.ndarray  # prediction on t_sim (tracked outputs)
    sims: dict[str, SimResult] = field(default_factory=dict)
    metrics: dict[str, dict] = field(default_factory=dict)
    extra: dict = field(default_factory=dict)


@dataclass
class VerifyResult:
    out: CompiledOutput
    options: VerifyOptions
    doc: dict
    gls: RunSet
    baselines: dict[str, RunSet]
    sweeps: list[dict]

    @property
    def ok(self) -> bool:
        return bool(self.doc["ok"])


# -- metrics --------------------------------------------------------------------------------

def contour_distance(points: np.ndarray, waypoints: np.ndarray) -> np.ndarray:
    """Distance of each point ``(N, r)`` to the polyline through ``waypoints (m, r)``: the
    path error regardless of timing."""
    P = np.asarray(points, dtype=float)
    W = np.asarray(waypoints, dtype=float)
    best = np.full(len(P), np.inf)
    for a, b in zip(W[:-1], W[1:]):
        d = b - a
        L2 = float(d @ d)
        s = np.clip(((P - a) @ d) / L2, 0.0, 1.0) if L2 > 0 else np.zeros(len(P))
        best = np.minimum(best, np.linalg.norm(P - (a + s[:, None] * d), axis=1))
    return best


def motion_metrics(t: np.ndarray, y: np.ndarray, ref: np.ndarray, pred: np.ndarray | None,
                   tilt: np.ndarray | None, t_end: float, waypoints: np.ndarray, tilt_bound: float,
                   final: np.ndarray) -> dict:
    """Deviation figures of a simulated motion.

    ``max/rms_dev_reference``: Euclidean distance of the simulated tracked outputs from the
    reference at the same time, on ``t <= t_end`` (the setpoint grid); ``max_dev_prediction``
    likewise from the prediction; ``max_contour_dev``: distance from the reference *path*
    (timing ignored); ``max_tilt_deg`` over the whole run; ``residual_sway_deg``: the
    largest tilt after ``t_end`` (the settle window); ``residual_dev``: the largest distance
    from the final waypoint in the settle window.
    """
    main = t <= t_end + 1e-9
    after = ~main
    e_ref = np.linalg.norm(y - ref, axis=1)
    m = {
        "max_dev_reference": float(e_ref[main].max()),
        "rms_dev_reference": float(np.sqrt(np.mean(e_ref[main] ** 2))),
        "max_dev_reference_t": float(t[main][np.argmax(e_ref[main])]),
    }
    if pred is not None:
        e_pred = np.linalg.norm(y - pred, axis=1)
        m["max_dev_prediction"] = float(e_pred[main].max())
        m["rms_dev_prediction"] = float(np.sqrt(np.mean(e_pred[main] ** 2)))
        m["max_dev_prediction_t"] = float(t[main][np.argmax(e_pred[main])])
    else:
        m["max_dev_prediction"] = m["rms_dev_prediction"] = m["max_dev_prediction_t"] = None
    m["max_contour_dev"] = float(contour_distance(y[main], waypoints).max())
    if tilt is not None:
        k = int(np.argmax(tilt))
        m["max_tilt_deg"] = float(tilt[k])
        m["max_tilt_t"] = float(t[k])
        m["residual_sway_deg"] = float(tilt[after].max()) if after.any() else 0.0
        m["small_angle_ok"] = bool(m["max_tilt_deg"] < tilt_bound)
    else:
        m["max_tilt_deg"] = m["max_tilt_t"] = m["residual_sway_deg"] = m["small_angle_ok"] = None
    m["residual_dev"] = float(np.linalg.norm(y[after] - final, axis=1).max()) if after.any() else 0.0
    return m


# -- sweeps ---------------------------------------------------------------------------------

_NUM = r"[+-]?(?:\d+\.?\d*|\.\d+)(?:[eE][+-]?\d+)?"
_SWEEP_RE = re.compile(rf"^\s*([A-Za-z_][A-Za-z0-9_]*)\s*=\s*({_NUM})(%?)\s*:\s*({_NUM})(%?)\s*:\s*(\d+)\s*$")


def model_params(model: LinearModel) -> dict[str, float]:
    return {k: float(v) for k, v in model.params.items()}


def parse_sweep(text: str, params: dict[str, float]) -> SweepSpec:
    """``NAME=LO:HI:N``: ``N`` values from ``LO`` to ``HI``; with ``%`` relative to the
    nominal value (``length=-10%:+10%:9``), else absolute (``damping=0:0.2:5``)."""
    m = _SWEEP_RE.match(text)
    if not m:
        raise OptionError("sweep", f"{text!r}: expected NAME=LO:HI:N, e.g. length=-10%:+10%:9")
    name, lo, plo, hi, phi, n = m.groups()
    if name not in params:
        raise OptionError("sweep", f"{text!r}: unknown model parameter {name!r} "
                                   f"(parameters: {', '.join(params) or 'none'})")
    n = int(n)
    if not 2 <= n <= 101:
        raise OptionError("sweep", f"{text!r}: N must be between 2 and 101")
    if bool(plo) != bool(phi):
        raise OptionError("sweep", f"{text!r}: give both ends in % or neither")
    nominal = params[name]
    lo, hi = float(lo), float(hi)
    if plo:
        if nominal == 0:
            raise OptionError("sweep", f"{text!r}: the nominal {name} is 0, a relative sweep is empty; "
                                       f"give absolute values ({name}=LO:HI:N)")
        values = nominal * (1 + np.linspace(lo, hi, n) / 100)
    else:
        values = np.linspace(lo, hi, n)
    return SweepSpec(name, values, nominal, text.strip())


def perturbed_model(out: CompiledOutput, name: str, value: float):
    """The spec's model with parameter ``name`` set to ``value``."""
    model = out.model
    if model.kind == "crane2d":
        p = model_params(model)
        p[name] = value
        if not (p["length"] > 0 and p["mass"] > 0 and p["gravity"] > 0 and p["damping"] >= 0):
            raise OptionError("sweep", f"{name} = {value:g} is not a valid crane parameter")
        return crane2d(p["length"], p["mass"], p["damping"], p["gravity"])
    spec = out.compiled.spec
    params = dict(spec.model.params)
    params[name] = float(value)
    new = spec.model_copy(update={"model": spec.model.model_copy(update={"params": params})})
    try:
        return compile_spec(new, None, f"<sweep {name}={value:g}>").model
    except SpecError as exc:
        raise OptionError("sweep", f"{name} = {value:g}: {exc.message}") from None


def rest_start(model: LinearModel, x0_nominal: np.ndarray, u0: np.ndarray) -> np.ndarray:
    """The state at rest with input ``u0`` closest to the nominal start (a machine starts
    at rest wherever its actual model puts the load)."""
    A, B = model.A, model.B
    rhs = -(A @ x0_nominal + B @ u0)
    dx, *_ = np.linalg.lstsq(A, rhs, rcond=None)
    return x0_nominal + dx


# -- running --------------------------------------------------------------------------------

def _simulate(which: str, model: LinearModel, path: SetpointPath, t_sim: np.ndarray, x0: np.ndarray) -> SimResult:
    if model.kind == "crane3d":  # the hoist is the path's third axis: the rope length as played
        p = model.params
        kw = dict(mass=p["mass"], damping=p["damping"], gravity=p["gravity"])
        if which == "linear":
            return simulate_hoist_linear(path, x0, t_sim, height=p["height"], **kw)
        sim = simulate_spherical if which == "spherical" else mjsim.simulate_mujoco
        res = sim(path, t_sim, length=float(path.pos[0, 2]), **kw)
        res.y = np.column_stack([res.y, p["height"] + res.extra["z"]])  # zL: the pivot is at the height
        return res
    if which == "linear":
        return simulate_linear(model, path, x0, t_sim)
    p = model.params
    kw = dict(length=p["length"], mass=p["mass"], damping=p["damping"], gravity=p["gravity"])
    if which == "spherical":
        return simulate_spherical(path, t_sim, **kw)
    return mjsim.simulate_mujoco(path, t_sim, **kw)


def _grid(dt: float, n: int, settle: float) -> np.ndarray:
    extra = int(math.ceil(settle / dt - 1e-9))
    return np.arange(n + extra) * dt


def _held(values: np.ndarray, n_total: int) -> np.ndarray:
    """Extend ``values (n, r)`` to ``n_total`` rows by holding the last row."""
    if len(values) >= n_total:
        return values[:n_total]
    return np.vstack([values, np.repeat(values[-1:], n_total - len(values), axis=0)])


def available_simulators(out: CompiledOutput, requested: tuple[str, ...]) -> tuple[list[str], dict[str, str]]:
    run, skipped = [], {}
    for s in requested:
        if s == "linear":
            run.append(s)
        elif out.model.kind not in ("crane2d", "crane3d"):
            skipped[s] = (f"model type {out.model.kind!r} has no nonlinear model (only crane2d "
                          "models have a pendulum); the linear-model simulation is the check")
        elif s == "mujoco":
            why = mjsim.available()
            if why:
                raise OptionError("mujoco", why)
            run.append(s)
        else:
            run.append(s)
    return run, skipped


def verify_output(out: CompiledOutput, opts: VerifyOptions | None = None) -> VerifyResult:
    """Run every check of ``gltrack verify`` on a :class:`~gltrack.outdir.CompiledOutput`."""
    opts = opts or VerifyOptions()
    if opts.interp not in INTERPOLATIONS:
        raise OptionError("interp", f"must be one of {', '.join(INTERPOLATIONS)}, got {opts.interp!r}")
    if not (opts.settle > 0 and math.isfinite(opts.settle)):
        raise OptionError("settle", f"must be > 0, got {opts.settle!r}")
    model = out.model
    sims, skipped = available_simulators(out, tuple(opts.simulators))
    waypoints = np.asarray(out.compiled.spec.reference.waypoints, dtype=float)
    n = len(out.t)
    t_sim = _grid(out.dt, n, opts.settle)
    ref = _held(out.ref, len(t_sim))
    pred = _held(out.predicted_outputs, len(t_sim))
    final = out.ref[-1]
    path = SetpointPath(out.dt, out.pos, out.vel, out.acc, opts.interp)
    gls = RunSet("gls", path, out.t, t_sim, ref, pred)
    x0 = out.states[0]
    for s in sims:
        res = _simulate(s, model, path, t_sim, x0)
        gls.sims[s] = res
        gls.metrics[s] = motion_metrics(t_sim, res.y, ref, pred, res.tilt_deg, out.t[-1], waypoints,
                                        opts.tilt_bound, final)
        if model.kind == "crane3d":
            gls.metrics[s].update(_horizontal(t_sim, res.y, ref, out.t[-1], final))
        if s == "spherical":
            gls.metrics[s]["constraint_error_max"] = res.extra["constraint_max"]
        if s == "mujoco":
            gls.metrics[s]["pivot_error_max"] = res.extra["pivot_error_max"]
            gls.metrics[s]["timestep"] = res.extra["timestep"]
            gls.metrics[s]["mujoco_version"] = res.extra["mujoco_version"]

    baselines = {}
    if model.kind == "crane3d" and opts.hoist_baseline:
        baselines["fixed-mean"] = _fixed_mean(out, opts, sims, waypoints)
    for kind in opts.baselines:
        if model.kind != "crane2d":
            skipped[f"baseline {kind}"] = (f"input shaping needs a crane2d model (the shaped load path is sent "
                                           f"as the trolley command); this model has type {model.kind!r}")
            continue
        baselines[kind] = _baseline(out, kind, opts, sims, waypoints)
    if out.compiled.spec.robust is not None:  # a robust program: the nominal one beside it
        baselines = {"nominal": _nominal_program(out, opts, sims, waypoints, t_sim, ref), **baselines}

    if opts.sweeps and model.kind == "crane3d":
        raise OptionError("sweep", "parameter sweeps are not available for crane3d yet")
    sweeps = [_sweep(out, sw, opts, path, gls, baselines, waypoints) for sw in opts.sweeps]
    doc = _document(out, opts, gls, baselines, sweeps, skipped)
    return VerifyResult(out, opts, doc, gls, baselines, sweeps)


def _horizontal(t: np.ndarray, y: np.ndarray, ref: np.ndarray, t_end: float, final: np.ndarray) -> dict:
    """crane3d: the horizontal load error (xL, yL) alone, and the residual horizontal sway
    (largest distance from the final waypoint after the end), in m."""
    main = t <= t_end + 1e-9
    e = np.linalg.norm(y[:, :2] - ref[:, :2], axis=1)
    after = ~main
    sway = float(np.linalg.norm(y[after, :2] - final[:2], axis=1).max()) if after.any() else 0.0
    return {"horizontal_rms_dev_reference": float(np.sqrt(np.mean(e[main] ** 2))),
            "horizontal_max_dev_reference": float(e[main].max()), "horizontal_residual_dev": sway}


def _fixed_mean(out: CompiledOutput, opts: VerifyOptions, sims: list[str], waypoints: np.ndarray) -> RunSet:
    """crane3d baseline: the horizontal setpoints planned for a fixed rope at the mean length
    (crane2d, the same weights, reference and stencil), played with the same hoist, simulated
    the same way: what the time-varying model buys."""
    problem = out.compiled.problem
    p = problem.model.params
    lmean = float(np.mean(out.pos[:, 2]))
    m2 = crane2d(lmean, p["mass"], p["damping"], p["gravity"])
    sol = solve_accepted(replace(problem, model=m2, hoist=None, reference3=None), out.compiled.solver)
    n = len(out.t)
    if len(sol.t) != n:  # pragma: no cover - the grid is the spec's
        raise OptionError("baseline", "the fixed-length plan is on another grid")
    pos = np.column_stack([sol.du[0], out.pos[:, 2]])
    vel = np.column_stack([sol.du[1], out.vel[:, 2]])
    acc = np.column_stack([sol.du[2], out.acc[:, 2]])
    path = SetpointPath(out.dt, pos, vel, acc, opts.interp)
    t_sim = _grid(out.dt, n, opts.settle)
    ref = _held(out.ref, len(t_sim))
    rs = RunSet("fixed-mean", path, out.t, t_sim, ref, None)
    x0 = out.states[0]
    model = out.model
    lin = _simulate("linear", model, path, t_sim, x0)
    rs.pred = lin.y
    for s in sims:
        res = lin if s == "linear" else _simulate(s, model, path, t_sim, x0)
        rs.sims[s] = res
        rs.metrics[s] = motion_metrics(t_sim, res.y, ref, rs.pred, res.tilt_deg, float(out.t[-1]), waypoints,
                                       opts.tilt_bound, out.ref[-1])
        rs.metrics[s].update(_horizontal(t_sim, res.y, ref, float(out.t[-1]), out.ref[-1]))
    limits = limit_checks(out.t, [pos, vel, acc], limit_set(out.compiled.spec.limits, model.inputs),
                          ("velocity", "acceleration"))
    # the keys of the shaper baselines (no shaper: no delay), so every reader of the document takes it
    rs.extra = {"length_m": lmean, "shaper": {"kind": "none", "delay_s": 0.0}, "duration": float(out.t[-1]),
                "limits": [c.as_dict() for c in limits], "within_limits": all(c.ok for c in limits)}
    return rs


def _baseline(out: CompiledOutput, kind: str, opts: VerifyOptions, sims: list[str], waypoints: np.ndarray) -> RunSet:
    model = out.model
    p = model.params
    w, z = crane_mode(p["length"], p["mass"], p["damping"], p["gravity"])
    shaper = design(kind, w, z)
    ref = out.compiled.problem.reference
    t, cmd = shape_samples(shaper, ref.waypoint_times, waypoints, out.dt, float(out.t[-1]))
    support = out.compiled.problem.support
    nb = len(t)
    vel = differentiation_matrix(nb, out.dt, support, 1) @ cmd
    acc = differentiation_matrix(nb, out.dt, support, 2) @ cmd
    path = SetpointPath(out.dt, cmd, vel, acc, opts.interp)
    t_sim = _grid(out.dt, nb, opts.settle)
    ref_b = _held(out.ref, len(t_sim))
    rs = RunSet(kind, path, t, t_sim, ref_b, None)
    x0 = out.states[0]
    lin = simulate_linear(model, path, x0, t_sim)
    rs.pred = lin.y  # the baseline's own prediction: the linear model's response to its command
    for s in sims:
        res = lin if s == "linear" else _simulate(s, model, path, t_sim, x0)
        rs.sims[s] = res
        rs.metrics[s] = motion_metrics(t_sim, res.y, ref_b, rs.pred, res.tilt_deg, float(t[-1]), waypoints,
                                       opts.tilt_bound, out.ref[-1])
    du = [cmd, vel, acc]
    limits = limit_checks(t, du, limit_set(out.compiled.spec.limits, model.inputs), ("velocity", "acceleration"))
    rs.extra = {"shaper": shaper.as_dict(), "duration": float(t[-1]),
                "limits": [c.as_dict() for c in limits], "within_limits": all(c.ok for c in limits)}
    return rs


def _nominal_program(out: CompiledOutput, opts: VerifyOptions, sims: list[str], waypoints: np.ndarray,
                     t_sim: np.ndarray, ref: np.ndarray) -> RunSet:
    """The program the spec gives without its ``robust:`` block (compiled again, in memory),
    run like a baseline: the comparison a robust program is judged by."""
    nominal = compile_problem(dataclasses.replace(out.compiled, robust=None))
    sol = nominal.solution
    path = SetpointPath(out.dt, sol.du[0], sol.du[1], sol.du[2], opts.interp)
    pred = _held(sol.x @ out.model.C.T, len(t_sim))
    rs = RunSet("nominal", path, out.t, t_sim, ref, pred)
    x0 = out.states[0]
    for s in sims:
        res = _simulate(s, out.model, path, t_sim, x0)
        rs.sims[s] = res
        rs.metrics[s] = motion_metrics(t_sim, res.y, ref, pred, res.tilt_deg, float(out.t[-1]), waypoints,
                                       opts.tilt_bound, out.ref[-1])
    rs.extra = {"shaper": {"kind": "nominal", "delay_s": 0.0, "note": "the spec's program without robust:"},
                "duration": float(out.t[-1]), "limits": [c.as_dict() for c in nominal.limits],
                "within_limits": all(c.ok for c in nominal.limits)}
    return rs


def _sweep(out: CompiledOutput, sw: SweepSpec, opts: VerifyOptions, path: SetpointPath, gls: RunSet,
           baselines: dict[str, RunSet], waypoints: np.ndarray) -> dict:
    which = [s for s in opts.sweep_simulators if s == "linear" or out.model.kind == "crane2d"]
    table = {"param": sw.param, "nominal": sw.nominal, "spec": sw.text, "values": sw.values.tolist(),
             "relative": (sw.values / sw.nominal - 1).tolist() if sw.nominal else None,
             "simulators": which, "gls": {s: [] for s in which},
             "baselines": {k: {s: [] for s in which} for k in baselines}}
    x0n = out.states[0]
    u0 = out.pos[0]
    for v in sw.values:
        m = perturbed_model(out, sw.param, float(v))
        x0 = rest_start(m, x0n, u0)
        for label, rs in [("gls", gls)] + list(baselines.items()):
            for s in which:
                res = _simulate(s, m, rs.path, rs.t_sim, x0)
                met = motion_metrics(rs.t_sim, res.y, rs.ref, rs.pred, res.tilt_deg, float(rs.t[-1]),
                                     waypoints, opts.tilt_bound, out.ref[-1])
                row = {k: met[k] for k in ("max_dev_reference", "rms_dev_reference", "max_dev_prediction",
                                           "max_tilt_deg", "residual_sway_deg", "residual_dev")}
                (table["gls"][s] if label == "gls" else table["baselines"][label][s]).append(row)
    return table


def _checks(name: str, met: dict, opts: VerifyOptions) -> tuple[list[dict], list[str]]:
    checks, warnings = [], []
    if name == "linear":
        checks.append(("max_dev_prediction", met["max_dev_prediction"], opts.tol_prediction, "m"))
    else:
        checks.append(("max_dev_prediction", met["max_dev_prediction"], opts.tol_model, "m"))
    if opts.tol_reference is not None:
        checks.append(("max_dev_reference", met["max_dev_reference"], opts.tol_reference, "m"))
    if opts.tol_sway is not None and met["residual_sway_deg"] is not None:
        checks.append(("residual_sway_deg", met["residual_sway_deg"], opts.tol_sway, "deg"))
    out = [{"quantity": q, "value": v, "tolerance": tol, "unit": u, "ok": bool(v <= tol)} for q, v, tol, u in checks]
    if met["max_tilt_deg"] is not None and not met["small_angle_ok"]:
        warnings.append(f"{name}: max tilt {met['max_tilt_deg']:.3g} deg at t = {met['max_tilt_t']:.3g} s "
                        f"exceeds the small-angle bound {opts.tilt_bound:g} deg: the linear model the "
                        "setpoints were computed for is no longer accurate")
    return out, warnings


def _document(out: CompiledOutput, opts: VerifyOptions, gls: RunSet, baselines: dict[str, RunSet], sweeps: list[dict],
              skipped: dict[str, str]) -> dict:
    sims, warnings, failures = {}, [], []
    for name, met in gls.metrics.items():
        checks, warn = _checks(name, met, opts)
        warnings += warn
        for c in checks:
            if not c["ok"]:
                failures.append(f"{name}: {c['quantity']} = {c['value']:.4g} {c['unit']} > tolerance "
                                f"{c['tolerance']:g} {c['unit']}")
        sims[name] = {**met, "checks": checks, "ok": all(c["ok"] for c in checks)}
    doc = {
        "schema": "gltrack.verify/1",
        "ok": not failures,
        "spec": out.name,
        "spec_sha256": out.report.get("spec_sha256"),
        "gltrack_version": __version__,
        "model": out.model.kind,
        "interpolation": opts.interp,
        "settle_s": opts.settle,
        "t_end": float(out.t[-1]),
        "tolerances": {"prediction_m": opts.tol_prediction, "model_m": opts.tol_model,
                       "reference_m": opts.tol_reference, "sway_deg": opts.tol_sway,
                       "tilt_bound_deg": opts.tilt_bound},
        "simulators": sims,
        "skipped": skipped,
        "failures": failures,
        "warnings": warnings,
    }
    if baselines:
        doc["baselines"] = {k: {**rs.extra, "simulators": rs.metrics} for k, rs in baselines.items()}
    if sweeps:
        doc["sweeps"] = sweeps
    return doc


# -- files ----------------------------------------------------------------------------------

VERIFY_PREFIX = "verify"


def owned_by_verify(name: str) -> bool:
    return name.startswith(VERIFY_PREFIX) or name == "report.html"


def verify_files(result: VerifyResult, plots: bool = True) -> dict[str, str | bytes]:
    """The files ``gltrack verify`` adds to ``OUT/<name>/``: ``verify.json``, the MJCF model
    (when MuJoCo ran), one CSV per sweep, the plots (PNG and SVG) and ``report.html``."""
    files: dict[str, str | bytes] = {}
    doc = result.doc
    if "mujoco" in result.gls.sims:
        files["verify-mujoco.xml"] = result.gls.sims["mujoco"].extra["mjcf"]
    for sw in result.sweeps:
        header = ["value"] + (["relative"] if sw["relative"] is not None else [])
        cols = [np.asarray(sw["values"])] + ([np.asarray(sw["relative"])] if sw["relative"] is not None else [])
        for label, per in [("gls", sw["gls"])] + [(k, v) for k, v in sw["baselines"].items()]:
            for s, rows in per.items():
                for key in ("max_dev_reference", "rms_dev_reference", "residual_sway_deg", "residual_dev"):
                    vals = [r[key] for r in rows]
                    if all(v is None for v in vals):
                        continue
                    header.append(f"{label}_{s}_{key}")
                    cols.append(np.asarray(vals, dtype=float))
        files[f"verify-sweep-{sw['param']}.csv"] = csv_text(header, cols, ints=0)
    if plots:
        images = verify_plots(result)
        files.update(images)
        doc["plots"] = [k for k in images if k.endswith(".png")]  # in the order drawn
    files["verify.json"] = json_dumps(doc)
    return files
