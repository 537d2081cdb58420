"""The deployment gate: ``gltrack check OUT/<name>``.

Checks what a controller would play, with no code in common with the solver (this module
imports neither the GLS solve nor the differentiation matrices nor the hard-limit QP).  From
``spec.yaml`` (the limits, the path, the model and the export block) and ``report.json`` it
checks

* **the manifest** (``report.json`` ``manifest``, :mod:`gltrack.compile.manifest`): every
  file it lists is there with its size and sha256, the files the spec's export block asks
  for are listed, and nothing else is in the folder but the results of ``gltrack verify`` /
  ``gltrack evaluate`` (``verify*``, ``evaluate*``, ``report.html``); ``spec.yaml`` is the
  spec ``report.json`` was computed from (``spec_sha256``).  Any other state: exit 2.
* **every sample stream**, re-read from its own text (:mod:`gltrack.verify.readers`):
  ``setpoints.csv``, ``setpoints.json``, ``cam.csv``, ``joint_trajectory.yaml``,
  ``multi_dof_trajectory.yaml``, ``program.script``, each in its own units and, for the
  Cartesian ones, taken back through the inverse of the frame:

  - a complete, uniform time grid on its own cycle (``t_k = k · cycle`` for every k up to
    the end of the path of ``spec.yaml``; a truncated, gapped or re-ordered file is exit 2);
  - the limits on its own cycle: the written velocity/acceleration columns exactly (up to a
    relative 1e-9 and the written precision), and second-order central differences of the
    written positions (``(u[k+1] - u[k-1]) / 2dt``, ``(u[k+1] - 2u[k] + u[k-1]) / dt^2``,
    ``(u[k+2] - 2u[k+1] + 2u[k-1] - u[k-2]) / 2dt^3``: what a controller differentiating
    the positions sees) within ``fd_tol`` (relative, default 1 %) plus the bound of the
    rounding of the written positions through the stencil; positions against
    ``limits.position``.  Per axis, or with ``norm: true`` the Euclidean norm;
  - rest at both ends: the first and last sample at the rest input of the first and last
    waypoint (the trolley at the load's waypoint for ``crane2d``; for a linear model the
    ``u`` of ``[A B; C 0] [x; u] = [0; y]``, solved here), with zero written velocity and
    acceleration;
  - agreement with ``setpoints.csv`` at every common instant, to the written precision
    (``cam.csv`` and ``program.script`` have fixed decimals);
  - a file that names its spec's hash (``setpoints.json``, the ROS and UR files) names this
    folder's.

Each problem is one line naming the file, the sample and what is wrong.  A limit, rest or
agreement violation is exit 1; a missing, unreadable, incomplete or changed file exit 2.
"""

from __future__ import annotations

import hashlib
import json
import math
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from ..constants import LIMIT_REL_TOL, QUANTITIES
from ..errors import GateError, GltrackError
from ..export.plan import ExportPlan, plan_export
from ..export.units import Units
from ..spec.build import compile_spec, parse_spec
from ..spec.schema import Crane3dModel, CraneModel, Ros2Options, derivative_order
from . import readers
from .readers import ReadError, ReadStream

__all__ = ["check_folder", "GateReport", "Violation", "Problem", "DEFAULT_FD_TOL", "verification_file"]

DEFAULT_FD_TOL = 0.01
COLUMN = {"velocity": "_vel", "acceleration": "_acc"}
#: sum of |stencil weights| of the central differences, times dt^order
_STENCIL_GAIN = {"velocity": 1.0, "acceleration": 4.0, "jerk": 3.0}
#: the standard files of every compiled folder
STANDARD_FILES = ("setpoints.csv", "trajectory.csv", "setpoints.json", "spec.yaml")
#: samples at or after the last: |k - round(k)| up to this is on the cycle (as the resampler)
_ON_CYCLE = 1e-7


def verification_file(name: str) -> bool:
    """Files ``gltrack verify`` / ``gltrack evaluate`` add to a folder (not in the manifest:
    they are results about the setpoints, not setpoints a controller plays)."""
    return name.startswith("verify") or name.startswith("evaluate") or name == "report.html"


@dataclass
class Violation:
    quantity: str
    axis: str  # an input axis or "norm"
    source: str  # "column xT_vel", "central difference of xT", "position xT"
    value: float
    limit: float
    k: int
    t: float
    lower: float | None = None
    file: str = "setpoints.csv"

    def line(self, folder: str) -> str:
        where = f"at k={self.k} (t={self.t:.6g} s)"
        if self.lower is not None:
            return (f"{folder}: {self.file}: position {self.axis}: {self.source} {self.value:.9g} outside "
                    f"[{self.lower:.9g}, {self.limit:.9g}] {where}")
        name = "norm over the axes" if self.axis == "norm" else self.axis
        return (f"{folder}: {self.file}: {self.quantity} {name}: {self.source} peak {self.value:.9g} > limit "
                f"{self.limit:.9g} {where}")


@dataclass
class Problem:
    """Anything but a limit: ``code`` 1 (rest, agreement) or 2 (missing, corrupt, changed)."""

    code: int
    file: str | None
    message: str

    def line(self, folder: str) -> str:
        return f"{folder}: {self.file}: {self.message}" if self.file else f"{folder}: {self.message}"


@dataclass
class GateReport:
    folder: str
    mode: str  # "per-axis" or "norm"
    checked: int
    violations: list[Violation]
    fd_tol: float
    problems: list[Problem] = field(default_factory=list)
    files: list[str] = field(default_factory=list)  # the streams checked

    @property
    def ok(self) -> bool:
        return not self.violations and not self.problems

    @property
    def exit_code(self) -> int:
        codes = [p.code for p in self.problems] + [1 for _ in self.violations]
        return max(codes, default=0)

    def lines(self) -> list[tuple[int, str]]:
        """``(code, line)`` of every problem, in the order found."""
        out = [(p.code, p.line(self.folder)) for p in self.problems if p.code == 2]
        out += [(1, v.line(self.folder)) for v in self.violations]
        out += [(p.code, p.line(self.folder)) for p in self.problems if p.code != 2]
        return out

    def summary(self) -> str:
        return (f"{self.folder}: OK: manifest, {len(self.files)} streams ({', '.join(self.files)}): grid, "
                f"{self.checked} limit checks ({self.mode}; written columns exactly, central differences "
                f"within {100 * self.fd_tol:g} %), rest at both ends, agreement with setpoints.csv")


# ---- the folder and its manifest ----------------------------------------------------------


def _read_spec(folder: Path, label: str):
    spec_path = folder / "spec.yaml"
    try:
        raw = spec_path.read_bytes()
    except FileNotFoundError:
        raise GateError(f"{label}: no spec.yaml (not a gltrack output folder?)") from None
    except OSError as exc:
        raise GateError(f"{label}: cannot read spec.yaml: {exc.strerror}") from None
    try:
        spec, lines = parse_spec(raw, str(spec_path))
        problem = compile_spec(spec, lines, str(spec_path), memory_budget=2**62)
    except GltrackError as exc:
        raise GateError(f"{label}: spec.yaml is not a valid spec: {exc}") from None
    return raw, spec, problem


def _expected_files(plan: ExportPlan) -> list[str]:
    names = list(STANDARD_FILES)
    if plan.explicit:
        from_formats = {"cam": ("cam.csv",), "ros2": ("joint_trajectory.yaml", "multi_dof_trajectory.yaml"),
                        "urscript": ("program.script",)}
        for f in plan.formats:
            for name in from_formats.get(f, ()):
                if name == "multi_dof_trajectory.yaml" and plan.cartesian_axes is None:
                    continue
                names.append(name)
    return names


def _check_manifest(folder: Path, raw: bytes, expected: list[str], problems: list[Problem]) -> None:
    path = folder / "report.json"
    if not path.is_file():
        problems.append(Problem(2, "report.json", "missing: its manifest lists the files to check "
                                "(not a complete gltrack output folder; compile again)"))
        return
    try:
        rep = json.loads(path.read_text(encoding="utf-8"))
    except (OSError, ValueError) as exc:
        problems.append(Problem(2, "report.json", f"unreadable: {exc}"))
        return
    if not isinstance(rep, dict):
        problems.append(Problem(2, "report.json", "not a gltrack report"))
        return
    spec_changed = rep.get("spec_sha256") != hashlib.sha256(raw).hexdigest()
    if spec_changed:
        problems.append(Problem(2, "spec.yaml", "is not the spec report.json was computed from (sha256 differs)"))
    man = rep.get("manifest")
    if not isinstance(man, dict):
        problems.append(Problem(2, "report.json", "has no manifest (written by an older gltrack, or edited): "
                                "compile again"))
        return
    present = {p.name for p in folder.iterdir()}
    for name in sorted(man):
        entry = man[name]
        p = folder / name
        if name not in present or not p.is_file():
            problems.append(Problem(2, name, "missing (listed in report.json's manifest)"))
            continue
        data = p.read_bytes()
        if name == "spec.yaml" and spec_changed:
            continue  # said above
        if not isinstance(entry, dict) or entry.get("sha256") != hashlib.sha256(data).hexdigest():
            size = entry.get("bytes") if isinstance(entry, dict) else None
            problems.append(Problem(2, name, f"changed since it was compiled: sha256 differs from report.json's "
                                    f"manifest ({len(data)} bytes, the manifest says {size})"))
    for name in expected:
        if name not in man and (folder / name).is_file():
            problems.append(Problem(2, name, "not in report.json's manifest (the manifest was edited)"))
        elif name not in man:
            problems.append(Problem(2, name, "missing: spec.yaml asks for it and report.json's manifest lacks it"))
    for name in sorted(present - set(man) - {"report.json"} - set(expected)):
        if not verification_file(name):
            problems.append(Problem(2, name, "not written by gltrack compile (an extra file, not in report.json's "
                                    "manifest)"))


# ---- what the spec says the streams must be ----------------------------------------------


@dataclass
class Expect:
    axes: list[str]  # the inputs
    cycle: float
    samples: int
    rest_first: np.ndarray  # (q,) rest input at the first waypoint
    rest_last: np.ndarray
    rest_unique: bool
    A: np.ndarray
    B: np.ndarray
    C: np.ndarray
    W0: np.ndarray
    W1: np.ndarray
    #: the derivatives that are zero at both ends: the velocity, and with a jerk weight the
    #: acceleration (the rest conditions of the problem as stated; without a jerk weight the
    #: end acceleration is the optimum's natural value)
    rest_quantities: tuple[str, ...] = ("velocity",)


def _stream_samples(n: int, dt: float, cycle: float) -> int:
    """Samples of the stream on ``cycle`` covering the horizon ``(n - 1) dt`` of the grid,
    the final dwell extended to the next multiple of the cycle."""
    if abs(cycle - dt) <= 1e-12 * max(cycle, dt):
        return n
    ratio = (n - 1) * dt / cycle
    last = round(ratio)
    if abs(ratio - last) > _ON_CYCLE:
        last = math.ceil(ratio)
    return int(last) + 1


def _rest_input(spec, model, y: np.ndarray) -> tuple[np.ndarray, bool]:
    """The input holding the tracked outputs at ``y``: for the crane the trolley above the
    load; otherwise the ``u`` of ``[A B; C 0][x; u] = [0; y]`` (unique when the block matrix
    has full column rank)."""
    if isinstance(spec.model, CraneModel):
        return np.asarray(y, dtype=float).copy(), True
    if isinstance(spec.model, Crane3dModel):  # trolley above the load, rope length height - z
        y = np.asarray(y, dtype=float)
        return np.array([y[0], y[1], spec.model.params.height - y[2]]), True
    p, q, r = model.p, model.q, model.r
    K = np.block([[model.A, model.B], [model.C, np.zeros((r, q))]])
    rhs = np.concatenate([np.zeros(p), y])
    sol, *_ = np.linalg.lstsq(K, rhs, rcond=None)
    return sol[p:], bool(np.linalg.matrix_rank(K) == p + q)


def _expect(spec, problem, plan: ExportPlan) -> Expect:
    model, ref = problem.written_model, problem.reference
    W = np.asarray(spec.reference.waypoints, dtype=float)
    cycle = float(plan.cycle)
    samples = _stream_samples(int(ref.n), float(ref.dt), cycle)
    u0, unique = _rest_input(spec, model, W[0])
    u1, _ = _rest_input(spec, model, W[-1])
    rest = ("velocity",) if derivative_order(spec.weights) <= 2 else ("velocity", "acceleration")
    return Expect(list(model.inputs), cycle, samples, u0, u1, unique, model.A, model.B, model.C, W[0], W[-1], rest)


# ---- reading the streams -----------------------------------------------------------------


def _read_streams(folder: Path, spec, plan: ExportPlan, exp: Expect, expected: list[str],
                  problems: list[Problem]) -> dict[str, ReadStream]:
    out: dict[str, ReadStream] = {}
    cart = [exp.axes[i] for i in plan.cartesian_axes] if plan.cartesian_axes is not None else None
    frame = plan.frame.as_dict() if plan.frame is not None else None
    for name in readers.STREAM_FILES:
        if name not in expected:
            continue
        path = folder / name
        try:
            text = path.read_text(encoding="utf-8")
        except FileNotFoundError:
            continue  # named by the manifest check
        except (OSError, UnicodeDecodeError) as exc:
            problems.append(Problem(2, name, f"cannot read: {exc}"))
            continue
        try:
            if name == "setpoints.csv":
                st = readers.read_setpoints_csv(text, name)
            elif name == "setpoints.json":
                st = readers.read_setpoints_json(text, name)
            elif name == "cam.csv":
                o = plan.cam
                st = readers.read_cam_csv(text, exp.axes, Units.of(plan.units["cam"]), o.delimiter, o.header,
                                          o.decimals, name)
            elif name == "joint_trajectory.yaml":
                ros = plan.ros2 or Ros2Options()
                st = readers.read_joint_trajectory(text, list(ros.joint_names or exp.axes), exp.axes, name)
            elif name == "multi_dof_trajectory.yaml":
                ros = plan.ros2 or Ros2Options()
                st = readers.read_multi_dof_trajectory(text, ros.cartesian_joint, ros.frame_id, frame, cart, name)
            else:
                u = plan.urscript
                st = readers.read_program(text, frame, cart, 7, exp.cycle, u.lookahead_time, u.gain, name)
        except ReadError as exc:
            where = f"line {exc.line}: " if exc.line else ""
            problems.append(Problem(2, name, f"{where}{exc.message}"))
            continue
        out[name] = st
    return out


# ---- the checks --------------------------------------------------------------------------


def _check_identity(st: ReadStream, exp: Expect, sha: str, cart, problems: list[Problem]) -> bool:
    """The stream's spec hash and axes; False when nothing more can be checked."""
    for code, msg in st.problems:
        problems.append(Problem(code, st.file, msg))
    if st.spec_sha256 is not None and st.spec_sha256 != sha:
        problems.append(Problem(2, st.file, f"generated from another spec (sha256 {st.spec_sha256[:12]}…, "
                                f"this folder's spec.yaml is {sha[:12]}…)"))
    want = list(cart) if st.file in ("multi_dof_trajectory.yaml", "program.script") else exp.axes
    if st.axes != want:
        problems.append(Problem(2, st.file, f"axes are {', '.join(st.axes)}, expected {', '.join(want)} "
                                "(columns swapped, or a stream of another spec)"))
        return False
    return True


def _check_grid(st: ReadStream, exp: Expect, problems: list[Problem]) -> bool:
    """A complete uniform grid ``t_k = k · cycle``, k = 0 .. samples - 1."""
    n = st.n
    m = min(n, exp.samples)
    k = np.arange(m)
    tol = st.t_resolution + 1e-9 * max(exp.cycle, 1e-12) + 1e-12 * max(1.0, (m - 1) * exp.cycle)
    dev = np.abs(st.t[:m] - k * exp.cycle)
    bad = np.flatnonzero(dev > tol)
    ok = True
    if len(bad):
        i = int(bad[0])
        prev = f" after t={st.t[i - 1]:.9g} s" if i else ""
        problems.append(Problem(2, st.file, f"{st.where(i)}: t is {st.t[i]:.9g} s{prev}, expected "
                                f"{i * exp.cycle:.9g} s (k · {exp.cycle:g} s): the grid has a gap, a repeated "
                                "or re-ordered sample, or another cycle"))
        ok = False
    if n != exp.samples:
        end = (exp.samples - 1) * exp.cycle
        what = "truncated: the path does not end" if n < exp.samples else "longer than the path"
        problems.append(Problem(2, st.file, f"{n} samples (t = {st.t[0]:.6g} .. {st.t[-1]:.6g} s), expected "
                                f"{exp.samples} (t = 0 .. {end:.6g} s on the {exp.cycle:g} s cycle): {what}"))
        ok = False
    return ok


def _central(u: np.ndarray, dt: float) -> dict[str, tuple[np.ndarray, np.ndarray]]:
    """Second-order central differences: quantity -> (sample indices, values)."""
    n = len(u)
    k1 = np.arange(1, n - 1)
    k3 = np.arange(2, n - 2)
    return {
        "velocity": (k1, (u[2:] - u[:-2]) / (2 * dt)),
        "acceleration": (k1, (u[2:] - 2 * u[1:-1] + u[:-2]) / dt**2),
        "jerk": (k3, (u[4:] - 2 * u[3:-1] + 2 * u[1:-3] - u[:-4]) / (2 * dt**3)),
    }


def _check_limits(st: ReadStream, lim, dt: float, fd_tol: float, violations: list[Violation]) -> int:
    axes = st.axes
    n = st.n
    if n < 5:
        return 0
    t = st.t
    pos = st.quantities["position"]
    u = {ax: pos[:, j] for j, ax in enumerate(axes)}
    fd = {ax: _central(u[ax], dt) for ax in axes}
    res_p = st.resolution.get("position", 0.0)
    names = {"setpoints.csv": "column {ax}{col}"}
    norm = bool(lim.norm)
    root_q = math.sqrt(len(axes)) if norm else 1.0
    checked = 0
    for q in QUANTITIES:
        L = getattr(lim, q)
        if L is None:
            continue
        written = q in COLUMN and q in st.quantities
        res_col = st.resolution.get(q, 0.0) * root_q
        quant = _STENCIL_GAIN[q] * res_p / dt ** QUANTITIES[q] * root_q
        if norm:
            ks, _ = fd[axes[0]][q]
            s = [("central differences of the positions",
                  np.linalg.norm(np.column_stack([fd[ax][q][1] for ax in axes]), axis=1), ks, fd_tol, quant)]
            if written:
                col = st.quantities[q]
                s.insert(0, (f"the {q} columns" if st.file != "setpoints.csv" else f"columns *{COLUMN[q]}",
                             np.linalg.norm(col, axis=1), np.arange(n), 0.0, res_col))
            series = {"norm": s}
            limits = {"norm": float(L)}
        else:
            limits = {ax: float(L[ax]) if isinstance(L, dict) else float(L)
                      for ax in axes if not isinstance(L, dict) or ax in L}
            series = {}
            for j, ax in enumerate(axes):
                if ax not in limits:
                    continue
                s = []
                if written:
                    label = names.get(st.file, "the written {q} of {ax}").format(ax=ax, col=COLUMN[q], q=q)
                    s.append((label, np.abs(st.quantities[q][:, j]), np.arange(n), 0.0, res_col))
                ks, vals = fd[ax][q]
                s.append((f"central difference of {ax}", np.abs(vals), ks, fd_tol, quant))
                series[ax] = s
        for ax, Lx in limits.items():
            for source, vals, ks, tol, extra in series[ax]:
                checked += 1
                i = int(np.argmax(vals))
                if vals[i] > Lx * (1 + max(tol, LIMIT_REL_TOL)) + extra:
                    k = int(ks[i])
                    violations.append(Violation(q, ax, source, float(vals[i]), Lx, k, float(t[k]), file=st.file))
    for ax, (lo, hi) in (lim.position or {}).items():
        if ax not in u:
            continue
        checked += 1
        col = u[ax]
        tol = LIMIT_REL_TOL * max(abs(lo), abs(hi), 1e-12) + res_p
        kh, kl = int(np.argmax(col)), int(np.argmin(col))
        if col[kh] > hi + tol:
            violations.append(Violation("position", ax, "position", float(col[kh]), hi, kh, float(t[kh]),
                                        lower=lo, file=st.file))
        if col[kl] < lo - tol:
            violations.append(Violation("position", ax, "position", float(col[kl]), hi, kl, float(t[kl]),
                                        lower=lo, file=st.file))
    return checked


def _check_rest(st: ReadStream, exp: Expect, problems: list[Problem]) -> None:
    """First and last sample at rest at the first and last waypoint."""
    idx = [exp.axes.index(a) for a in st.axes]
    pos = st.quantities["position"]
    scale = max(1.0, float(np.abs(exp.W0).max()), float(np.abs(exp.W1).max()),
                float(np.abs(exp.rest_first).max()), float(np.abs(exp.rest_last).max()))
    tol = {"position": st.resolution.get("position", 0.0) + 1e-9 * scale,
           "velocity": st.resolution.get("velocity", 0.0) + 1e-8 * scale,
           "acceleration": st.resolution.get("acceleration", 0.0) + 1e-6 * scale}
    for k, which, u_rest, y in ((0, "first", exp.rest_first, exp.W0), (st.n - 1, "last", exp.rest_last, exp.W1)):
        got = pos[k]
        if exp.rest_unique:
            want = u_rest[idx]
            dev = np.abs(got - want)
            if dev.max() > tol["position"]:
                j = int(np.argmax(dev))
                problems.append(Problem(1, st.file, f"{st.where(k)}: {st.axes[j]} is {got[j]:.9g}, not at rest at "
                                        f"the {which} waypoint {y.tolist()} ({st.axes[j]} = {want[j]:.9g}): "
                                        f"off by {dev[j]:.3g}"))
        elif len(idx) == len(exp.axes):
            # no unique rest input: is there a rest state x with A x = -B u, C x = y for the written u?
            M = np.vstack([exp.A, exp.C])
            rhs = np.concatenate([-exp.B @ got, y])
            x, *_ = np.linalg.lstsq(M, rhs, rcond=None)
            r = float(np.abs(M @ x - rhs).max())
            if r > 1e-7 * scale:
                problems.append(Problem(1, st.file, f"{st.where(k)}: the input {got.tolist()} holds no rest state at "
                                        f"the {which} waypoint {y.tolist()} (residual {r:.3g})"))
        for q in exp.rest_quantities:
            if q in st.quantities:
                v = st.quantities[q][k]
                j = int(np.argmax(np.abs(v)))
                if abs(v[j]) > tol[q]:
                    problems.append(Problem(1, st.file, f"{st.where(k)}: {q} of {st.axes[j]} is {v[j]:.9g}, not 0: "
                                            f"the {which} sample is not at rest"))


def _check_agreement(st: ReadStream, ref: ReadStream, exp: Expect, problems: list[Problem]) -> None:
    """The stream and ``setpoints.csv`` at their common samples, to the written precision."""
    idx = [ref.axes.index(a) for a in st.axes]
    m = min(st.n, ref.n)
    if m == 0:
        return
    for q in ("position", "velocity", "acceleration"):
        if q not in st.quantities or q not in ref.quantities:
            continue
        a = st.quantities[q][:m]
        b = ref.quantities[q][:m, idx]
        tol = st.resolution.get(q, 0.0) + ref.resolution.get(q, 0.0) + \
            1e-12 * np.maximum(np.maximum(np.abs(a), np.abs(b)), 1e-3)
        bad = np.abs(a - b) > tol
        if bad.any():
            kk, jj = np.argwhere(bad)[0]
            count = int(bad.any(axis=1).sum())
            many = f"{count} samples disagree" if count != 1 else "1 sample disagrees"
            dev = np.abs(a - b)
            kw, jw = np.unravel_index(int(np.argmax(dev)), dev.shape)
            unit = {"position": "m", "velocity": "m/s", "acceleration": "m/s^2"}[q]
            problems.append(Problem(1, st.file, f"{st.where(int(kk))}: {q} of {st.axes[jj]} is "
                                    f"{a[kk, jj]:.9g} {unit}, setpoints.csv has {b[kk, jj]:.9g} "
                                    f"({many}, the largest by {dev[kw, jw]:.3g} {unit} at "
                                    f"k={int(kw)}; written precision {st.resolution.get(q, 0.0):.2g})"))


def check_folder(folder: str | Path, fd_tol: float = DEFAULT_FD_TOL) -> GateReport:
    """Check ``folder`` (an ``OUT/<name>`` of ``gltrack compile``).  Raises :class:`GateError`
    only when there is nothing to check (no folder, no valid ``spec.yaml``); every other
    problem is in the report (:attr:`GateReport.exit_code`)."""
    folder = Path(folder)
    label = str(folder)
    if not folder.is_dir():
        raise GateError(f"{label}: no such output folder")
    raw, spec, problem = _read_spec(folder, label)
    sha = hashlib.sha256(raw).hexdigest()
    plan = plan_export(spec, problem.written_model, problem.reference.dt)
    expected = _expected_files(plan)
    problems: list[Problem] = []
    _check_manifest(folder, raw, expected, problems)
    exp = _expect(spec, problem, plan)
    cart = [exp.axes[i] for i in plan.cartesian_axes] if plan.cartesian_axes is not None else None
    streams = _read_streams(folder, spec, plan, exp, expected, problems)
    if "setpoints.csv" not in streams and not (folder / "setpoints.csv").exists():
        if not any(p.file == "setpoints.csv" for p in problems):
            problems.append(Problem(2, "setpoints.csv", "missing (not a gltrack output folder?)"))
    lim = spec.limits
    for key in ("velocity", "acceleration", "jerk", "position"):
        val = getattr(lim, key)
        if isinstance(val, dict):
            for ax in val:
                if ax not in exp.axes:
                    raise GateError(f"{label}: limits.{key}.{ax}: no such input axis (axes: {', '.join(exp.axes)})")
    violations: list[Violation] = []
    checked = 0
    good: dict[str, ReadStream] = {}
    for name, st in streams.items():
        if not _check_identity(st, exp, sha, cart, problems):
            continue
        _check_grid(st, exp, problems)
        checked += _check_limits(st, lim, exp.cycle, fd_tol, violations)
        if st.n:
            _check_rest(st, exp, problems)
        good[name] = st
    ref = good.get("setpoints.csv")
    if ref is not None:
        for name, st in good.items():
            if name != "setpoints.csv":
                _check_agreement(st, ref, exp, problems)
    return GateReport(label, "norm" if lim.norm else "per-axis", checked, violations, fd_tol, problems,
                      list(good))
