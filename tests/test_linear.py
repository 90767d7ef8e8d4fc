"""Discretisation and prediction matrices against closed forms and rollouts."""

from __future__ import annotations

import math

import numpy as np
import pytest

import twostage as ts
from twostage.linear import augment, continuous_matrices, discretize, expm, prediction_matrices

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
    """The block-matrix exponential equals scipy.signal's ZOH (an independent code path):
    twostage's own expm (numpy, balanced Pade) and scipy's are different algorithms, each
    within about 1.6e-15 of the exact exponential here (test_expm_against_exact_series),
    so they agree to 1e-14 of each matrix's largest entry."""
    import scipy.signal as scipy_signal  # not imported by twostage itself
    Ac, Bc = continuous_matrices(wn, zeta, beta)
    A, B = discretize(Ac, Bc, dt)
    A2, B2, _, _, _ = scipy_signal.cont2discrete(
        (Ac, Bc.reshape(2, 1), np.eye(2), np.zeros((2, 1))), dt, method="zoh")
    assert np.max(np.abs(A - A2)) <= 1e-14 * np.max(np.abs(A2))
    assert np.max(np.abs(B - B2.ravel())) <= 1e-14 * np.max(np.abs(B2))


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


def _exact_expm(M: np.ndarray, terms: int) -> np.ndarray:
    """exp(M) by its Taylor series in exact rational arithmetic, rounded once at the end
    (M's norm <= 2 here, so ``terms`` = 60 leaves a remainder below 1e-40)."""
    from fractions import Fraction

    n = M.shape[0]
    F = [[Fraction(float(x)) for x in row] for row in M]
    E = [[Fraction(int(i == j)) for j in range(n)] for i in range(n)]
    T = [row[:] for row in E]
    for k in range(1, terms):
        T = [[sum(T[i][m] * F[m][j] for m in range(n)) / k for j in range(n)] for i in range(n)]
        E = [[E[i][j] + T[i][j] for j in range(n)] for i in range(n)]
    return np.array([[float(x) for x in row] for row in E])


@pytest.mark.parametrize("h, size", [(1e-3, 3), (1e-4, 4)])
def test_expm_against_exact_series(rig: ts.RigParams, h: float, size: int) -> None:
    """twostage.linear.expm of the simulator's own badly scaled block matrices (eq. 8's
    ``wn^2`` ~ 1e6 beside 1: the ZOH block at T, the FOH block at T / 10) equals the exact
    exponential to 2e-15 of each entry: balancing makes the scaled problem well
    conditioned (without it the error was 1e-10)."""
    Ac, Bc = continuous_matrices(rig.piezo.wn, rig.piezo.zeta, rig.piezo.beta)
    M = np.zeros((size, size))
    M[:2, :2], M[:2, 2] = Ac, Bc
    if size == 4:
        M[2, 3] = 1.0
    exact = _exact_expm(M * h, 60)
    got = expm(M * h)
    nonzero = exact != 0.0
    assert np.all(got[~nonzero] == 0.0)
    assert np.max(np.abs(got[nonzero] - exact[nonzero]) / np.abs(exact[nonzero])) <= 2e-15


def test_expm_closed_forms() -> None:
    """exp of a rotation generator is the rotation; of a stack, each matrix's own, whatever
    its companions; of a nilpotent Jordan block, I + N + N^2/2; a non-finite entry is
    refused."""
    w = 2 * np.pi * 1500.0
    for t in (1e-5, 1e-3, 0.1):  # 1-norms 0.09 to 940: every Pade degree and squarings
        R = expm(np.array([[0.0, w], [-w, 0.0]]) * t)
        c, s = np.cos(w * t), np.sin(w * t)
        np.testing.assert_allclose(R, [[c, s], [-s, c]], rtol=0, atol=1e-12 * max(1, w * t))
    N = np.diag([1.0, 1.0], k=1)
    np.testing.assert_array_equal(expm(N), np.eye(3) + N + N @ N / 2)
    rng = np.random.default_rng(3)
    S = rng.standard_normal((5, 3, 3)) * np.array([0.01, 0.5, 1.0, 4.0, 40.0])[:, None, None]
    stacked = expm(S)
    for k in range(5):  # bit for bit: each matrix gets its own degree and squarings, so its
        # exponential does not depend on the stack (a sweep chunked two ways, the same rows)
        np.testing.assert_array_equal(stacked[k], expm(S[k]))
    np.testing.assert_array_equal(expm(S[[0, 2]]), stacked[[0, 2]])
    with pytest.raises(ValueError, match="non-finite"):
        expm(np.array([[np.nan, 0.0], [0.0, 1.0]]))


def test_expm_starts_no_blas_threads() -> None:
    """A design does not wake a BLAS thread pool: the CPU time of a short pure-Python busy
    loop right after ForceModel.from_rig equals its wall time (scipy.linalg.expm, used
    before, left OpenBLAS's workers spinning for about half a second, CPU/wall ~1.5-1.9
    on this 2-core machine). Bound 1.25: a busy second thread would give 2."""
    import time

    from twostage.plant import HystereticPlant

    time.sleep(1.0)  # any pool an earlier test woke goes back to sleep
    rig = ts.RigParams()
    ts.MPC.from_rig(rig)
    HystereticPlant(rig)
    w0, c0 = time.perf_counter(), time.process_time()
    x = 0
    while time.perf_counter() - w0 < 0.2:
        x += 1
    ratio = (time.process_time() - c0) / (time.perf_counter() - w0)
    assert ratio <= 1.25, f"CPU/wall {ratio:.2f} after a design: a BLAS thread is spinning"
