"""Differentiation matrices: exactness, order of accuracy (boundary rows too), structure."""

import numpy as np
import pytest
import scipy.sparse as sp

from gltrack.core.diffmat import differentiation_matrix, fornberg_weights, stencil_table


@pytest.mark.parametrize("support", [3, 5, 7, 9, 11])
@pytest.mark.parametrize("order", [1, 2, 3, 4])
def test_exact_on_polynomials_every_row(support, order):
    if order >= support:
        pytest.skip("order must be below the support")
    n, dt = 40, 0.05
    t = np.arange(n) * dt - 0.7  # off-origin grid: exercises the scaling
    D = differentiation_matrix(n, dt, support, order)
    for deg in range(support):
        f = t**deg
        exact = np.zeros(n) if deg < order else (
            np.prod(np.arange(deg, deg - order, -1)) * t ** (deg - order))
        scale = max(1.0, np.abs(exact).max())
        assert np.abs(D @ f - exact).max() <= 1e-8 * scale * dt**-order * 1e-2 + 1e-9 * scale


def _observed_order(support, order, rows):
    """log2 error ratios on grids of 41, 81, 161 points (the finest pair can hit roundoff)."""
    errs = []
    for n in (41, 81, 161):
        t = np.linspace(0.0, 1.0, n)
        dt = t[1] - t[0]
        D = differentiation_matrix(n, dt, support, order)
        f = np.sin(8 * t + 0.4)
        exact = 8.0**order * np.sin(8 * t + 0.4 + order * np.pi / 2)
        err = np.abs(D @ f - exact)
        errs.append(err[rows(n)].max())
    return np.log2(errs[0] / errs[1]), np.log2(errs[1] / errs[2])


@pytest.mark.parametrize("support", [3, 5, 7, 9])
def test_order_of_accuracy_interior_and_boundary(support):
    half = support // 2
    for order in range(1, min(support, 5)):
        # interior rows: centred stencils are of order support - order, +1 where that is odd
        expected = support - order + ((support - order) % 2)
        o1, o2 = _observed_order(support, order, lambda n: slice(half + 5, n - half - 5))
        assert o1 == pytest.approx(expected, abs=0.35), (order, o1, o2)
        # boundary rows: one-sided stencils of order support - order
        o1, o2 = _observed_order(support, order, lambda n: slice(0, half))
        assert max(o1, o2) >= support - order - 0.4, (order, o1, o2)


def test_matrix_matches_stencil_application():
    n, dt, ls = 30, 0.1, 7
    D = differentiation_matrix(n, dt, ls, 2)
    assert sp.issparse(D) and D.nnz == n * ls
    f = np.random.default_rng(0).normal(size=n)
    table = stencil_table(ls, 2) / dt**2
    direct = np.empty(n)
    for k in range(n):
        s = min(max(k - ls // 2, 0), n - ls)
        direct[k] = table[k - s] @ f[s:s + ls]
    assert np.abs(D @ f - direct).max() <= 1e-12 * np.abs(direct).max()


def test_known_stencils():
    assert np.allclose(fornberg_weights([-1, 0, 1], 1), [-0.5, 0, 0.5])
    assert np.allclose(fornberg_weights([0, 1, 2], 1), [-1.5, 2, -0.5])
    assert np.allclose(fornberg_weights([-2, -1, 0, 1, 2], 2), [-1 / 12, 4 / 3, -5 / 2, 4 / 3, -1 / 12])
    assert np.allclose(fornberg_weights([-2, -1, 0, 1, 2], 4), [1, -4, 6, -4, 1])


def test_centred_odd_orders_annihilate_grid_ripple_even_orders_do_not():
    """The reason the input chain uses D_k and not powers of D."""
    n, dt = 41, 0.01
    ripple = (-1.0) ** np.arange(n)
    inner = slice(8, n - 8)
    for order in (1, 3):
        assert np.abs((differentiation_matrix(n, dt, 7, order) @ ripple)[inner]).max() < 1e-6 / dt**order
    D = differentiation_matrix(n, dt, 7, 1)
    assert np.abs((D @ (D @ ripple))[inner]).max() < 1e-6 / dt**2
    D2 = differentiation_matrix(n, dt, 7, 2)
    assert np.abs((D2 @ ripple)[inner]).min() > 1.0 / dt**2


@pytest.mark.parametrize("bad", [2, 4, 1, 0, -3])
def test_rejects_even_or_small_support(bad):
    with pytest.raises(ValueError, match="odd integer"):
        differentiation_matrix(20, 0.1, bad, 1)


def test_rejects_order_and_size():
    with pytest.raises(ValueError, match="order"):
        differentiation_matrix(20, 0.1, 5, 5)
    with pytest.raises(ValueError, match="at least"):
        differentiation_matrix(4, 0.1, 5, 1)
    with pytest.raises(ValueError, match="dt"):
        differentiation_matrix(20, 0.0, 5, 1)


def test_apply_derivative_is_the_sparse_product_bit_for_bit():
    # unpack applies D_k without the matrix: same products, same order, same bits
    from gltrack.core.diffmat import apply_derivative

    rng = np.random.default_rng(5)
    for support in (3, 5, 7, 9, 15):
        for order in range(1, min(support, 7)):
            for shape in [(40,), (300, 3), (support, 2)]:
                y = rng.standard_normal(shape) * 10.0 ** rng.integers(-5, 5, shape)
                y[::7] = 0.0
                got = apply_derivative(y, 0.01, support, order)
                want = np.asarray(differentiation_matrix(shape[0], 0.01, support, order) @ y)
                assert got.tobytes() == want.tobytes(), (support, order, shape)
