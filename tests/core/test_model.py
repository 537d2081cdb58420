"""The model layer: the augmented system of the paper's eq. (12) and its well-posedness."""

import numpy as np
import pytest

from gltrack.core.model import augmented_system, crane2d
from gltrack.errors import IllPosedError


def test_augmented_system_structure_matches_paper_eq12():
    m = crane2d(1.316, 0.419)
    M, N, lay = augmented_system(m.A, m.B, m.C, (0.5e-3, 0.5e-3))
    assert M.shape == (16, 16) and N.shape == (16, 2)
    assert np.allclose(M[0:4, 0:4], m.A) and np.allclose(M[0:4, 8:10], m.B)
    E13 = np.diag([1.0, 0, 1.0, 0])
    assert np.allclose(M[4:8, 0:4], -E13) and np.allclose(M[4:8, 4:8], -m.A.T)
    assert np.allclose(M[8:10, 10:12], np.eye(2)) and np.allclose(M[12:14, 14:16], np.eye(2))
    assert np.allclose(M[14:16, 4:8], -m.B.T / 0.5e-3**2)
    assert np.allclose(M[14:16, 12:14], np.eye(2) * (0.5e-3 / 0.5e-3) ** 2)
    assert np.allclose(N[4:8], np.array([[1, 0], [0, 0], [0, 1], [0, 0]]))


def test_zero_top_weight_is_ill_posed():
    m = crane2d(1.0, 1.0)
    with pytest.raises(IllPosedError, match="highest derivative weight"):
        augmented_system(m.A, m.B, m.C, (1e-3, 0.0))
