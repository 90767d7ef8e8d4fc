"""The controllers beyond the paper, each against something independent of it."""

from __future__ import annotations

import math
import subprocess
import sys

import numpy as np
import pytest
import quadprog
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

import twostage as ts
from twostage.control.compensation import InversePI, PIModel, identify_pi, play_outputs
from twostage.control.estimators import KalmanDisturbance
from twostage.control.mpsmc import MPSMC
from twostage.control.pid import PID
from twostage.control.predictive import PredictiveMPC
from twostage.experiments.tuning import step_response, training_response, tune_lambda
from twostage.linear import ForceModel
from twostage.sim.references import Sine, Step, Tabulated


@pytest.mark.parametrize("ref", [Step(initial=1250.0, final=3500.0, t_step=0.05),
                                 Sine(mean=3000.0, amplitude=1000.0, freq=10.0)])
def test_unconstrained_predictive_mpc_is_the_papers_mpc(ref) -> None:  # type: ignore[no-untyped-def]
    # Two implementations of eq. (21)-(23): the generated scalar step (first row of the
    # gain only) and the matrix form over all N moves. On the hysteretic rig: same voltages.
    rig = ts.RigParams()
    a = ts.simulate(rig, ts.MPC.from_rig(rig), ref, duration=0.5)
    b = ts.simulate(rig, PredictiveMPC.from_rig(rig, constrained=False, slew=False), ref,
                    duration=0.5)
    assert np.max(np.abs(a.voltage - b.voltage)) < 1e-9  # rounding of two summation orders


def _quadprog_first_move(ctl: PredictiveMPC, du_free: np.ndarray, u_prev: float) -> float:
    # Goldfarb-Idnani dual active set: min 1/2 x'Gx - a'x  s.t.  C'x >= b.
    N = ctl.horizon
    G = ctl.law.hessian
    a = G @ du_free
    T = np.tril(np.ones((N, N)))
    s = ctl.slew_rate * ctl.dt
    C = np.vstack([-np.eye(N), np.eye(N), -T, T]).T
    b = np.concatenate([np.full(N, -s), np.full(N, -s), np.full(N, -(1000.0 - u_prev)),
                        np.full(N, -200.0 - u_prev)])
    return float(quadprog.solve_qp(G, a, C, b, 0)[0][0])


def test_constrained_move_equals_a_reference_qp_solver() -> None:
    # 300 random states, references and previous voltages, most with active constraints:
    # DAQP's first move against quadprog's (an independent dual active-set code), 1e-6 V.
    rig = ts.RigParams()
    ctl = PredictiveMPC.from_rig(rig, lam=3e-5)
    rng = np.random.default_rng(1)
    active = 0
    for _ in range(300):
        x = (rng.uniform(-2e-5, 1.2e-4), rng.uniform(-0.05, 0.05))
        r = list(rng.uniform(0.0, 6000.0) + np.cumsum(rng.normal(0, 300, ctl.horizon)))
        u_prev = float(rng.uniform(-200.0, 1000.0))
        free = ctl.free_moves(x, r, u_prev=u_prev)
        ours = float(ctl.solve_reference(free, u_prev)[0])
        ref = _quadprog_first_move(ctl, free, u_prev)
        assert ours == pytest.approx(ref, abs=1e-6)
        active += abs(free[0] - ours) > 1e-6
    assert active > 100  # the constraints were active in most cases


@settings(max_examples=25, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(st.lists(st.floats(min_value=0.0, max_value=9000.0), min_size=3, max_size=8),  # >= 0 N
       st.sampled_from(["delayed", "kalman"]), st.sampled_from([0, 1]),
       st.sampled_from(["full", "extrapolate"]))
def test_constrained_mpc_never_violates_its_bounds(levels, estimator, d_order, preview) -> None:  # type: ignore[no-untyped-def]
    # Random piecewise-linear references, many beyond what the stack can reach: the
    # commanded voltage stays within [-200, 1000] V and moves at most 40 V per sample.
    rig = ts.RigParams()
    times = np.linspace(0.0, 0.3, len(levels))
    ref = Tabulated(times=times, values=np.array(levels))
    ctl = PredictiveMPC.from_rig(rig, lam=3e-5, estimator=estimator, d_order=d_order,
                                 preview=preview)
    res = ts.simulate(rig, ctl, ref, duration=0.3)
    u = np.concatenate([[0.0], res.voltage])
    tol = 1e-9  # DAQP's primal tolerance is 1e-6 relative; bounds hold to rounding here
    assert np.all(res.voltage >= -200.0 - tol) and np.all(res.voltage <= 1000.0 + tol)
    assert np.max(np.abs(np.diff(u))) <= 40.0 + 1e-6
    assert ctl.fallbacks == 0


def test_a_failed_solve_falls_back_to_a_feasible_move() -> None:
    rig = ts.RigParams()
    ctl = PredictiveMPC.from_rig(rig, lam=3e-5)
    ctl._qp.settings = {"iter_limit": 1}  # type: ignore[union-attr]
    res = ts.simulate(rig, ctl, Step(initial=1250.0, final=4000.0, t_step=0.02), duration=0.1)
    assert ctl.fallbacks > 0
    u = np.concatenate([[0.0], res.voltage])
    assert np.max(np.abs(np.diff(u))) <= 40.0 + 1e-9
    assert np.all((res.voltage >= -200.0) & (res.voltage <= 1000.0))


def test_kalman_gain_equals_the_iterated_riccati_recursion() -> None:
    rig = ts.RigParams()
    m = ForceModel.from_rig(rig)
    kf = KalmanDisturbance(m.A, m.B, sigma_x=5.0 / rig.force_per_displacement, q_w=2.0)
    A, C = kf.Aa, kf.Ca
    Q = np.diag([1e-9 ** 2, 1e-6 ** 2, 2.0 ** 2])
    R = (5.0 / rig.force_per_displacement) ** 2
    P = np.eye(3)
    for _ in range(20000):  # the filter's Riccati difference equation, to its fixed point
        S = C @ P @ C.T + R
        K = P @ C.T / S
        P = A @ (P - K @ C @ P) @ A.T + Q
    gain = (P @ C.T / (C @ P @ C.T + R)).ravel()
    assert kf.gain == pytest.approx(gain, rel=1e-6)


def test_kalman_estimate_is_offset_free_and_finds_the_input_disturbance(linear_rig) -> None:  # type: ignore[no-untyped-def]
    # A constant 57 V input disturbance on the exact linear plant: the filter's w converges
    # to 57 V and the force to the reference (the augmented model is exact here).
    from twostage.plant import LinearPlant

    ctl = PredictiveMPC.from_rig(linear_rig, lam=3e-5, estimator="kalman",
                                 kalman={"sigma_x": 1e-7, "q_w": 2.0}, constrained=False)
    plant = LinearPlant(linear_rig, input_disturbance=57.0)
    res = ts.simulate(linear_rig, ctl, Step(initial=1250.0, final=3000.0, t_step=0.01),
                      duration=0.4, plant=plant)
    assert ctl.estimator._xi[2] == pytest.approx(57.0, abs=1e-3)  # type: ignore[union-attr]
    assert res.force[-1] == pytest.approx(3000.0, abs=1e-3)


class _RampDisturbed:
    """x+ = A x + B (u + c k): an input disturbance growing linearly (a test plant)."""

    def __init__(self, rig: ts.RigParams, slope: float) -> None:
        m = ForceModel.from_rig(rig)
        self.A, self.B, self.slope = m.A, m.B, slope
        self.kf, self.pre = rig.force_per_displacement, rig.load.preload
        self.reset()

    def reset(self) -> None:
        self.x, self.k, self.voltage = np.zeros(2), 0, 0.0

    @property
    def state(self) -> tuple[float, float]:
        return float(self.x[0]), float(self.x[1])

    @property
    def force(self) -> float:
        return self.pre + self.kf * float(self.x[0])

    def advance(self, u: float) -> None:
        self.voltage = u
        self.x = self.A @ self.x + self.B * (u + self.slope * self.k)
        self.k += 1


def test_disturbance_extrapolation_predicts_a_ramp(linear_rig) -> None:  # type: ignore[no-untyped-def]
    # A linearly growing input disturbance (50 V/s), noise-free full-state measurement:
    # d_{k+j} = d_{k-1} + (j+1) (d_{k-1} - d_{k-2}) predicts it exactly, so the only
    # steady error left is the dU penalty's trade-off (a constant dU over the horizon is
    # penalised); holding d (the paper) lags one sample per step. Measured: 0.0026 N
    # against 0.35 N; the test asks for a 30-fold reduction.
    rig = linear_rig.replace_dotted({"sensor.noise_std": 0.0, "sensor.state_estimate": "full"})
    errors = []
    for d_order in (0, 1):
        ctl = PredictiveMPC.from_rig(rig, lam=3e-5, d_order=d_order, constrained=False)
        res = ts.simulate(rig, ctl, Step(initial=2500.0, final=2500.0, t_step=0.0),
                          duration=0.3, plant=_RampDisturbed(rig, slope=0.05))  # type: ignore[arg-type]
        errors.append(abs(res.force[-1] - 2500.0))
        assert abs(res.force[-1] - res.force[-2]) < 1e-6  # a steady state, not a drift
    assert errors[1] < errors[0] / 30.0
    assert errors[0] > 0.1


@pytest.mark.parametrize("preview", ["hold", "extrapolate"])
def test_no_preview_controllers_do_not_see_the_future(preview: str) -> None:
    # Two references equal up to 0.1 s and different after: a controller without preview
    # commands the same voltages up to 0.1 s (it knows r_k, not r_{k+1}); the paper's
    # preview does not.
    rig = ts.RigParams()
    a = Tabulated(times=np.array([0.0, 0.1, 0.2]), values=np.array([2000.0, 2000.0, 4000.0]))
    b = Tabulated(times=np.array([0.0, 0.1, 0.2]), values=np.array([2000.0, 2000.0, 1500.0]))
    ua = ts.simulate(rig, PredictiveMPC.from_rig(rig, lam=3e-5, preview=preview), a,
                     duration=0.2).voltage
    ub = ts.simulate(rig, PredictiveMPC.from_rig(rig, lam=3e-5, preview=preview), b,
                     duration=0.2).voltage
    k = int(round(0.1 / rig.controller.dt))
    assert np.array_equal(ua[:k + 1], ub[:k + 1])
    full_a = ts.simulate(rig, PredictiveMPC.from_rig(rig, lam=3e-5), a, duration=0.2).voltage
    full_b = ts.simulate(rig, PredictiveMPC.from_rig(rig, lam=3e-5), b, duration=0.2).voltage
    assert not np.array_equal(full_a[:k + 1], full_b[:k + 1])


def test_inverse_pi_is_the_exact_inverse_of_its_operator() -> None:
    rng = np.random.default_rng(3)
    weights = np.abs(rng.normal(size=8)) + 0.05
    model = PIModel(thresholds=np.linspace(0.0, 200.0, 8), weights=weights, rms_residual=0.0,
                    preload=0.0)
    inv = InversePI(model)
    v = np.cumsum(rng.normal(0.0, 40.0, 500))
    u = np.array([inv(x) for x in v])
    assert model.response(u) == pytest.approx(v, abs=1e-9)  # Kuhnen's analytic inverse


def test_identification_recovers_known_weights_from_exact_data() -> None:
    rng = np.random.default_rng(4)
    thresholds = np.linspace(0.0, 300.0, 12)
    weights = np.abs(rng.normal(size=12)) * (rng.uniform(size=12) > 0.3)
    weights[0] = 0.7
    t = np.linspace(0.0, 12.0, 6000)
    v = 400.0 + 600.0 * (1 - t / 15.0) * np.sin(2 * np.pi * 0.5 * t)
    force = 1250.0 + 3.144 * (play_outputs(v, thresholds) @ weights)
    fit = identify_pi(v, force, preload=1250.0, force_per_volt=3.144, n_plays=12, r_max=300.0)
    assert fit.weights == pytest.approx(weights, abs=1e-6)
    assert fit.rms_residual < 1e-9


def test_inverse_pi_compensation_linearises_the_open_loop() -> None:
    # The published anchor (Rakotondrabe, ACC 2012): inverse PI compensation cut a stack's
    # hysteresis from 23 % to under 2.5 %. Here: the Fig. 9 open-loop experiment, the PI
    # model identified from the rig's own open-loop data (its Bouc-Wen is never read).
    from twostage.control.compensation import Compensated

    rig = ts.RigParams()
    ref = Sine(mean=3000.0, amplitude=1000.0, freq=1.0)
    plain = ts.simulate(rig, ts.OpenLoop.from_rig(rig), ref, duration=2.0).metrics()
    comp = ts.simulate(rig, Compensated.from_rig(rig, ts.OpenLoop.from_rig(rig)), ref,
                       duration=2.0).metrics()
    assert plain["hysteresis_width_pct"] > 10.0
    assert comp["hysteresis_width_pct"] < 2.5


def test_mpsmc_surface_gain_and_no_chattering() -> None:
    rig = ts.RigParams().replace_dotted({"sensor.noise_std": 0.0})
    ctl = MPSMC.from_rig(rig, settling_time=0.005)
    assert ctl.c == pytest.approx(4.0 / 0.005)  # the surface's eigenvalue from t_s
    res = ts.simulate(rig, ctl, Step(initial=1250.0, final=3500.0, t_step=0.05), duration=0.4)
    tail = res.voltage[res.t > 0.15]
    # No period-2 (chattering) oscillation: the voltage converges monotonically to rest.
    assert np.max(np.abs(np.diff(tail))) < 0.05
    assert abs(res.force[-1] - 3500.0) < 2.0


def test_pid_feedforward_and_anti_windup() -> None:
    rig = ts.RigParams().replace_dotted({"sensor.noise_std": 0.0})
    pid = PID.from_rig(rig, gains=(0.7, 0.032, 0.0))
    # At zero error the output is the static inverse (r - preload) / force_per_volt.
    u = pid.step((0.0, 0.0), [1250.0 + 3.144 * 100.0])
    assert u == pytest.approx(100.0 * 3.144 / rig.force_per_volt + 0.7 * 3.144 * 100.0,
                              rel=1e-9)
    # 0.2 s asking for 9 kN (saturated at 1000 V), then 2 kN. Without anti-windup the
    # integrator has grown by kp dt/ti * 4.6 kN per sample and holds the voltage at the rail
    # for 0.43 s (measured); with back-calculation the PID leaves the rail at once and is
    # within 10 % after 0.08 s (the rest is its integral tail).
    ref = Tabulated(times=np.array([0.0, 0.2, 0.2001, 0.8]),
                    values=np.array([9000.0, 9000.0, 2000.0, 2000.0]))

    def recovery(anti_windup: bool) -> float:
        res = ts.simulate(rig, PID.from_rig(rig, anti_windup=anti_windup), ref, duration=0.8)
        outside = np.flatnonzero(np.abs(res.force - 2000.0) > 0.1 * 2000.0)
        return float(res.t[outside[-1]] - 0.2)

    assert recovery(True) < 0.1
    assert recovery(False) > 4 * recovery(True)


@pytest.mark.heavy
def test_tuner_answer_meets_the_specification() -> None:
    rig = ts.RigParams()
    result = tune_lambda(rig, settling_time=0.03, overshoot_pct=2.0, horizons=(10, 20))
    assert result.feasible
    # Simulated again here, on each training rig (the rig and its (wn, zeta) variations,
    # the training step), independently of the tuner's bookkeeping.
    from twostage.experiments.training import training_rigs, training_step

    worst = []
    for r in training_rigs(rig):
        m = ts.simulate(r, ts.MPC.from_rig(r, lam=result.lam, horizon=result.horizon),
                        training_step(r), duration=0.5).metrics()
        worst.append(m)
    assert all(m["settling_time_s"] is not None and m["settling_time_s"] <= 0.03
               and (m["overshoot_pct"] or 0.0) <= 2.0 for m in worst)
    # The largest such lambda: a clearly larger one misses the settling time on some rig.
    slower, _ = training_response(rig, "paper", result.lam * 2.0, result.horizon)
    assert slower is None or slower > 0.03
    # The held-out step (preload -> 3.5 kN) is what compare scores: it is simulated, not
    # assumed to meet the specification.
    held = step_response(rig, "paper", result.lam, result.horizon)
    assert held[0] is not None


def test_tuner_says_when_no_lambda_meets_the_specification() -> None:
    rig = ts.RigParams()
    result = tune_lambda(rig, settling_time=0.003, overshoot_pct=1.0, horizons=(10,), grid=9,
                         refine=0)
    assert not result.feasible
    assert "no lambda" in result.summary()


@pytest.mark.heavy
def test_cli_tune(tmp_path, capsys) -> None:  # type: ignore[no-untyped-def]
    import json

    from twostage.cli import main

    out = tmp_path / "tune.json"
    assert main(["tune", "--settling-ms", "40", "--overshoot-pct", "2", "--horizons", "10",
                 "--json", str(out)]) == 0
    assert "meets settling <= 40 ms" in capsys.readouterr().out
    data = json.loads(out.read_text())
    assert data["feasible"] and data["settling_time_s"] <= 0.04 and data["kind"] == "paper"
    # --controller is the one way to choose; --kind its earlier name
    assert main(["tune", "--settling-ms", "40", "--overshoot-pct", "2", "--horizons", "10",
                 "--controller", "constrained-mpc", "--json", str(out)]) == 0
    assert json.loads(out.read_text())["kind"] == "constrained"
    assert main(["tune", "--settling-ms", "40", "--overshoot-pct", "2", "--controller", "mpc",
                 "--kind", "constrained"]) == 2
    assert "disagree" in capsys.readouterr().err
    for args, text in ((["--settling-ms", "-1", "--overshoot-pct", "2"],
                        "--settling-ms = -1.0 is out of range: accepted (0, inf) ms"),
                       (["--settling-ms", "30", "--overshoot-pct", "2", "--horizons", "10", "0"],
                        "--horizons = 0 is out of range: accepted integers in [1, 500]")):
        assert main(["tune", *args]) == 2
        err = capsys.readouterr().err
        assert text in err and err.count("\n") == 1, err


def test_cli_tune_smoke() -> None:
    """The one real subprocess run of ``tune``: an impossible specification exits 1."""
    proc = subprocess.run([sys.executable, "-m", "twostage.cli", "tune", "--settling-ms", "1",
                           "--overshoot-pct", "0", "--horizons", "5"], capture_output=True,
                          text=True, timeout=300)
    assert proc.returncode == 1, proc.stderr
    assert "no lambda" in proc.stdout


def test_predictive_mpc_rejects_bad_options() -> None:
    rig = ts.RigParams()
    with pytest.raises(ts.ParameterError, match="preview = 'psychic'"):
        PredictiveMPC.from_rig(rig, preview="psychic")
    with pytest.raises(ts.ParameterError, match="d_order = 2"):
        PredictiveMPC.from_rig(rig, d_order=2)
    ctl = PredictiveMPC.from_rig(rig)
    with pytest.raises(ts.control.NonFiniteInput):
        ctl.step((math.nan, 0.0), [2000.0] * 10)
    with pytest.raises(ts.ParameterError,
                       match=r"r_preview = \[2000.0, 2000.0, 2000.0\]: expected .* horizon = 10"):
        ctl.step((0.0, 0.0), [2000.0] * 3)


def test_pid_and_the_delay_predictor_take_over_bumplessly_at_a_voltage() -> None:
    # By hand: at the hand-over the reference is the measured force (the preload), so the
    # error, the feedforward and the derivative are 0 and the PID's output is its
    # integrator, set to u_prev. The delay predictor holds u_prev in flight, so with the
    # plant at rest it hands the inner MPC the state itself.
    from twostage.control.catalog import make_controller

    rig = ts.RigParams().replace_dotted({"timing.io_delay": 1.0})
    pid = make_controller("pid", rig)
    pid.reset(u_prev=123.0)
    assert pid.step((0.0, 0.0), [rig.load.preload]) == pytest.approx(123.0, abs=1e-12)
    comp = make_controller("mpc-delay-compensated", rig)
    plain = ts.MPC.from_rig(rig)
    comp.reset(u_prev=80.0)
    plain.reset(u_prev=80.0)
    # Rest state x = 0 with 80 V held: the prediction is A 0 + B 80 + d (d = 0 first step).
    x_pred = comp.B * 80.0
    ref = [rig.load.preload] * comp.horizon  # N + delay samples; the inner MPC sees N
    assert comp.step((0.0, 0.0), ref) == pytest.approx(
        plain.step((float(x_pred[0]), float(x_pred[1])), ref[1:]), abs=1e-9)
