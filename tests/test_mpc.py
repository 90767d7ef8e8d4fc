"""The paper's MPC: the closed form against brute force, estimation, saturation."""

from __future__ import annotations

import math

import numpy as np
import pytest
import scipy.optimize
from hypothesis import given, settings
from hypothesis import strategies as st

import twostage as ts
from twostage.control import NonFiniteInput
from twostage.errors import ParameterError
from twostage.plant import LinearPlant
from twostage.sim.references import Sine, Step


def _cost_by_rollout(design, z, r_kN, d, du):  # type: ignore[no-untyped-def]
    """J of eq. (19), predicting Y by iterating X_{k+1} = A X + B U + d (eq. 9)."""
    A, B, C, off = design.model.A, design.model.B, design.model.C, design.model.y_offset
    x, u = z[:2].copy(), z[2]
    resid = []
    for i, step in enumerate(du):
        u = u + step
        x = A @ x + B * u + d
        resid.append(r_kN[i] - (C @ x + off))
    return np.concatenate([resid, math.sqrt(design.lam) * np.asarray(du)])


@pytest.mark.parametrize("lam", [2.5e-4, 5e-4, 1e-3, 1e-2])
def test_closed_form_equals_brute_force_minimisation(rig: ts.RigParams, lam: float) -> None:
    ctl = ts.MPC.from_rig(rig, lam=lam)
    design = ctl.law
    rng = np.random.default_rng(7)
    for _ in range(4):
        x = np.array([rng.normal(3e-5, 3e-5), rng.normal(0, 3e-2)])
        u_prev = rng.uniform(0, 800)
        d = np.array([rng.normal(0, 2e-6), rng.normal(0, 2e-3)])
        r_N = rng.uniform(1500, 4000, design.horizon)
        z = np.array([*x, u_prev])
        # Brute force: a trust-region least-squares search on the rolled-out cost.
        # The residual is affine in dU, so a forward difference with a 1 V step is an
        # exact Jacobian (up to rounding) without using P, H or L.
        def resid(du, z=z, r_N=r_N, d=d):  # type: ignore[no-untyped-def]
            return _cost_by_rollout(design, z, r_N / 1e3, d, du)

        def jac(du):  # type: ignore[no-untyped-def]
            base = resid(du)
            return np.column_stack([resid(du + e) - base for e in np.eye(len(du))])

        sol = scipy.optimize.least_squares(resid, np.zeros(design.horizon), jac=jac,
                                           xtol=1e-15, ftol=1e-15, gtol=1e-15, method="lm")
        full = design.optimal_moves(z, r_N / 1e3, np.tile(d, design.horizon))
        # Tolerance: 1e-6 V on moves of tens to hundreds of volts (solver precision).
        np.testing.assert_allclose(full, sol.x, atol=1e-6)
        # The controller's step, through the precomputed gain, gives the first move.
        # Choose X_{k-1} so that its estimate of eq. (23) is exactly d.
        A, B = design.model.A, design.model.B
        prev = np.linalg.solve(A, x - B * u_prev - d)
        ctl.reset(u_prev=u_prev, x_prev=(float(prev[0]), float(prev[1])))
        u = ctl.step(tuple(x), r_N.tolist())
        np.testing.assert_allclose(ctl.disturbance, d, rtol=1e-7, atol=1e-18)
        expected = min(max(u_prev + sol.x[0], rig.piezo.u_min), rig.piezo.u_max)
        assert u == pytest.approx(expected, abs=1e-6)


def test_linear_plant_tracks_step_offset_free_with_zero_disturbance(
        linear_rig: ts.RigParams) -> None:
    ctl = ts.MPC.from_rig(linear_rig, lam=5e-4)
    res = ts.simulate(linear_rig, ctl, Step(initial=1250.0, final=3500.0, t_step=0.05),
                      duration=0.4)
    # The model is the plant: the estimate of eq. (23) is rounding noise
    # (states ~1e-4 m, double precision ~1e-20 m; bound 1e-15 m, 1e-12 m/s).
    assert np.abs(res.disturbance[:, 0]).max() < 1e-15
    assert np.abs(res.disturbance[:, 1]).max() < 1e-12
    tail = res.t > 0.3
    # Offset-free to rounding: 1e-6 N on 3.5 kN.
    assert np.abs(res.force[tail] - 3500.0).max() < 1e-6
    assert res.metrics()["settling_time_s"] < 0.2


def test_estimate_recovers_constant_input_disturbance(linear_rig: ts.RigParams) -> None:
    u_d = 57.0  # V added to every input
    plant = LinearPlant(linear_rig, input_disturbance=u_d)
    ctl = ts.MPC.from_rig(linear_rig)
    res = ts.simulate(linear_rig, ctl, Step(initial=1250.0, final=3000.0, t_step=0.02),
                      duration=0.4, plant=plant)
    expected = plant.B * u_d  # d = B u_d exactly, from eq. (9)
    # From the second sample on (the first has no previous state).
    np.testing.assert_allclose(res.disturbance[1:], np.tile(expected, (len(res.t) - 1, 1)),
                               rtol=1e-9, atol=1e-9 * np.abs(expected).max())
    # And the loop is still offset-free: the voltage settles 57 V lower.
    assert abs(res.force[-1] - 3000.0) < 1e-6
    assert res.voltage[-1] == pytest.approx((3000.0 - 1250.0) / linear_rig.force_per_volt - u_d,
                                            abs=1e-6)


@settings(max_examples=15, deadline=None)
@given(levels=st.lists(st.floats(0.0, 8000.0), min_size=2, max_size=5),  # forces >= 0 N
       lam=st.sampled_from([2.5e-4, 5e-4, 1e-3]),
       model=st.sampled_from(["bouc-wen", "prandtl-ishlinskii", "none"]))
def test_saturation_is_never_exceeded(levels: list[float], lam: float, model: str) -> None:
    rig = ts.RigParams().replace_dotted({"hysteresis.model": model})
    times = np.linspace(0.0, 0.2, len(levels))
    ref = ts.sim.references.Tabulated(times=times, values=np.array(levels))
    res = ts.simulate(rig, ts.MPC.from_rig(rig, lam=lam), ref, duration=0.25)
    assert res.voltage.min() >= rig.piezo.u_min
    assert res.voltage.max() <= rig.piezo.u_max
    assert res.voltage_applied.min() >= rig.piezo.u_min
    assert res.voltage_applied.max() <= rig.piezo.u_max


def test_paper_requirement_step_settles_under_0_2_s_offset_free(rig: ts.RigParams) -> None:
    ctl = ts.MPC.from_rig(rig, lam=5e-4)
    res = ts.simulate(rig, ctl, Step(initial=1250.0, final=3500.0, t_step=0.05), duration=0.5)
    m = res.metrics()
    assert m["settling_time_s"] is not None and m["settling_time_s"] < 0.2
    # Offset-free: |mean error| over the last 10 % below 10 N = 2 load-cell sigmas
    # (the loop reacts to the noise; its mean is what an offset would move).
    assert abs(m["steady_state_error_kN"]) < 0.010


def test_lower_lambda_tracks_sine_better(rig: ts.RigParams) -> None:
    ref = Sine(mean=3000.0, amplitude=1000.0, freq=1.0)
    rms = [ts.simulate(rig, ts.MPC.from_rig(rig, lam=lam), ref, duration=2.0)
           .metrics()["rms_error_kN"] for lam in (2.5e-4, 5e-4, 1e-3)]
    assert rms[0] < rms[1] < rms[2]


def test_non_finite_measurement_raises_and_keeps_state(rig: ts.RigParams) -> None:
    ctl = ts.MPC.from_rig(rig)
    r = [2000.0] * ctl.horizon
    u1 = ctl.step((0.0, 0.0), r)
    with pytest.raises(NonFiniteInput):
        ctl.step((float("nan"), 0.0), r)
    assert ctl.u_prev == u1


def test_bad_design_arguments(rig: ts.RigParams) -> None:
    with pytest.raises(ParameterError, match="horizon = 0"):
        ts.MPC.from_rig(rig, horizon=0)
    with pytest.raises(ParameterError, match=r"lam = -1\.0 is out of range"):
        ts.MPC.from_rig(rig, lam=-1.0)
    with pytest.raises(ParameterError, match=r"r_preview = \[1.0, 2.0, 3.0\]: expected the "
                                             r"state .* horizon = 10 samples"):
        ts.MPC.from_rig(rig).step((0.0, 0.0), [1.0, 2.0, 3.0])
