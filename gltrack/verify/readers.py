"""Readers of every exported format, for the deployment gate (:mod:`gltrack.verify.gate`).

Each reader turns one file back into a :class:`ReadStream`: sample times in s, and per axis
the positions (and the velocities and accelerations where the format has them) in SI units
and *path coordinates* (the Cartesian formats are taken back through the inverse of the
export's frame, computed here, not with :mod:`gltrack.core.frames`).  A reader checks only
the syntax and layout of its file; what the numbers must satisfy (grid, limits, rest,
agreement) is checked by the gate.  A file that cannot be read is a :class:`ReadError`
naming the line.

Nothing here imports the solver: the readers share only the export *settings*
(:class:`gltrack.export.plan.ExportPlan`) and the header grammar of ``setpoints.csv``
(:func:`gltrack.io.text.parse_setpoints_header`) with the writers.
"""

from __future__ import annotations

import json
import math
import re
from dataclasses import dataclass, field

import numpy as np
import yaml

from ..io.text import LENGTH_UNITS, TIME_UNITS, parse_setpoints_header

__all__ = ["ReadStream", "ReadError", "read_setpoints_csv", "read_setpoints_json", "read_cam_csv",
           "read_joint_trajectory", "read_multi_dof_trajectory", "read_program", "FrameInverse",
           "STREAM_FILES"]

#: the sample streams a controller plays, in the order the gate reports them
STREAM_FILES = ("setpoints.csv", "setpoints.json", "cam.csv", "joint_trajectory.yaml",
                "multi_dof_trajectory.yaml", "program.script")

_Q = ("position", "velocity", "acceleration")


class ReadError(ValueError):
    """A file that cannot be read as its format (exit 2): ``line`` is 1-based or None."""

    def __init__(self, message: str, line: int | None = None):
        super().__init__(message)
        self.message = message
        self.line = line


@dataclass
class ReadStream:
    """One file's samples: SI units, path coordinates, ``(N, len(axes))`` per quantity."""

    file: str
    axes: list[str]
    t: np.ndarray
    quantities: dict[str, np.ndarray]  # "position" always; "velocity", "acceleration" if written
    #: absolute resolution of the written text in SI per quantity (0: exact float text)
    resolution: dict[str, float] = field(default_factory=dict)
    t_resolution: float = 0.0
    #: the file line of each sample (for messages), or None
    lines: np.ndarray | None = None
    #: the spec hash the file says it was generated from, if it says
    spec_sha256: str | None = None
    #: what the reader found wrong without being stopped by it: (exit code, message)
    problems: list[tuple[int, str]] = field(default_factory=list)

    @property
    def n(self) -> int:
        return len(self.t)

    def where(self, k: int) -> str:
        line = f", line {int(self.lines[k])}" if self.lines is not None and 0 <= k < len(self.lines) else ""
        return f"sample k={k} (t={self.t[k]:.6g} s{line})"


def _num(v: str, line: int) -> float:
    try:
        x = float(v)
    except ValueError:
        raise ReadError(f"not a number: {v[:40]!r}", line) from None
    if not math.isfinite(x):
        raise ReadError(f"non-finite value {v!r}", line)
    return x


# ---- the frame, inverted ------------------------------------------------------------


class FrameInverse:
    """Base frame -> path coordinates for a frame ``{offset, rotation_deg, height}`` (as
    :meth:`gltrack.core.frames.Frame.as_dict` writes it): ``p_path = Rz(-θ)(p_base - offset)``."""

    def __init__(self, frame: dict, naxes: int):
        self.offset = np.asarray(frame["offset"], dtype=float)
        th = math.radians(float(frame["rotation_deg"]))
        c, s = math.cos(th), math.sin(th)
        self.R = np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])
        self.height = float(frame.get("height") or 0.0)
        self.naxes = naxes
        self.orientation = np.asarray(frame.get("orientation", (0.0, 0.0, 0.0)), dtype=float)

    def position(self, base: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Path coordinates ``(N, naxes)`` and, for two axes, the base z minus the height."""
        p = (np.asarray(base, dtype=float) - self.offset) @ self.R  # R^T applied to each row
        if self.naxes == 2:
            return p[:, :2], p[:, 2] - self.height
        return p, np.zeros(len(p))

    def vector(self, base: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        v = np.asarray(base, dtype=float) @ self.R
        if self.naxes == 2:
            return v[:, :2], v[:, 2]
        return v, np.zeros(len(v))

    def quaternion(self) -> np.ndarray:
        r = self.orientation
        ang = float(np.linalg.norm(r))
        if ang < 1e-15:
            return np.array([0.0, 0.0, 0.0, 1.0])
        return np.concatenate([r / ang * math.sin(ang / 2), [math.cos(ang / 2)]])


def _off_plane(z: np.ndarray, tol: float, what: str, problems: list) -> None:
    """A two-axis path lies in the plane z = height: record the worst departure."""
    if len(z):
        k = int(np.argmax(np.abs(z)))
        if abs(z[k]) > tol:
            problems.append((1, f"sample k={k}: {what} leaves the path plane (z = height) by {z[k]:.3g}"))


# ---- table formats -------------------------------------------------------------------


def read_setpoints_csv(text: str, file: str = "setpoints.csv") -> ReadStream:
    """``k,t,<u>,<u>_vel,<u>_acc,...`` (with unit suffixes in other units)."""
    lines = text.split("\n")
    if lines and lines[-1] == "":
        lines.pop()
    if not lines or not lines[0].strip():
        raise ReadError("empty file", 1)
    header = [h.strip() for h in lines[0].split(",")]
    try:
        axes, scale = parse_setpoints_header(header)
    except ValueError as exc:
        raise ReadError(str(exc), 1) from None
    rows = []
    for ln_no, ln in enumerate(lines[1:], start=2):
        parts = ln.split(",")
        if len(parts) != len(header):
            raise ReadError(f"{len(parts)} fields, expected {len(header)}", ln_no)
        rows.append([_num(p, ln_no) for p in parts])
    if not rows:
        raise ReadError("no samples", 2)
    data = np.array(rows)
    k = data[:, 0]
    bad = np.flatnonzero(k != np.arange(len(k)))
    if len(bad):
        i = int(bad[0])
        raise ReadError(f"column k reads {fmt_num(k[i])} where {i} follows {i - 1} (a row is missing, "
                        "repeated or out of order)", i + 2)
    si = data * scale[None, :]
    q = len(axes)
    quantities = {name: si[:, 2 + j::3][:, :q] for j, name in enumerate(_Q)}
    return ReadStream(file, list(axes), si[:, 1], quantities, {name: 0.0 for name in _Q}, 0.0,
                      np.arange(2, len(rows) + 2))


def fmt_num(v: float) -> str:
    return str(int(v)) if float(v).is_integer() else repr(float(v))


def _label_factor(label: str, kind: str) -> float:
    """SI factor of a unit label of ``setpoints.json`` (``m``, ``mm/s``, ``m/s^2``, ``SI/s``)."""
    parts = re.fullmatch(r"(m|mm|SI)(?:/(s|ms)(\^2)?)?", str(label))
    if parts is None:
        raise ReadError(f"units.{kind}: unknown unit {label!r}")
    L = 1.0 if parts.group(1) == "SI" else LENGTH_UNITS[parts.group(1)]
    T = TIME_UNITS[parts.group(2)] if parts.group(2) else 1.0
    power = {"position": 0, "velocity": 1, "acceleration": 2}[kind]
    got = (0 if parts.group(2) is None else 2 if parts.group(3) else 1)
    if got != power:
        raise ReadError(f"units.{kind}: {label!r} is not a unit of {kind}")
    return L / T**power


def read_setpoints_json(text: str, file: str = "setpoints.json") -> ReadStream:
    """``gltrack.setpoints/1`` (no export block, SI) or ``/2`` (arrays in ``units``)."""
    try:
        doc = json.loads(text)
    except ValueError as exc:
        raise ReadError(f"not valid JSON ({exc})") from None
    if not isinstance(doc, dict) or doc.get("schema") not in ("gltrack.setpoints/1", "gltrack.setpoints/2"):
        raise ReadError("not a gltrack setpoints file (schema gltrack.setpoints/1 or /2)")
    try:
        axes = [str(a) for a in doc["axes"]]
        units = doc.get("units") or {}
        tf = TIME_UNITS[units.get("t", "s")] if units.get("t", "s") in TIME_UNITS else None
        if tf is None:
            raise ReadError(f"units.t: unknown unit {units.get('t')!r}")
        t = np.asarray(doc["t"], dtype=float) * tf
        quantities = {}
        for name in _Q:
            f = _label_factor(units.get(name, "m"), name)
            cols = []
            for ax in axes:
                arr = np.asarray(doc["setpoints"][ax][name], dtype=float)
                if arr.shape != t.shape:
                    raise ReadError(f"setpoints.{ax}.{name} has {arr.size} samples, t has {t.size}")
                cols.append(arr * f)
            quantities[name] = np.column_stack(cols) if cols else np.zeros((len(t), 0))
    except (KeyError, TypeError) as exc:
        raise ReadError(f"missing or malformed key {exc}") from None
    except ValueError as exc:
        if isinstance(exc, ReadError):
            raise
        raise ReadError(f"a value is not a number ({exc})") from None
    if t.ndim != 1 or not np.all(np.isfinite(t)) or not all(np.all(np.isfinite(a)) for a in quantities.values()):
        raise ReadError("a value is not a finite number")
    problems = [] if doc.get("n") == len(t) else [(2, f"n is {doc.get('n')!r} but t has {len(t)} samples")]
    return ReadStream(file, axes, t, quantities, {name: 0.0 for name in _Q}, 0.0, None,
                      doc.get("spec_sha256"), problems)


def read_cam_csv(text: str, axes: list[str], units, delimiter: str, header: bool,
                 decimals: int | None, file: str = "cam.csv") -> ReadStream:
    """``time_<t>, <axis>_pos_<L>, <axis>_vel_<L>_per_<t>, <axis>_acc_<L>_per_<t>2, ...``
    (``units``: an :class:`gltrack.export.units.Units`), fixed ``decimals``."""
    sep = "\t" if delimiter == "tab" else delimiter
    lines = text.split("\n")
    if lines and lines[-1] == "":
        lines.pop()
    s = units.suffixes()
    names = [f"time{s['t']}"]
    for ax in axes:
        names += [f"{ax}_pos{s['position']}", f"{ax}_vel{s['velocity']}", f"{ax}_acc{s['acceleration']}"]
    first = 1
    if header:
        if not lines:
            raise ReadError("empty file", 1)
        got = [h.strip() for h in lines[0].split(sep)]
        if got != names:
            raise ReadError(f"header is {sep.join(got)[:100]}, expected {sep.join(names)[:100]}", 1)
        first = 2
    number = re.compile(r"-?\d+\.\d{%d}" % decimals) if decimals else None
    rows = []
    for ln_no, ln in enumerate(lines[first - 1:], start=first):
        parts = ln.split(sep)
        if len(parts) != len(names):
            raise ReadError(f"{len(parts)} fields, expected {len(names)}", ln_no)
        if number is not None:
            for p in parts:
                if not number.fullmatch(p):
                    raise ReadError(f"{p[:40]!r} is not a fixed-point number with {decimals} decimals", ln_no)
        rows.append([_num(p, ln_no) for p in parts])
    if not rows:
        raise ReadError("no samples", first)
    data = np.array(rows)
    L = 1.0 / units.L  # file unit -> m
    T = 1.0 / units.T  # file unit -> s
    half = 0.5 * 10.0 ** -decimals if decimals is not None else 0.0
    q = len(axes)
    factor = {"position": L, "velocity": L / T, "acceleration": L / T**2}
    quantities = {name: data[:, 1 + j::3][:, :q] * factor[name] for j, name in enumerate(_Q)}
    res = {name: half * factor[name] for name in _Q}
    return ReadStream(file, list(axes), data[:, 0] * T, quantities, res, half * T,
                      np.arange(first, first + len(rows)))


# ---- ROS 2 ---------------------------------------------------------------------------

_SHA = re.compile(r"sha256 ([0-9a-f]{64})")


_F = r"(-?[0-9][0-9.e+-]*)"
_JOINT_POINT = [re.compile(r"- positions: \[(.*)\]"), re.compile(r"  velocities: \[(.*)\]"),
                re.compile(r"  accelerations: \[(.*)\]"), re.compile(r"  effort: \[\]"),
                re.compile(r"  time_from_start: \{sec: (\d+), nanosec: (\d+)\}")]
_V3 = rf"\{{x: {_F}, y: {_F}, z: {_F}\}}"
_MULTI_POINT = [re.compile(r"- transforms:"), re.compile(rf"  - translation: {_V3}"),
                re.compile(rf"    rotation: \{{x: {_F}, y: {_F}, z: {_F}, w: {_F}\}}"), re.compile(r"  velocities:"),
                re.compile(rf"  - linear: {_V3}"), re.compile(rf"    angular: {_V3}"), re.compile(r"  accelerations:"),
                re.compile(rf"  - linear: {_V3}"), re.compile(rf"    angular: {_V3}"),
                re.compile(r"  time_from_start: \{sec: (\d+), nanosec: (\d+)\}")]


def _fast(text: str, pattern: list) -> tuple[dict, list[list[tuple[str, ...]]]] | None:
    """The points of a message laid out exactly as gltrack writes it (one regex per line,
    much faster than a YAML loader), and the YAML of the lines before ``points:``; None
    when the layout differs (then the YAML loader reads it)."""
    lines = text.split("\n")
    if lines and lines[-1] == "":
        lines.pop()
    try:
        head = lines.index("points:")
    except ValueError:
        return None
    body = lines[head + 1:]
    per = len(pattern)
    if len(body) % per:
        return None
    points = []
    for i in range(0, len(body), per):
        groups = []
        for rx, ln in zip(pattern, body[i:i + per]):
            m = rx.fullmatch(ln)
            if m is None:
                return None
            groups.append(m.groups())
        points.append(groups)
    try:
        doc = yaml.load("\n".join(lines[:head]), Loader=getattr(yaml, "CSafeLoader", yaml.SafeLoader))
    except yaml.YAMLError:
        return None
    if not isinstance(doc, dict):
        return None
    return doc, points


def _yaml_float_list(s: str) -> list:
    """A flow list of YAML floats as PyYAML reads it (a value it would not read as a float
    stays a string, which the callers refuse)."""
    out = []
    for v in s.split(", ") if s else []:
        try:
            out.append(float(v) if "." in v or v in ("0", "-0") or v.lstrip("-").isdigit() else v)
        except ValueError:
            out.append(v)
    return out


def _yaml(text: str) -> dict:
    loader = getattr(yaml, "CSafeLoader", yaml.SafeLoader)
    try:
        doc = yaml.load(text, Loader=loader)  # noqa: S506 (a safe loader)
    except yaml.YAMLError as exc:
        mark = getattr(exc, "problem_mark", None)
        raise ReadError(f"not valid YAML ({getattr(exc, 'problem', exc)})",
                        mark.line + 1 if mark is not None else None) from None
    if not isinstance(doc, dict) or "points" not in doc or not isinstance(doc["points"], list):
        raise ReadError("not a trajectory message (no points list)")
    return doc


def _point_lines(text: str) -> np.ndarray:
    return np.array([i + 1 for i, ln in enumerate(text.split("\n")) if ln.startswith("- ")])


def _stamp(pt: dict, i: int) -> float:
    try:
        ts = pt["time_from_start"]
        sec, nsec = ts["sec"], ts["nanosec"]
    except (KeyError, TypeError):
        raise ReadError(f"points[{i}]: no time_from_start {{sec, nanosec}}") from None
    if not (isinstance(sec, int) and isinstance(nsec, int)) or not 0 <= nsec < 1_000_000_000:
        raise ReadError(f"points[{i}]: time_from_start must be integers sec and 0 <= nanosec < 1e9")
    return sec + nsec * 1e-9


def _floats(v, n: int, what: str) -> list[float]:
    if not isinstance(v, list) or len(v) != n or not all(isinstance(x, (int, float)) and not isinstance(x, bool)
                                                           for x in v):
        raise ReadError(f"{what}: expected {n} numbers, got {str(v)[:60]}")
    out = [float(x) for x in v]
    if not all(math.isfinite(x) for x in out):
        raise ReadError(f"{what}: non-finite value")
    return out


def read_joint_trajectory(text: str, joint_names: list[str], axes: list[str],
                          file: str = "joint_trajectory.yaml") -> ReadStream:
    """A ``trajectory_msgs/msg/JointTrajectory`` (positions, velocities, accelerations in SI)."""
    fast = _fast(text, _JOINT_POINT)
    if fast is not None:
        doc, pts = fast
        doc["points"] = [{"positions": _yaml_float_list(g[0][0]), "velocities": _yaml_float_list(g[1][0]),
                          "accelerations": _yaml_float_list(g[2][0]),
                          "time_from_start": {"sec": int(g[4][0]), "nanosec": int(g[4][1])}} for g in pts]
    else:
        doc = _yaml(text)
    got = doc.get("joint_names")
    if got != list(joint_names):
        raise ReadError(f"joint_names are {got}, expected {list(joint_names)}")
    lines = _point_lines(text)
    q = len(joint_names)
    t, P, V, A = [], [], [], []
    for i, pt in enumerate(doc["points"]):
        if not isinstance(pt, dict):
            raise ReadError(f"points[{i}] is not a mapping")
        where = f"points[{i}]"
        P.append(_floats(pt.get("positions"), q, f"{where}.positions"))
        V.append(_floats(pt.get("velocities"), q, f"{where}.velocities"))
        A.append(_floats(pt.get("accelerations"), q, f"{where}.accelerations"))
        t.append(_stamp(pt, i))
    if not t:
        raise ReadError("no points")
    m = _SHA.search(text.split("\n", 1)[0])
    quantities = {"position": np.array(P), "velocity": np.array(V), "acceleration": np.array(A)}
    return ReadStream(file, list(axes), np.array(t), quantities, {name: 0.0 for name in _Q}, 0.0,
                      lines if len(lines) == len(t) else None, m.group(1) if m else None)


def _vec3(v, what: str) -> list[float]:
    if not isinstance(v, dict) or set(v) != {"x", "y", "z"}:
        raise ReadError(f"{what}: expected {{x, y, z}}")
    return _floats([v["x"], v["y"], v["z"]], 3, what)


def read_multi_dof_trajectory(text: str, joint: str, frame_id: str, frame: dict, axes: list[str],
                              file: str = "multi_dof_trajectory.yaml") -> ReadStream:
    """A ``trajectory_msgs/msg/MultiDOFJointTrajectory`` (one Cartesian joint, base frame),
    taken back to path coordinates."""
    fast = _fast(text, _MULTI_POINT)
    if fast is not None:
        doc, pts = fast

        def v3(g):
            return dict(zip("xyz", _yaml_float_list(", ".join(g))))
        def q4(g):
            return dict(zip("xyzw", _yaml_float_list(", ".join(g))))
        doc["points"] = [{"transforms": [{"translation": v3(g[1]), "rotation": q4(g[2])}],
                          "velocities": [{"linear": v3(g[4]), "angular": v3(g[5])}],
                          "accelerations": [{"linear": v3(g[7]), "angular": v3(g[8])}],
                          "time_from_start": {"sec": int(g[9][0]), "nanosec": int(g[9][1])}} for g in pts]
    else:
        doc = _yaml(text)
    if doc.get("joint_names") != [joint]:
        raise ReadError(f"joint_names are {doc.get('joint_names')}, expected [{joint!r}]")
    fid = (doc.get("header") or {}).get("frame_id") if isinstance(doc.get("header"), dict) else None
    inv = FrameInverse(frame, len(axes))
    quat = inv.quaternion()
    lines = _point_lines(text)
    t, P, V, A = [], [], [], []
    claims: list = [] if fid == frame_id else [(1, f"header.frame_id is {fid!r}, expected {frame_id!r}")]
    worst_rot = 0.0
    worst_ang = 0.0  # the tool orientation is fixed: no angular velocity or acceleration
    for i, pt in enumerate(doc["points"]):
        where = f"points[{i}]"
        try:
            tr = pt["transforms"][0]
            vel = pt["velocities"][0]
            acc = pt["accelerations"][0]
        except (KeyError, TypeError, IndexError):
            raise ReadError(f"{where}: expected transforms[0], velocities[0], accelerations[0]") from None
        P.append(_vec3(tr.get("translation") if isinstance(tr, dict) else None, f"{where}.translation"))
        rot = tr.get("rotation")
        if not isinstance(rot, dict) or set(rot) != {"x", "y", "z", "w"}:
            raise ReadError(f"{where}.rotation: expected {{x, y, z, w}}")
        qv = np.array(_floats([rot["x"], rot["y"], rot["z"], rot["w"]], 4, f"{where}.rotation"))
        worst_rot = max(worst_rot, float(min(np.abs(qv - quat).max(), np.abs(qv + quat).max())))
        V.append(_vec3(vel.get("linear") if isinstance(vel, dict) else None, f"{where}.velocities.linear"))
        for part, what in ((vel, "velocities"), (acc, "accelerations")):
            ang = _vec3(part.get("angular") if isinstance(part, dict) else None, f"{where}.{what}.angular")
            worst_ang = max(worst_ang, max(abs(a) for a in ang))
        A.append(_vec3(acc.get("linear") if isinstance(acc, dict) else None, f"{where}.accelerations.linear"))
        t.append(_stamp(pt, i))
    if not t:
        raise ReadError("no points")
    if worst_ang > 0.0:
        claims.append((1, f"an angular velocity or acceleration of {worst_ang:.3g} (the tool orientation is fixed)"))
    if worst_rot > 1e-12:
        claims.append((1, f"the tool orientation differs from the frame's by {worst_rot:.3g} (quaternion)"))
    pos, z = inv.position(np.array(P))
    vel, vz = inv.vector(np.array(V))
    acc, az = inv.vector(np.array(A))
    scale = 1e-12 * max(1.0, float(np.abs(P).max()))
    _off_plane(z, scale, "the position", claims)
    _off_plane(vz, 1e-12 * max(1.0, float(np.abs(V).max())), "the velocity", claims)
    _off_plane(az, 1e-12 * max(1.0, float(np.abs(A).max())), "the acceleration", claims)
    m = _SHA.search(text.split("\n", 1)[0])
    res = {"position": 1e-15 * max(1.0, float(np.abs(P).max())), "velocity": 0.0, "acceleration": 0.0}
    return ReadStream(file, list(axes), np.array(t), {"position": pos, "velocity": vel, "acceleration": acc},
                      res, 0.0, lines if len(lines) == len(t) else None, m.group(1) if m else None, claims)


# ---- URScript ------------------------------------------------------------------------

_NUM = r"-?\d+(?:\.\d+)?"
_POSE = rf"p\[({_NUM}(?:, {_NUM}){{5}})\]"


def read_program(text: str, frame: dict, axes: list[str], decimals: int, cycle: float,
                 lookahead: float, gain: float, file: str = "program.script") -> ReadStream:
    """A program written by :func:`gltrack.export.urscript.urscript_program`: the start pose
    (sample 0, played with movej) and one ``get_inverse_kin``/``servoj`` pair per cycle."""
    raw = text.split("\n")
    if raw and raw[-1] == "":
        raw.pop()
    if not raw or not re.fullmatch(r"def \w+\(\):", raw[0]):
        raise ReadError("not a 'def name(): ... end' program", 1)
    if raw[-1] != "end":
        raise ReadError("the program does not end with 'end' (truncated?)", len(raw))
    sha = None
    body = []
    for i, ln in enumerate(raw[1:-1], start=2):
        if ln.strip().startswith("#"):
            m = _SHA.search(ln)
            sha = sha or (m.group(1) if m else None)
            continue
        body.append((i, ln))
    if len(body) < 4:
        raise ReadError("too short: expected textmsg, the start pose, movej, servo pairs and stopj")
    (_, msg), (l1, start), (l2, mj), *pairs, (ls, stop) = body
    mt = re.fullmatch(r'  textmsg\("gltrack: .*: (\d+) samples"\)', msg)
    if not mt:
        raise ReadError("expected textmsg(\"gltrack: <spec>: <N> samples\") first", body[0][0])
    ms = re.fullmatch(rf"  q = get_inverse_kin\({_POSE}\)", start)
    if not ms:
        raise ReadError("expected the start pose q = get_inverse_kin(p[...])", l1)
    if not re.fullmatch(rf"  movej\(q, a={_NUM}, v={_NUM}\)", mj):
        raise ReadError("expected movej(q, a=..., v=...) to the start pose", l2)
    if not re.fullmatch(rf"  stopj\({_NUM}\)", stop):
        raise ReadError("expected stopj(...) last (truncated?)", ls)
    if len(pairs) % 2:
        raise ReadError("servo lines must come in pairs (get_inverse_kin, servoj)", pairs[-1][0])
    poses = [[float(v) for v in ms.group(1).split(", ")]]
    lines = [l1]
    servo = re.compile(rf"  servoj\(q, 0, 0, ({_NUM}), ({_NUM}), ({_NUM})\)")
    pose = re.compile(rf"  q = get_inverse_kin\({_POSE}, qnear=q\)")
    count = len(pairs) // 2 + 1
    claims: list = [] if int(mt.group(1)) == count else \
        [(2, f"textmsg says {mt.group(1)} samples, the program has {count} (truncated or edited)")]
    want = (cycle, lookahead, gain)
    bad_servo = None
    for (la, a), (lb, b) in zip(pairs[::2], pairs[1::2]):
        mp = pose.fullmatch(a)
        if not mp:
            raise ReadError(f"expected q = get_inverse_kin(p[...], qnear=q), got {a.strip()[:60]!r}", la)
        msv = servo.fullmatch(b)
        if not msv:
            raise ReadError(f"expected servoj(q, 0, 0, t, lookahead_time, gain), got {b.strip()[:60]!r}", lb)
        vals = tuple(float(v) for v in msv.groups())
        if bad_servo is None and any(abs(x - w) > 1e-9 * max(1.0, abs(w)) for x, w in zip(vals, want)):
            bad_servo = (lb, vals)
        for v in mp.group(1).split(", "):
            if len(v.split(".")[-1]) != decimals or "." not in v:
                raise ReadError(f"pose value {v!r} does not have {decimals} decimals", la)
        poses.append([float(v) for v in mp.group(1).split(", ")])
        lines.append(la)
    if bad_servo is not None:
        claims.append((1, f"line {bad_servo[0]}: servoj(t, lookahead_time, gain) = {bad_servo[1]}, "
                          f"expected {want} (export.cycle, export.urscript)"))
    P = np.array(poses)
    inv = FrameInverse(frame, len(axes))
    rot = P[:, 3:]
    worst = float(np.abs(rot - inv.orientation[None, :]).max())
    half = 0.5 * 10.0 ** -decimals
    if worst > half * 1.0001:
        k = int(np.argmax(np.abs(rot - inv.orientation[None, :]).max(axis=1)))
        claims.append((1, f"sample k={k}: the tool orientation differs from the frame's by {worst:.3g} rad"))
    pos, z = inv.position(P[:, :3])
    # the rounding of each base coordinate (half a unit of the last decimal) bounds the error
    # of the path coordinates by sqrt(2) of it (a rotation about z)
    res = half * math.sqrt(2.0) * 1.0001
    _off_plane(z, half * 1.0001, "the position", claims)
    k = np.arange(len(P))
    return ReadStream(file, list(axes), np.round(k * cycle, 12), {"position": pos}, {"position": res}, 0.0,
                      np.array(lines), sha, claims)
