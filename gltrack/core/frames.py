"""From path coordinates to the robot's base frame.

A spec's position axes (for a crane: the trolley inputs ``xT, yT``) are coordinates in the
*path frame*.  A Cartesian consumer (a UR program, a ROS MultiDOFJointTrajectory) wants the
tool position in the robot's *base frame*.  The transform is rigid and fixed:

    p_base = Rz(rotation_deg) · [a, b, height]  + offset      (two position axes a, b)
    p_base = Rz(rotation_deg) · [a, b, c]       + offset      (three position axes)

``Rz`` rotates about the vertical (base z) axis; velocities and accelerations rotate the
same way (no translation).  The tool orientation is fixed, given directly in the base frame
as a rotation vector ``[rx, ry, rz]`` (rad, UR's convention: axis × angle); its quaternion
(ROS's convention) is :func:`rotvec_to_quaternion`.  Lengths here are always metres.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

__all__ = ["Frame", "rotvec_to_quaternion"]


@dataclass(frozen=True)
class Frame:
    offset: tuple[float, float, float] = (0.0, 0.0, 0.0)
    rotation_deg: float = 0.0
    height: float = 0.0
    orientation: tuple[float, float, float] = (0.0, 0.0, 0.0)

    def rotation(self) -> np.ndarray:
        th = math.radians(self.rotation_deg)
        c, s = math.cos(th), math.sin(th)
        return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])

    def _lift(self, pts: np.ndarray, z: float) -> np.ndarray:
        pts = np.asarray(pts, dtype=float)
        if pts.ndim != 2 or pts.shape[1] not in (2, 3):
            raise ValueError(f"expected (N, 2) or (N, 3) path coordinates, got {pts.shape}")
        if pts.shape[1] == 2:
            pts = np.column_stack([pts, np.full(len(pts), z)])
        return pts

    def position(self, pts: np.ndarray) -> np.ndarray:
        """Base-frame positions ``(N, 3)`` (m) of path points ``(N, 2|3)``."""
        return self._lift(pts, self.height) @ self.rotation().T + np.asarray(self.offset, dtype=float)

    def vector(self, vecs: np.ndarray) -> np.ndarray:
        """Base-frame velocity/acceleration ``(N, 3)`` of path-frame vectors ``(N, 2|3)``."""
        return self._lift(vecs, 0.0) @ self.rotation().T

    def quaternion(self) -> tuple[float, float, float, float]:
        return rotvec_to_quaternion(self.orientation)

    def as_dict(self) -> dict:
        return {"offset": list(self.offset), "rotation_deg": self.rotation_deg, "height": self.height,
                "orientation": list(self.orientation)}


def rotvec_to_quaternion(r) -> tuple[float, float, float, float]:
    """Unit quaternion ``(x, y, z, w)`` of the rotation vector ``r`` (axis · angle, rad)."""
    r = np.asarray(r, dtype=float)
    angle = float(np.linalg.norm(r))
    if angle < 1e-15:
        return (0.0, 0.0, 0.0, 1.0)
    axis = r / angle
    s = math.sin(angle / 2)
    x, y, z = (float(v) for v in axis * s)
    return (x, y, z, math.cos(angle / 2))
