"""The closed chain's force balance (itd_pin.numerics.force_system) on its own: the matrix is
``[S_a^T  J_c^T  S_r^T]``, column block by block; its solve is exact where the system is
square and regular, least squares where it is tall, and refuses a singular system or a
motion the forces cannot produce, naming the residual (the balance's physics on real
chains: tests/dynamics/)."""

from __future__ import annotations

import numpy as np
import pytest

from itd_pin.dynamics import closed_loop
from itd_pin.exceptions import SingularityError
from itd_pin.numerics.force_system import force_system, solve_force_system

NV = 8
ACTUATED = np.array([5, 2])
ROOT = np.array([0, 1, 3])


def _jacobian(rng, n_c: int = 3) -> np.ndarray:
    return rng.normal(size=(n_c, NV))


def test_the_matrix_applies_each_force_where_it_acts():
    """``system @ (F, λ, w)`` is ``S_a^T F + J_c^T λ + S_r^T w``: the actuator forces on
    their own coordinates (in the order given), the closure forces through the Jacobian's
    transpose, the root wrench on the root's coordinates."""
    rng = np.random.default_rng(3)
    jac = _jacobian(rng)
    system = force_system(NV, jac, ACTUATED, ROOT)
    assert system.shape == (NV, 2 + 3 + 3)
    f, lam, w = rng.normal(size=2), rng.normal(size=3), rng.normal(size=3)
    expected = jac.T @ lam
    expected[ACTUATED] += f
    expected[ROOT] += w
    np.testing.assert_allclose(system @ np.r_[f, lam, w], expected, rtol=0, atol=1e-14)


def test_a_square_regular_system_is_solved_exactly_and_a_tall_one_by_least_squares():
    rng = np.random.default_rng(4)
    square = force_system(NV, _jacobian(rng, n_c=3), np.array([5, 2]), np.array([0, 1, 3]))
    assert square.shape == (8, 8)
    x_true = rng.normal(size=8)
    x, residual = solve_force_system(square, square @ x_true)
    np.testing.assert_allclose(x, x_true, rtol=1e-10)
    assert residual <= 1e-12
    tall = force_system(NV, _jacobian(rng, n_c=2), ACTUATED, ROOT)  # 8 rows, 7 unknowns
    rhs = tall @ rng.normal(size=7)
    x, residual = solve_force_system(tall, rhs)  # consistent: exact through lstsq
    np.testing.assert_allclose(tall @ x, rhs, atol=1e-12)


def test_a_singular_system_or_an_unreachable_motion_is_refused():
    """A closure row that constrains nothing makes a square system singular, and two
    closures along one direction make it singular (exactly, or to rounding: the residual
    then says so); a tall system whose right-hand side lies outside its range leaves a residual
    above ``tol`` (named, with the threshold)."""
    rng = np.random.default_rng(5)
    for broken in ("zero", "twice"):
        jac = _jacobian(rng)
        jac[1] = 0.0 if broken == "zero" else jac[0]
        square = force_system(NV, jac, ACTUATED, ROOT)
        match = "singular$" if broken == "zero" else "singular$|cannot be produced"
        with pytest.raises(SingularityError, match=match):
            solve_force_system(square, rng.normal(size=NV))
    tall = force_system(NV, _jacobian(rng, n_c=2), ACTUATED, ROOT)
    off = np.linalg.svd(tall)[0][:, -1]  # orthogonal to the range
    reachable = tall @ rng.normal(size=7)
    tol, scale = 1e-8, max(1.0, np.abs(reachable).max())
    for factor in (2.0, 0.5):  # the residual just above, then below tol (relative)
        rhs = reachable + factor * tol * scale * off / np.abs(off).max()
        if factor > 1.0:
            with pytest.raises(SingularityError, match="cannot be produced") as info:
                solve_force_system(tall, rhs, tol=tol)
            assert info.value.value == pytest.approx(factor * tol * scale, rel=1e-3)
            assert info.value.threshold == tol
        else:
            _, residual = solve_force_system(tall, rhs, tol=tol)
            assert residual == pytest.approx(factor * tol * scale, rel=1e-3)


def test_the_reference_keeps_its_names():
    """``itd_pin.dynamics.closed_loop`` (identification's path) holds the same functions."""
    assert closed_loop.force_system is force_system
    assert closed_loop.solve_force_system is solve_force_system
