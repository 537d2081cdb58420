"""The standard files of a compiled spec (``setpoints.csv``, ``trajectory.csv``,
``setpoints.json``, ``report.json``, ``spec.yaml``, and the export block's formats), written
as one atomic set (:func:`gltrack.io.atomic.atomic_output_dir`)."""

from __future__ import annotations

import json
from pathlib import Path
from typing import TYPE_CHECKING, Callable, Iterator

import numpy as np

from ..export.pipeline import export_files
from ..gls.problem import TrackingProblem
from ..io.atomic import atomic_output_dir, write_durably
from ..io.text import csv_chunks, json_dumps, json_float_bytes
from .manifest import REPORT_FILE, manifest, stream_entry

if TYPE_CHECKING:
    from ..spec.build import CompiledSpec
    from .result import CompileResult

__all__ = ["output_files", "write_outputs", "default_units"]


def setpoints_csv(result: CompileResult) -> Iterator[bytes]:
    """The pieces of ``setpoints.csv`` (:func:`~gltrack.io.text.csv_chunks`)."""
    sol = result.solution
    n = len(sol.t)
    k = np.arange(n)
    header = ["k", "t"]
    cols = [k, _times(k, result.report["dt"])]
    for ax, arr in result.setpoints.items():
        header += [ax, f"{ax}_vel", f"{ax}_acc"]
        cols += [arr[:, 0], arr[:, 1], arr[:, 2]]
    return csv_chunks(header, cols)


def trajectory_csv(result: CompileResult, problem: TrackingProblem) -> Iterator[bytes]:
    """The pieces of ``trajectory.csv``."""
    sol = result.solution
    n = len(sol.t)
    k = np.arange(n)
    header = ["k", "t"] + [f"ref_{o}" for o in problem.model.outputs] + list(problem.model.states)
    cols = [k, _times(k, result.report["dt"])]
    cols += [problem.reference.xi[:, j] for j in range(problem.model.r)]
    cols += [sol.x[:, j] for j in range(problem.model.p)]
    return csv_chunks(header, cols)


def _times(k: np.ndarray, dt: float) -> np.ndarray:
    """``t_k = k dt`` rounded to 1e-12 s, so 0.07 reads 0.07 and not 0.07000000000000001."""
    return np.round(k * dt, 12)


def setpoints_json(result: CompileResult, problem: TrackingProblem, units: dict[str, str]) -> Iterator[bytes]:
    """The pieces of ``setpoints.json`` (its arrays' text made one at a time)."""
    rep = result.report
    n = len(result.solution.t)
    doc = {
        "schema": "gltrack.setpoints/1",
        "gltrack_version": rep["gltrack_version"],
        "spec": rep["spec"],
        "spec_sha256": rep["spec_sha256"],
        "dt": rep["dt"],
        "n": n,
        "axes": list(result.setpoints),
        "units": units,
        "limits": [c for c in rep["limits"] if c["quantity"] in ("velocity", "acceleration", "jerk")],
        "t": _times(np.arange(n), rep["dt"]),
        "setpoints": {ax: {"position": arr[:, 0], "velocity": arr[:, 1], "acceleration": arr[:, 2]}
                      for ax, arr in result.setpoints.items()},
    }
    yield from _dumps_with_arrays(doc)
    yield b"\n"


def _dumps_with_arrays(doc: dict) -> Iterator[bytes]:
    """``json.dumps(doc, allow_nan=False)`` in pieces, where the numpy arrays in ``doc`` are
    written as lists, the same bytes as ``.tolist()`` would give, by the fast exact writer."""
    arrays: list[np.ndarray] = []

    def mark(o):
        if isinstance(o, dict):
            return {k: mark(v) for k, v in o.items()}
        if isinstance(o, np.ndarray):
            arrays.append(o)
            return _MARK % (len(arrays) - 1)
        return o

    text = json.dumps(mark(doc), allow_nan=False)
    pieces = text.split(_MARK_OPEN)
    out = [pieces[0]]
    for j, piece in enumerate(pieces[1:]):
        i, sep, rest = piece.partition(_MARK_CLOSE)
        if i != str(j) or not sep:  # a string of the spec that looks like a mark: the plain way
            yield json.dumps(doc, allow_nan=False, default=lambda a: a.tolist()).encode("utf-8")
            return
        out += [j, rest]
    if len(out) != 2 * len(arrays) + 1:
        yield json.dumps(doc, allow_nan=False, default=lambda a: a.tolist()).encode("utf-8")
        return
    for k, item in enumerate(out):
        yield json_float_bytes(arrays[item]) if k % 2 else item.encode("utf-8")


#: placeholder of the j-th array in the JSON text
_MARK = "@gltrack-array-%d@"
_MARK_OPEN, _MARK_CLOSE = '"@gltrack-array-', '@"'


def default_units(problem: TrackingProblem) -> dict[str, str]:
    base = "m" if problem.model.kind == "crane2d" else "SI"
    return {"t": "s", "position": base, "velocity": f"{base}/s", "acceleration": f"{base}/s^2"} \
        if base == "m" else {"t": "s", "position": "SI", "velocity": "SI/s", "acceleration": "SI/s^2"}


def _file_makers(result: CompileResult, compiled: CompiledSpec):
    """``(makers, streams)``: file name -> function making its content, in writing order
    (``report.json`` excluded), and the sample streams' (samples, first, last) for the manifest."""
    problem = result.view or compiled.problem
    makers: dict[str, Callable[[], str | bytes | Iterator[bytes]]] = {
        "setpoints.csv": lambda: setpoints_csv(result),
        "trajectory.csv": lambda: trajectory_csv(result, problem),
        "setpoints.json": lambda: setpoints_json(result, problem, default_units(problem)),
        # the exact spec, so `gltrack check/verify OUT/<name>` need nothing else
        "spec.yaml": lambda: compiled.raw,
    }
    n = len(result.solution.t)
    grid = (n, 0.0, float(_times(np.array([n - 1]), result.report["dt"])[0]))
    streams = {"setpoints.csv": grid, "trajectory.csv": grid, "setpoints.json": grid}
    if result.export is not None:  # the spec's export block: cycle, units, formats
        exported = export_files(result.export, problem.model.inputs, result.report)
        makers.update({name: (lambda c=content: c) for name, content in exported.items()})
        st = result.export.stream
        for name in exported:
            streams[name] = (st.n, float(st.t[0]), float(st.t[-1]))
    return makers, streams


def output_files(result: CompileResult, compiled: CompiledSpec) -> dict[str, str | bytes]:
    """Every file of ``OUT/<name>/``; ``report.json`` is the compile's report plus the
    ``manifest`` of all the other files (:mod:`gltrack.compile.manifest`)."""
    makers, streams = _file_makers(result, compiled)
    files: dict[str, str | bytes] = {}
    for name, make in makers.items():
        content = make()
        # the tables (made in pieces) as text, like the other text files
        files[name] = content if isinstance(content, (str, bytes)) else b"".join(content).decode("ascii")
    report = dict(result.report)
    report["manifest"] = manifest(files, streams)
    files[REPORT_FILE] = json_dumps(report)
    return files


def write_outputs(result: CompileResult, compiled: CompiledSpec, out: Path) -> Path:
    """Write the standard files of one compiled spec into ``out/<name>/`` (as
    :func:`output_files` gives them, byte for byte): each file is made, hashed for the
    manifest and written before the next is made, so a long program holds one file's text
    at a time, not all of them."""
    makers, streams = _file_makers(result, compiled)
    entries: dict[str, dict] = {}

    def writer(name: str, make: Callable[[], str | bytes | Iterator[bytes]]) -> Callable[[Path], None]:
        def write(path: Path) -> None:
            data = make()  # text, bytes, or a table's pieces (written and hashed piece by piece)
            size, sha = write_durably(path, data.encode("utf-8") if isinstance(data, str) else data)
            entries[name] = stream_entry(size, sha, streams.get(name))
        return write

    def write_report(path: Path) -> None:
        report = dict(result.report)
        report["manifest"] = {name: entries[name] for name in sorted(entries)}
        write_durably(path, json_dumps(report).encode("utf-8"))

    files: dict = {name: writer(name, make) for name, make in makers.items()}
    files[REPORT_FILE] = write_report
    return atomic_output_dir(out, compiled.name, files)
