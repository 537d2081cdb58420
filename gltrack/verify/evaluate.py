"""``gltrack evaluate``: compare load positions measured on the machine with the plan.

The measured CSV has a header row with a ``t`` column (s) and one column per tracked output
of the spec, named as the outputs (for cranes ``xL``, ``yL``); other columns are ignored,
lines starting with ``#`` are comments.  Any sampling: the times need only increase.

Time alignment.  A measurement's clock rarely starts with the setpoint stream.  The offset
``tau`` (seconds *subtracted* from the measured ``t``) is estimated by cross-correlating the
velocities of the measured outputs with those of the prediction (both on the setpoint grid,
the measured ones linearly resampled), with a parabolic fit through the correlation peak,
then refined by minimising the rms distance to the prediction within two samples of it.
``--offset none`` keeps the measured times, ``--offset 0.25`` imposes one.

Errors are Euclidean over the tracked outputs (and per output), at the measured samples
whose aligned time lies in the plan's horizon ``[0, t_end]``; the reference and the
prediction are interpolated linearly between their samples.
"""

from __future__ import annotations

import csv
import hashlib
import io
import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from .._version import __version__
from ..errors import OptionError, SpecError
from ..io.text import csv_text, json_dumps
from ..report.plots import evaluate_plots

__all__ = ["Evaluation", "read_measured", "estimate_offset", "evaluate", "evaluate_files"]


@dataclass
class Evaluation:
    out: object
    measured_file: str
    t_raw: np.ndarray
    measured: np.ndarray
    offset: float
    t_aligned: np.ndarray
    t_eval: np.ndarray
    err_reference: np.ndarray
    err_prediction: np.ndarray
    doc: dict

    @property
    def ok(self) -> bool:
        return bool(self.doc["ok"])


def read_measured(path: str | Path, outputs: tuple[str, ...]) -> tuple[np.ndarray, np.ndarray, bytes]:
    """``t (N,)``, the outputs ``(N, r)`` and the file's bytes; one-line :class:`SpecError`
    naming the file and line for anything unreadable."""
    path = Path(path)
    src = str(path)
    try:
        if path.is_dir():
            raise SpecError("is a directory, not a CSV file", file=src)
        raw = path.read_bytes()
    except FileNotFoundError:
        raise SpecError("no such file", file=src) from None
    except OSError as exc:
        raise SpecError(f"cannot read: {exc.strerror}", file=src) from None
    try:
        text = raw.decode("utf-8-sig")
    except UnicodeDecodeError:
        raise SpecError("not a UTF-8 text file", file=src) from None
    rows = [(i, r) for i, r in enumerate(csv.reader(io.StringIO(text)), start=1)
            if r and not r[0].lstrip().startswith("#") and any(c.strip() for c in r)]
    if not rows:
        raise SpecError("empty file (expected a header row: t," + ",".join(outputs) + ")", file=src)
    hline, header = rows[0]
    header = [h.strip() for h in header]
    need = ("t",) + tuple(outputs)
    missing = [c for c in need if c not in header]
    if missing:
        raise SpecError(f"missing column(s) {', '.join(missing)} (header: {','.join(header)}; "
                        f"expected t and the tracked outputs {', '.join(outputs)})", file=src, line=hline)
    idx = [header.index(c) for c in need]
    data = []
    for line, r in rows[1:]:
        if len(r) < len(header):
            raise SpecError(f"has {len(r)} columns, the header has {len(header)}", file=src, line=line)
        try:
            vals = [float(r[i]) for i in idx]
        except ValueError:
            raise SpecError("a value is not a number", file=src, line=line) from None
        if not all(math.isfinite(v) for v in vals):
            raise SpecError("a value is not finite", file=src, line=line)
        data.append((line, vals))
    if len(data) < 2:
        raise SpecError("needs at least 2 data rows", file=src)
    arr = np.array([v for _, v in data])
    t = arr[:, 0]
    bad = np.nonzero(np.diff(t) <= 0)[0]
    if bad.size:
        raise SpecError("t must increase from row to row", file=src, line=data[int(bad[0]) + 1][0])
    return t, arr[:, 1:], raw


def _interp_rows(t: np.ndarray, tg: np.ndarray, Y: np.ndarray) -> np.ndarray:
    return np.column_stack([np.interp(t, tg, Y[:, j]) for j in range(Y.shape[1])])


def estimate_offset(t_m: np.ndarray, Y_m: np.ndarray, t_p: np.ndarray, Y_p: np.ndarray,
                    max_offset: float = 2.0) -> float:
    """Offset ``tau`` such that ``Y_m(t)`` matches ``Y_p(t - tau)`` (s): cross-correlation of
    the velocities on the grid of ``t_p``, parabolic peak, least-squares refinement."""
    from scipy.optimize import minimize_scalar  # noqa: PLC0415 (loaded only for the offset search)

    dt = float(t_p[1] - t_p[0])
    g = np.arange(t_m[0], t_m[-1] + 0.5 * dt, dt)
    if len(g) < 3:
        raise SpecError("the measurement is too short to estimate a time offset", file="<measured>")
    vm = np.gradient(_interp_rows(g, t_m, Y_m), dt, axis=0)
    vp = np.gradient(Y_p, dt, axis=0)
    L = int(math.ceil(max_offset / dt))
    lags = np.arange(-L, L + 1)
    # vp at g - lag*dt (zero outside the plan: it is at rest there)
    c = np.zeros(len(lags))
    for i, lag in enumerate(lags):
        ts = g - lag * dt
        vs = np.column_stack([np.interp(ts, t_p, vp[:, j], left=0.0, right=0.0) for j in range(vp.shape[1])])
        c[i] = float(np.sum(vm * vs))
    k = int(np.argmax(c))
    frac = 0.0
    if 0 < k < len(c) - 1:
        den = c[k - 1] - 2 * c[k] + c[k + 1]
        if den < 0:
            frac = 0.5 * (c[k - 1] - c[k + 1]) / den
    tau0 = (lags[k] + frac) * dt

    def cost(tau):
        ta = t_m - tau
        sel = (ta >= t_p[0]) & (ta <= t_p[-1])
        if sel.sum() < 2:
            return np.inf
        return float(np.mean(np.sum((Y_m[sel] - _interp_rows(ta[sel], t_p, Y_p)) ** 2, axis=1)))

    res = minimize_scalar(cost, bounds=(tau0 - 2 * dt, tau0 + 2 * dt), method="bounded",
                          options={"xatol": 1e-6 * max(dt, 1e-3)})
    return float(res.x) if res.success and cost(res.x) <= cost(tau0) else float(tau0)


def _errors(E: np.ndarray, t: np.ndarray, outputs) -> dict:
    e = np.linalg.norm(E, axis=1)
    k = int(np.argmax(e))
    return {"rms": float(np.sqrt(np.mean(e**2))), "max": float(e[k]), "max_t": float(t[k]),
            "per_output": {o: {"rms": float(np.sqrt(np.mean(E[:, j] ** 2))), "max": float(np.abs(E[:, j]).max())}
                           for j, o in enumerate(outputs)}}


def evaluate(out, measured: str | Path, *, offset: str | float = "auto", max_offset: float = 2.0,
             tol_reference: float | None = None, tol_prediction: float | None = None) -> Evaluation:
    """Compare a measured CSV with the reference and the prediction of ``out``."""
    model = out.model
    t_m, Y_m, raw = read_measured(measured, tuple(model.outputs))
    t_p = out.t
    Y_p = out.predicted_outputs
    if offset == "auto":
        if not max_offset > 0:
            raise OptionError("max_offset", f"must be > 0, got {max_offset!r}")
        tau, method = estimate_offset(t_m, Y_m, t_p, Y_p, max_offset), "cross-correlation"
    elif offset == "none":
        tau, method = 0.0, "none"
    else:
        try:
            tau = float(offset)
        except (TypeError, ValueError):
            raise OptionError("offset", f"must be auto, none or seconds, got {offset!r}") from None
        if not math.isfinite(tau):
            raise OptionError("offset", f"must be finite, got {offset!r}")
        method = "given"
    ta = t_m - tau
    sel = (ta >= t_p[0] - 1e-12) & (ta <= t_p[-1] + 1e-12)
    if sel.sum() < 2:
        raise SpecError(f"no measured samples fall in the plan's horizon [0, {t_p[-1]:g}] s after the time "
                        f"offset {tau:g} s", file=str(measured))
    te = ta[sel]
    Ym = Y_m[sel]
    ref = _interp_rows(te, t_p, out.ref)
    pred = _interp_rows(te, t_p, Y_p)
    er, ep = Ym - ref, Ym - pred
    m_ref, m_pred = _errors(er, te, model.outputs), _errors(ep, te, model.outputs)
    failures = []
    for lab, tol, mm in (("reference", tol_reference, m_ref), ("prediction", tol_prediction, m_pred)):
        if tol is not None and not mm["max"] <= tol:
            failures.append(f"max error vs {lab} {mm['max']:.4g} > tolerance {tol:g}")
    doc = {
        "schema": "gltrack.evaluate/1",
        "ok": not failures,
        "spec": out.name,
        "spec_sha256": out.report.get("spec_sha256"),
        "gltrack_version": __version__,
        "measured_file": Path(measured).name,
        "measured_sha256": hashlib.sha256(raw).hexdigest(),
        "samples": int(len(t_m)),
        "outputs": list(model.outputs),
        "offset_s": tau,
        "offset_method": method,
        "compared_samples": int(sel.sum()),
        "t_from": float(te[0]),
        "t_to": float(te[-1]),
        "reference": m_ref,
        "prediction": m_pred,
        "tolerances": {"reference": tol_reference, "prediction": tol_prediction},
        "failures": failures,
    }
    return Evaluation(out, str(measured), t_m, Y_m, tau, ta, te, np.linalg.norm(er, axis=1),
                      np.linalg.norm(ep, axis=1), doc)


def owned_by_evaluate(name: str) -> bool:
    return name.startswith("evaluate") or name == "report.html"


def evaluate_files(ev: Evaluation, plots: bool = True) -> dict[str, str | bytes]:
    files: dict[str, str | bytes] = {}
    out = ev.out
    model = out.model
    sel = (ev.t_aligned >= out.t[0] - 1e-12) & (ev.t_aligned <= out.t[-1] + 1e-12)
    te = ev.t_aligned[sel]
    ref = _interp_rows(te, out.t, out.ref)
    pred = _interp_rows(te, out.t, out.predicted_outputs)
    header = ["t_measured", "t"] + [f"measured_{o}" for o in model.outputs] + [f"ref_{o}" for o in model.outputs] \
        + [f"pred_{o}" for o in model.outputs] + ["err_reference", "err_prediction"]
    cols = [ev.t_raw[sel], te] + [ev.measured[sel][:, j] for j in range(model.r)] \
        + [ref[:, j] for j in range(model.r)] + [pred[:, j] for j in range(model.r)] \
        + [ev.err_reference, ev.err_prediction]
    files["evaluate-aligned.csv"] = csv_text(header, cols, ints=0)
    if plots:
        images = evaluate_plots(ev)
        files.update(images)
        ev.doc["plots"] = [k for k in images if k.endswith(".png")]
    files["evaluate.json"] = json_dumps(ev.doc)
    return files
