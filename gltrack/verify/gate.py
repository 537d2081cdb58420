"""The deployment gate: ``gltrack check OUT/<name>``.

Re-checks a written output folder against the limits of the spec copied into it, with no
code in common with the solver (this module imports neither the GLS solve nor the
differentiation matrices): it reads ``spec.yaml`` (for the limits and ``dt``) and
``setpoints.csv`` and checks

* the written columns ``<u>_vel``, ``<u>_acc`` against the velocity and acceleration
  limits, exactly (up to a relative 1e-9, as the compiler does);
* central differences of the written positions ``<u>`` (second order:
  ``(u[k+1] - u[k-1]) / 2dt``, ``(u[k+1] - 2u[k] + u[k-1]) / dt^2``,
  ``(u[k+2] - 2u[k+1] + 2u[k-1] - u[k-2]) / 2dt^3``, at the samples where the stencil fits)
  against the velocity, acceleration and jerk limits; these are what a controller that
  differentiates the positions sees, and they differ from the written local-polynomial
  derivatives by their truncation error, so they may exceed the limit by ``fd_tol``
  (relative, default 1 %);
* the positions against ``limits.position`` (exactly).

Limits are per axis, or with ``norm: true`` on the Euclidean norm over the axes, sample
by sample.  A folder that is missing, incomplete or unreadable, or whose ``spec.yaml`` is
not the one ``report.json`` was computed from, is an error (exit 2), not a pass.
"""

from __future__ import annotations

import hashlib
import json
import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ..constants import LIMIT_REL_TOL, QUANTITIES
from ..errors import GateError, SpecError
from ..io.text import parse_setpoints_header
from ..spec.build import parse_spec

__all__ = ["check_folder", "GateReport", "Violation", "DEFAULT_FD_TOL"]

DEFAULT_FD_TOL = 0.01
COLUMN = {"velocity": "_vel", "acceleration": "_acc"}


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

    def line(self, folder: str) -> str:
        where = f"at k={self.k} (t={self.t:.6g} s)"
        if self.lower is not None:
            return (f"{folder}: position {self.axis}: {self.source} {self.value:.9g} outside "
                    f"[{self.lower:.9g}, {self.limit:.9g}] {where}")
        name = "norm over the axes" if self.axis == "norm" else self.axis
        return (f"{folder}: {self.quantity} {name}: {self.source} peak {self.value:.9g} > limit "
                f"{self.limit:.9g} {where}")


@dataclass
class GateReport:
    folder: str
    mode: str  # "per-axis" or "norm"
    checked: int
    violations: list[Violation]
    fd_tol: float

    @property
    def ok(self) -> bool:
        return not self.violations

    def summary(self) -> str:
        return (f"{self.folder}: OK: {self.checked} limit checks ({self.mode}; written columns exactly, "
                f"central differences of the positions within {100 * self.fd_tol:g} % of the limit)")


def _read_setpoints(path: Path, folder: str):
    try:
        text = path.read_text(encoding="utf-8")
    except FileNotFoundError:
        raise GateError(f"{folder}: no setpoints.csv (not a gltrack output folder?)") from None
    except (OSError, UnicodeDecodeError) as exc:
        raise GateError(f"{folder}: cannot read setpoints.csv: {exc}") from None
    lines = [ln for ln in text.splitlines() if ln.strip()]
    if not lines:
        raise GateError(f"{folder}: setpoints.csv is empty")
    header = [h.strip() for h in lines[0].split(",")]
    try:
        axes, scale = parse_setpoints_header(header)
    except ValueError as exc:
        raise GateError(f"{folder}: setpoints.csv: {exc}") from None
    rows = []
    for ln_no, ln in enumerate(lines[1:], start=2):
        parts = ln.split(",")
        if len(parts) != len(header):
            raise GateError(f"{folder}: setpoints.csv:{ln_no}: {len(parts)} fields, expected {len(header)}")
        try:
            vals = [float(p) for p in parts]
        except ValueError:
            raise GateError(f"{folder}: setpoints.csv:{ln_no}: not a number") from None
        if not all(math.isfinite(v) for v in vals):
            raise GateError(f"{folder}: setpoints.csv:{ln_no}: non-finite value")
        rows.append(vals)
    if len(rows) < 5:
        raise GateError(f"{folder}: setpoints.csv has {len(rows)} samples, too few to check")
    data = np.array(rows)
    if not np.array_equal(data[:, 0], np.arange(len(rows))):
        raise GateError(f"{folder}: setpoints.csv: column k is not 0, 1, 2, ...")
    return axes, data * scale[None, :]  # in SI units


def check_folder(folder: str | Path, fd_tol: float = DEFAULT_FD_TOL) -> GateReport:
    """Check ``folder`` (an ``OUT/<name>`` of ``gltrack compile``); raise :class:`GateError`
    when it cannot be checked."""
    folder = Path(folder)
    label = str(folder)
    if not folder.is_dir():
        raise GateError(f"{label}: no such output folder")
    spec_path = folder / "spec.yaml"
    try:
        raw = spec_path.read_bytes()
    except FileNotFoundError:
        raise GateError(f"{label}: no spec.yaml (not a gltrack output folder?)") from None
    except OSError as exc:
        raise GateError(f"{label}: cannot read spec.yaml: {exc.strerror}") from None
    try:
        spec, _ = parse_spec(raw, str(spec_path))
    except SpecError as exc:
        raise GateError(f"{label}: spec.yaml is not a valid spec: {exc}") from None
    report_path = folder / "report.json"
    if report_path.exists():
        try:
            rep = json.loads(report_path.read_text(encoding="utf-8"))
        except (OSError, ValueError) as exc:
            raise GateError(f"{label}: report.json is unreadable: {exc}") from None
        want = rep.get("spec_sha256") if isinstance(rep, dict) else None
        if want is not None and want != hashlib.sha256(raw).hexdigest():
            raise GateError(f"{label}: spec.yaml is not the spec report.json was computed from (sha256 differs)")
    axes, data = _read_setpoints(folder / "setpoints.csv", label)
    # with an export block, setpoints.csv is the stream on the controller cycle
    export = getattr(spec, "export", None)
    dt = float(export.cycle if export is not None and export.cycle else spec.reference.dt)
    n = len(data)
    t = data[:, 1]
    if np.abs(t - np.arange(n) * dt).max() > 1e-9 * max(1.0, n * dt):
        raise GateError(f"{label}: setpoints.csv: column t is not k * dt with dt = {dt:g} s "
                        "(reference.dt, or export.cycle) from spec.yaml")
    lim = spec.limits
    for key in ("velocity", "acceleration", "jerk", "position"):
        val = getattr(lim, key)
        if isinstance(val, dict):
            for ax in val:
                if ax not in axes:
                    raise GateError(f"{label}: limits.{key}.{ax}: no such axis in setpoints.csv "
                                    f"(axes: {', '.join(axes)})")
    u = {ax: data[:, 2 + 3 * j] for j, ax in enumerate(axes)}
    cols = {(ax, q): data[:, 2 + 3 * j + 1 + i] for j, ax in enumerate(axes)
            for i, q in enumerate(("velocity", "acceleration"))}
    fd = {ax: _central(u[ax], dt) for ax in axes}
    norm = bool(lim.norm)
    violations: list[Violation] = []
    checked = 0
    for q in QUANTITIES:
        L = getattr(lim, q)
        if L is None:
            continue
        if norm:
            series = {"norm": [("central differences of the positions",
                                np.linalg.norm(np.column_stack([fd[ax][q][1] for ax in axes]), axis=1),
                                fd[axes[0]][q][0], fd_tol)]}
            if q in COLUMN:
                series["norm"].insert(0, (f"columns *{COLUMN[q]}",
                                          np.linalg.norm(np.column_stack([cols[(ax, q)] for ax in axes]), axis=1),
                                          np.arange(n), 0.0))
            limits = {"norm": float(L)}
        else:
            limits = {ax: float(L[ax]) if isinstance(L, dict) else float(L)
                      for ax in axes if not isinstance(L, dict) or ax in L}
            series = {}
            for ax in limits:
                s = []
                if q in COLUMN:
                    s.append((f"column {ax}{COLUMN[q]}", np.abs(cols[(ax, q)]), np.arange(n), 0.0))
                ks, vals = fd[ax][q]
                s.append((f"central difference of {ax}", np.abs(vals), ks, fd_tol))
                series[ax] = s
        for ax, Lx in limits.items():
            for source, vals, ks, tol in series[ax]:
                checked += 1
                i = int(np.argmax(vals))
                if vals[i] > Lx * (1 + max(tol, LIMIT_REL_TOL)):
                    k = int(ks[i])
                    violations.append(Violation(q, ax, source, float(vals[i]), Lx, k, float(t[k])))
    for ax, (lo, hi) in (lim.position or {}).items():
        checked += 1
        col = u[ax]
        tol = LIMIT_REL_TOL * max(abs(lo), abs(hi), 1e-12)
        kh, kl = int(np.argmax(col)), int(np.argmin(col))
        if col[kh] > hi + tol:
            violations.append(Violation("position", ax, "position", float(col[kh]), hi, kh, float(t[kh]), lower=lo))
        if col[kl] < lo - tol:
            violations.append(Violation("position", ax, "position", float(col[kl]), hi, kl, float(t[kl]), lower=lo))
    return GateReport(label, "norm" if norm else "per-axis", checked, violations, fd_tol)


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
