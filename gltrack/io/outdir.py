"""Read a compiled output folder ``OUT/<name>/`` back, and add files to it atomically.

``gltrack verify`` and ``gltrack evaluate`` work on what ``gltrack compile`` *wrote*: the
setpoints a robot would play, the predicted trajectory and the spec copy, never on a new
solve.  Everything they add goes into the same folder through
:func:`gltrack.writers.atomic_output_dir`: the folder is rebuilt as one set (the files
already there, byte for byte, plus the new ones) and swapped in, so a reader sees either
the old set or the new one, never a partial file.  A later ``gltrack compile`` replaces the
folder, so verification results never outlive the setpoints they verified.  (A compile of
the same spec running *while* a verify rebuilds the folder can be undone by it: the swap is
atomic, the read-copy-swap sequence is not locked.)
"""

from __future__ import annotations

import csv
import hashlib
import io
import json
import math
import shutil
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ..core.hermite import SetpointPath
from ..core.model import LinearModel
from ..errors import SpecError
from ..spec.build import CompiledSpec, load_spec
from .atomic import atomic_output_dir
from .text import parse_setpoints_header

__all__ = ["CompiledOutput", "load_output", "update_output", "REQUIRED"]

REQUIRED = ("setpoints.csv", "trajectory.csv", "report.json", "spec.yaml")


@dataclass
class CompiledOutput:
    """What ``OUT/<name>/`` holds, parsed and cross-checked."""

    folder: Path
    name: str
    compiled: CompiledSpec  # rebuilt from spec.yaml
    report: dict
    dt: float
    t: np.ndarray  # (n,)
    axes: tuple[str, ...]
    pos: np.ndarray  # (n, q) written setpoints
    vel: np.ndarray
    acc: np.ndarray
    ref: np.ndarray  # (n, r) reference as written in trajectory.csv
    states: np.ndarray  # (n, p) predicted states as written

    @property
    def model(self) -> LinearModel:
        return self.compiled.problem.written_model

    @property
    def predicted_outputs(self) -> np.ndarray:
        return self.states @ self.model.C.T


def _bad(path: Path, msg: str, line: int | None = None) -> SpecError:
    return SpecError(msg, file=str(path), line=line)


def _read_csv(path: Path) -> tuple[list[str], np.ndarray]:
    try:
        text = path.read_text(encoding="utf-8")
    except UnicodeDecodeError:
        raise _bad(path, "not a text file") from None
    except OSError as exc:
        raise _bad(path, f"cannot read: {exc.strerror}") from None
    rows = list(csv.reader(io.StringIO(text)))
    rows = [r for r in rows if r]
    if len(rows) < 3:
        raise _bad(path, "needs a header row and at least 2 data rows")
    header = [h.strip() for h in rows[0]]
    data = np.empty((len(rows) - 1, len(header)))
    for i, row in enumerate(rows[1:], start=2):
        if len(row) != len(header):
            raise _bad(path, f"has {len(row)} columns, the header has {len(header)}", line=i)
        try:
            data[i - 2] = [float(v) for v in row]
        except ValueError:
            raise _bad(path, "a value is not a number", line=i) from None
    if not np.all(np.isfinite(data)):
        i = int(np.argwhere(~np.isfinite(data))[0, 0]) + 2
        raise _bad(path, "a value is not finite", line=i)
    return header, data


def load_output(folder: str | Path) -> CompiledOutput:
    """Parse ``OUT/<name>/``; any missing, corrupt or inconsistent file is a one-line
    :class:`SpecError` (exit 2) naming it."""
    folder = Path(folder)
    if not folder.exists():
        raise _bad(folder, "no such output folder (run gltrack compile first)")
    if not folder.is_dir():
        raise _bad(folder, "not a folder (expected OUT/<name>/ written by gltrack compile)")
    for f in REQUIRED:
        if not (folder / f).is_file():
            raise _bad(folder / f, "missing: not a complete gltrack output folder (run gltrack compile again)")
    try:
        report = json.loads((folder / "report.json").read_text(encoding="utf-8"))
    except (ValueError, UnicodeDecodeError) as exc:
        raise _bad(folder / "report.json", f"not valid JSON ({exc})") from None
    if not isinstance(report, dict) or "spec_sha256" not in report or "dt" not in report:
        raise _bad(folder / "report.json", "not a gltrack report (no spec_sha256/dt)")
    raw = (folder / "spec.yaml").read_bytes()
    if hashlib.sha256(raw).hexdigest() != report["spec_sha256"]:
        raise _bad(folder / "spec.yaml", "does not match report.json (spec_sha256 differs): the folder was edited")
    compiled = load_spec(folder / "spec.yaml")
    name = str(report.get("spec") or folder.name)
    compiled.name = name
    model = compiled.problem.written_model
    dt = float(report["dt"])

    sp_path = folder / "setpoints.csv"
    header, sp = _read_csv(sp_path)
    export = report.get("export") if isinstance(report.get("export"), dict) else None
    if export is not None and header[:2] != ["k", "t"] or (export or {}).get("resampled"):
        # an export block: setpoints.csv is the controller stream (its cycle, its units)
        pos, vel, acc, n = _stream_on_grid(folder, sp_path, header, sp, export, dt, report, model)
    else:
        want = ["k", "t"] + [c for ax in model.inputs for c in (ax, f"{ax}_vel", f"{ax}_acc")]
        if header[: len(want)] != want:
            raise _bad(sp_path, f"header {','.join(header)} does not match the spec's inputs "
                       f"(expected {','.join(want)})", line=1)
        n = sp.shape[0]
        if "n" in report and int(report["n"]) != n:
            raise _bad(sp_path, f"has {n} samples, report.json says {report['n']}")
        k = sp[:, 0]
        if not np.array_equal(k, np.arange(n)):
            raise _bad(sp_path, "column k is not 0, 1, 2, ...")
        if np.abs(sp[:, 1] - k * dt).max() > 1e-9 * max(1.0, n * dt):
            raise _bad(sp_path, f"column t is not k*dt (dt = {dt:g} s from report.json)")
        q = model.q
        pos = sp[:, 2:2 + 3 * q:3]
        vel = sp[:, 3:3 + 3 * q:3]
        acc = sp[:, 4:4 + 3 * q:3]
    k = np.arange(n)

    tr_path = folder / "trajectory.csv"
    th, tr = _read_csv(tr_path)
    want_t = ["k", "t"] + [f"ref_{o}" for o in model.outputs] + list(model.states)
    if th[: len(want_t)] != want_t:
        raise _bad(tr_path, f"header {','.join(th)} does not match the spec (expected {','.join(want_t)})", line=1)
    if tr.shape[0] != n:
        raise _bad(tr_path, f"has {tr.shape[0]} samples, setpoints.csv has {n}")
    r = model.r
    ref = tr[:, 2:2 + r]
    states = tr[:, 2 + r:2 + r + model.p]
    if not math.isfinite(dt) or dt <= 0:
        raise _bad(folder / "report.json", f"dt must be > 0, got {dt!r}")
    return CompiledOutput(folder, name, compiled, report, dt, k * dt, tuple(model.inputs), pos, vel, acc,
                          ref, states)


def _stream_on_grid(folder, sp_path, header, sp, export, dt, report, model):
    """Setpoints of an exported stream (``t = k * cycle``, any units) evaluated on the solve
    grid by the same quintic Hermite interpolation the export used (exact where the samples
    coincide), so the simulators see what the controller plays and compare with the grid's
    prediction."""
    try:
        axes, scale = parse_setpoints_header(header)
    except ValueError as exc:
        raise _bad(sp_path, str(exc), line=1) from None
    if list(axes) != list(model.inputs):
        raise _bad(sp_path, f"axes {', '.join(axes)} do not match the spec's inputs {', '.join(model.inputs)}",
                   line=1)
    data = sp * scale[None, :]
    cycle = float(export.get("cycle") or dt)
    m = data.shape[0]
    if not np.array_equal(data[:, 0], np.arange(m)) or np.abs(data[:, 1] - np.arange(m) * cycle).max() > \
            1e-9 * max(1.0, m * cycle):
        raise _bad(sp_path, f"columns k, t are not k and k*cycle (cycle = {cycle:g} s from report.json)")
    q = model.q
    path = SetpointPath(cycle, data[:, 2:2 + 3 * q:3], data[:, 3:3 + 3 * q:3], data[:, 4:4 + 3 * q:3],
                        mode="quintic")
    n = int(report.get("n", 0))
    if n < 2:
        raise _bad(folder / "report.json", "no grid size n for the exported stream")
    pos, vel, acc = path.sample(np.arange(n) * dt)
    return pos, vel, acc, n


def update_output(folder: Path, new_files: dict[str, str | bytes], drop=lambda name: False,
                  derive=None) -> Path:
    """Rebuild ``folder`` atomically: every entry already there (except those ``drop(name)``
    selects, and names in ``new_files``) copied as it is, plus ``new_files``, plus what
    ``derive(files)`` returns for the merged set (e.g. ``report.html``, built from it)."""
    folder = Path(folder)
    files: dict = {}
    for entry in sorted(folder.iterdir()):
        name = entry.name
        if name in new_files or drop(name):
            continue
        if entry.is_symlink():
            target = entry.readlink()
            files[name] = (lambda t: (lambda p: p.symlink_to(t)))(target)
        elif entry.is_dir():
            files[name] = (lambda src: (lambda p: shutil.copytree(src, p, symlinks=True)))(entry)
        elif entry.is_file():
            files[name] = entry.read_bytes()
    files.update(new_files)
    if derive is not None:
        files.update(derive({k: v for k, v in files.items() if not callable(v)}))
    return atomic_output_dir(folder.parent, folder.name, files)
