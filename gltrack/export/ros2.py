"""ROS 2 trajectories as YAML messages.

``joint_trajectory.yaml`` is a ``trajectory_msgs/msg/JointTrajectory`` (one joint per axis),
``multi_dof_trajectory.yaml`` a ``trajectory_msgs/msg/MultiDOFJointTrajectory`` (one
Cartesian joint: the tool pose in the base frame, see :mod:`gltrack.frames`).  The fields
are exactly the message definitions' (``header{stamp{sec,nanosec},frame_id}``,
``joint_names``, ``points``), so the file loads with ``ros2 topic pub TOPIC TYPE "$(cat
FILE)"`` or ``rosidl_runtime_py.set_message_fields(msg, yaml.safe_load(...))``.

Units are ROS's (REP 103): metres, seconds, radians, whatever ``export.units`` says.
``time_from_start`` is ``{sec, nanosec}`` computed in integer nanoseconds from the integer
sample index (``k · cycle_ns``), so there is no float drift over long paths.  ``header.stamp``
is zero (a controller starts the trajectory on receipt).  Floats are written so that YAML 1.1
readers (PyYAML, which ROS 2 tools use) read them as floats: always with a ``.`` in the
mantissa (``1.0e-05``, not ``1e-05``).
"""

from __future__ import annotations

import json

import numpy as np

from ..io.text import fmt

__all__ = ["joint_trajectory_yaml", "multi_dof_trajectory_yaml", "yaml_float", "durations"]


def yaml_float(v: float) -> str:
    s = fmt(v)
    if "e" in s:
        mant, exp = s.split("e")
        if "." not in mant:
            mant += ".0"
        if exp[0] not in "+-":
            exp = "+" + exp
        s = f"{mant}e{exp}"
    return s


def _list(vals) -> str:
    return "[" + ", ".join(yaml_float(v) for v in vals) + "]"


def _q(s: str) -> str:
    return json.dumps(s)  # a double-quoted YAML scalar


def durations(k: np.ndarray, cycle_ns: int) -> list[tuple[int, int]]:
    """``(sec, nanosec)`` of ``k · cycle_ns`` nanoseconds, in integers."""
    out = []
    for kk in np.asarray(k, dtype=np.int64).tolist():
        ns = kk * cycle_ns
        out.append((ns // 1_000_000_000, ns % 1_000_000_000))
    return out


def _header(frame_id: str, comment: str) -> list[str]:
    return [f"# {comment}", "header:", "  stamp:", "    sec: 0", "    nanosec: 0", f"  frame_id: {_q(frame_id)}"]


def joint_trajectory_yaml(stream, joint_names: list[str], cycle_ns: int, comment: str,
                          frame_id: str = "") -> str:
    lines = _header(frame_id, comment)
    lines.append("joint_names: [" + ", ".join(_q(n) for n in joint_names) + "]")
    lines.append("points:")
    P, V, A = (np.asarray(a, dtype=float).tolist() for a in (stream.position, stream.velocity,
                                                             stream.acceleration))
    for i, (sec, nsec) in enumerate(durations(stream.k, cycle_ns)):
        lines.append(f"- positions: {_list(P[i])}")
        lines.append(f"  velocities: {_list(V[i])}")
        lines.append(f"  accelerations: {_list(A[i])}")
        lines.append("  effort: []")
        lines.append(f"  time_from_start: {{sec: {sec}, nanosec: {nsec}}}")
    return "\n".join(lines) + "\n"


def _vec(v) -> str:
    return f"{{x: {yaml_float(v[0])}, y: {yaml_float(v[1])}, z: {yaml_float(v[2])}}}"


def multi_dof_trajectory_yaml(stream, frame, axes: tuple[int, ...], joint_name: str, frame_id: str,
                              cycle_ns: int, comment: str) -> str:
    pos = frame.position(stream.position[:, list(axes)])
    vel = frame.vector(stream.velocity[:, list(axes)])
    acc = frame.vector(stream.acceleration[:, list(axes)])
    qx, qy, qz, qw = frame.quaternion()
    rot = f"{{x: {yaml_float(qx)}, y: {yaml_float(qy)}, z: {yaml_float(qz)}, w: {yaml_float(qw)}}}"
    zero = _vec((0.0, 0.0, 0.0))
    lines = _header(frame_id, comment)
    lines.append(f"joint_names: [{_q(joint_name)}]")
    lines.append("points:")
    P, V, A = pos.tolist(), vel.tolist(), acc.tolist()
    for i, (sec, nsec) in enumerate(durations(stream.k, cycle_ns)):
        lines.append("- transforms:")
        lines.append(f"  - translation: {_vec(P[i])}")
        lines.append(f"    rotation: {rot}")
        lines.append("  velocities:")
        lines.append(f"  - linear: {_vec(V[i])}")
        lines.append(f"    angular: {zero}")
        lines.append("  accelerations:")
        lines.append(f"  - linear: {_vec(A[i])}")
        lines.append(f"    angular: {zero}")
        lines.append(f"  time_from_start: {{sec: {sec}, nanosec: {nsec}}}")
    return "\n".join(lines) + "\n"
