"""Placing the path in a robot's base frame: rotation, offset, height, tool orientation."""

from __future__ import annotations

import math

import numpy as np
import pytest

from gltrack.core.frames import Frame, rotvec_to_quaternion


def test_frames():
    f = Frame((1.0, 2.0, 3.0), 30.0, 0.5, (0.1, -0.2, 0.3))
    pts = np.array([[1.0, 0.0], [0.0, 2.0]])
    th = math.radians(30)
    np.testing.assert_allclose(f.position(pts), [[1 + math.cos(th), 2 + math.sin(th), 3.5],
                                                 [1 - 2 * math.sin(th), 2 + 2 * math.cos(th), 3.5]])
    np.testing.assert_allclose(f.vector(pts)[:, 2], 0.0)
    np.testing.assert_allclose(f.position(np.array([[1.0, 0.0, 2.0]])), [[1 + math.cos(th), 2 + math.sin(th), 5.0]])
    q = np.array(rotvec_to_quaternion((0.1, -0.2, 0.3)))
    assert np.linalg.norm(q) == pytest.approx(1.0)
    ang = np.linalg.norm([0.1, -0.2, 0.3])
    assert q[3] == pytest.approx(math.cos(ang / 2))
    np.testing.assert_allclose(q[:3] / math.sin(ang / 2), np.array([0.1, -0.2, 0.3]) / ang)
    assert rotvec_to_quaternion((0, 0, 0)) == (0.0, 0.0, 0.0, 1.0)
