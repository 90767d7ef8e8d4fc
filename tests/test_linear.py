"""Discretisation and prediction matrices against closed forms and rollouts."""

from __future__ import annotations

import math

import numpy as np
import pytest

import twostage as ts
from twostage.linear import augment, continuous_matrices, discretize, prediction_matrices

# Rounding tolerance for O(1)-conditioned matrix arithmetic on values of order one.
RTOL_ROUNDING = 1e-12


def test_zoh_of_diagonal_system_is_exponential() -> None:
    a, b, dt = 3.0, 50.0, 1e-2
    A, B = discretize(np.diag([-a, -b]), np.array([1.0, 2.0]), dt)
    np.testing.assert_allclose(A, np.diag([math.exp(-a * dt), math.exp(-b * dt)]),
                               rtol=RTOL_ROUNDING)
    expected_B = [(1 - math.exp(-a * dt)) / a, 2.0 * (1 - math.exp(-b * dt)) / b]
    np.testing.assert_allclose(B, expected_B, rtol=RTOL_ROUNDING)


def test_zoh_of_table_1_model_matches_closed_form(rig: ts.RigParams) -> None:
    wn, zeta, beta, T = rig.piezo.wn, rig.piezo.zeta, rig.piezo.beta, rig.controller.dt
    A, B = discretize(*continuous_matrices(wn, zeta, beta), T)
    # exp(Ac T) of an underdamped second-order system, by hand.
    wd = wn * math.sqrt(1 - zeta**2)
    e, c, s = math.exp(-zeta * wn * T), math.cos(wd * T), math.sin(wd * T)
    A_hand = e * np.array([[c + zeta * wn / wd * s, s / wd],
                           [-wn**2 / wd * s, c - zeta * wn / wd * s]])
    np.testing.assert_allclose(A, A_hand, rtol=1e-10, atol=1e-13)
    # B = Ac^-1 (A - I) Bc since Ac is invertible.
    Ac, Bc = continuous_matrices(wn, zeta, beta)
    np.testing.assert_allclose(B, np.linalg.solve(Ac, (A_hand - np.eye(2)) @ Bc), rtol=1e-9)


@pytest.mark.parametrize("wn, zeta, beta, dt", [(1113.0, 0.75, 0.132, 1e-3),
                                                (500.0, 0.1, 1.0, 1e-4),
                                                (3000.0, 1.3, 0.5, 2.5e-3)])
def test_zoh_equals_scipy_signal_cont2discrete(wn: float, zeta: float, beta: float,
                                               dt: float) -> None:
    """The block-matrix exponential equals scipy.signal's ZOH (an independent code path) to
    1e-15: both are one expm of the same matrix, so they agree to the last bit or so."""
    import scipy.signal as scipy_signal  # not imported by twostage itself
    Ac, Bc = continuous_matrices(wn, zeta, beta)
    A, B = discretize(Ac, Bc, dt)
    A2, B2, _, _, _ = scipy_signal.cont2discrete(
        (Ac, Bc.reshape(2, 1), np.eye(2), np.zeros((2, 1))), dt, method="zoh")
    assert np.max(np.abs(A - A2)) <= 1e-15 and np.max(np.abs(B - B2.ravel())) <= 1e-15


def test_discrete_static_gain_equals_continuous(rig: ts.RigParams) -> None:
    model = ts.ForceModel.from_rig(rig)
    dc = model.C @ np.linalg.solve(np.eye(2) - model.A, model.B)  # kN/V
    assert dc == pytest.approx(rig.force_per_volt / 1e3, rel=1e-10)


def _rollout(Ahat, Bhat, Chat, Dhat, z, du, d):  # type: ignore[no-untyped-def]
    """Y_{k+1..k+N} by iterating eq. (13) step by step."""
    n = Dhat.shape[1]
    ys = []
    for i in range(len(du)):
        z = Ahat @ z + Bhat * du[i] + Dhat @ d[i * n:(i + 1) * n]
        ys.append(Chat @ z)
    return np.array(ys)


@pytest.mark.parametrize("horizon", [1, 3, 10, 25])
def test_prediction_matrices_equal_rollout(rig: ts.RigParams, horizon: int) -> None:
    model = ts.ForceModel.from_rig(rig)
    Ahat, Bhat, Chat, Dhat = augment(model.A, model.B, model.C)
    P, H, L = prediction_matrices(Ahat, Bhat, Chat, Dhat, horizon)
    rng = np.random.default_rng(1)
    for _ in range(5):
        z = np.array([rng.normal(0, 5e-5), rng.normal(0, 5e-2), rng.normal(300, 200)])
        du = rng.normal(0, 50, horizon)
        d = rng.normal(0, 1e-6, 2 * horizon)
        y_roll = _rollout(Ahat, Bhat, Chat, Dhat, z, du, d)
        np.testing.assert_allclose(P @ z + H @ du + L @ d, y_roll, rtol=1e-10,
                                   atol=1e-12 * np.abs(y_roll).max())


def test_h_and_l_are_lower_block_toeplitz(rig: ts.RigParams) -> None:
    model = ts.ForceModel.from_rig(rig)
    _, H, L = prediction_matrices(*augment(model.A, model.B, model.C), 10)
    assert np.all(np.triu(H, 1) == 0)
    assert np.all(H[1:, 1:] == H[:-1, :-1])
    n = 2
    blocks = [[L[i, j * n:(j + 1) * n] for j in range(10)] for i in range(10)]
    for i in range(9):
        for j in range(9):
            assert np.array_equal(blocks[i + 1][j + 1], blocks[i][j])
        for j in range(i + 1, 10):
            assert np.all(blocks[i][j] == 0)


def test_augmented_model_layout(rig: ts.RigParams) -> None:
    model = ts.ForceModel.from_rig(rig)
    Ahat, Bhat, Chat, Dhat = augment(model.A, model.B, model.C)
    np.testing.assert_array_equal(Ahat[:2, :2], model.A)
    np.testing.assert_array_equal(Ahat[:2, 2], model.B)
    np.testing.assert_array_equal(Ahat[2], [0.0, 0.0, 1.0])
    np.testing.assert_array_equal(Bhat, [*model.B, 1.0])
    np.testing.assert_array_equal(Chat, [*model.C, 0.0])
    np.testing.assert_array_equal(Dhat, [[1, 0], [0, 1], [0, 0]])
    # H's first entry is C B ~ 1e-3 kN/V (RIG.md): the paper's lambda scale.
    assert 5e-4 < Chat @ Bhat < 2e-3
