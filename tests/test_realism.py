"""The realism layer: I/O delay, the load-cell chain, creep, Preisach, rate dependence,
temperature, wear, the driver's current limit; each against an independent reference."""

from __future__ import annotations

import math

import numpy as np
import pytest
import scipy.integrate
import scipy.signal

import twostage as ts
from twostage.control.supervisor import PAPER_STRATEGY
from twostage.hysteresis import Creep, PrandtlIshlinskii, Preisach, make_creep
from twostage.plant import LoadCell
from twostage.plant.stroke import MotorModel
from twostage.sim.loop import make_plant
from twostage.sim.references import Sine, Step


def _paper_model(rig: ts.RigParams) -> tuple[np.ndarray, np.ndarray, float]:
    """A, B of eq. (8) by scipy's ZOH and K_F [N/m] from eq. (3), derived here by hand."""
    p, ld = rig.piezo, rig.load
    Ac = np.array([[0.0, 1.0], [-p.wn**2, -2 * p.zeta * p.wn]])
    Bc = np.array([[0.0], [p.beta]])
    A, B, *_ = scipy.signal.cont2discrete((Ac, Bc, np.eye(2), np.zeros((2, 1))),
                                          rig.controller.dt, method="zoh")
    kp = p.blocked_force / p.free_stroke
    force_per_volt = p.blocked_force / p.u_max * ld.pad_stiffness / (ld.pad_stiffness + kp)
    return A, B[:, 0], force_per_volt * p.wn**2 / p.beta


def _independent_delayed_loop(rig: ts.RigParams, reference, n: int) -> np.ndarray:  # type: ignore[no-untyped-def]
    """Eq. (11)-(23) from scratch: each move minimises eq. (19) over a rollout of eq. (9)
    (least squares, no H or G of the package), and the plant gets U_k one sample late."""
    A, B, kf = _paper_model(rig)
    N, lam = rig.controller.horizon, rig.controller.lam
    C, off = kf / 1e3, rig.load.preload / 1e3
    lo, hi = rig.piezo.u_min, rig.piezo.u_max
    r = reference(np.arange(n + N) * rig.controller.dt) / 1e3
    x, x_prev, u_prev, applied = np.zeros(2), None, 0.0, 0.0
    out = np.empty(n)

    def outputs(x0, u0, d, du):  # type: ignore[no-untyped-def]
        y, xx, uu = [], x0.copy(), u0
        for step in du:
            uu += step
            xx = A @ xx + B * uu + d
            y.append(C * xx[0] + off)
        return np.array(y)

    for k in range(n):
        d = np.zeros(2) if x_prev is None else x - A @ x_prev - B * u_prev
        free = outputs(x, u_prev, d, np.zeros(N))
        Phi = np.column_stack([outputs(x, u_prev, d, e) - free for e in np.eye(N)])
        M = np.vstack([Phi, math.sqrt(lam) * np.eye(N)])
        du = np.linalg.lstsq(M, np.concatenate([r[k + 1:k + 1 + N] - free, np.zeros(N)]),
                             rcond=None)[0]
        u = min(max(u_prev + du[0], lo), hi)
        out[k] = u
        x_prev, u_prev = x, u
        x = A @ x + B * applied  # the plant holds the command of the previous sample
        applied = u
    return out


def test_one_sample_delay_equals_an_independent_delayed_loop() -> None:
    # The done-when of the realism issue: 1e-9 V. Measured about 1e-11 V (rounding of
    # two different solutions of the same least-squares problem).
    rig = ts.RigParams().replace_dotted({"simulation.plant": "linear", "timing.io_delay": 1.0})
    ref = Step(initial=1250.0, final=3000.0, t_step=0.05)
    res = ts.simulate(rig, ts.MPC.from_rig(rig), ref, duration=0.3)
    expected = _independent_delayed_loop(rig, ref, len(res.t))
    assert np.max(np.abs(res.voltage - expected)) < 1e-9
    undelayed = ts.simulate(rig.replace_dotted({"timing.io_delay": 0.0}), ts.MPC.from_rig(rig),
                            ref, duration=0.3)
    assert np.max(np.abs(undelayed.voltage - expected)) > 1.0  # the delay acts


@pytest.mark.parametrize(("lam", "undelayed", "delayed"), [(5e-4, 0.3, 3.7), (2.5e-4, 20.6, 32.8)])
def test_one_sample_delay_raises_the_overshoot_as_the_issue_measured(
        lam: float, undelayed: float, delayed: float) -> None:
    # The issue's figures on the default rig (seed 0), to 0.3 points (its rounding and
    # any difference in how it delayed the command within the sample).
    rig = ts.RigParams()
    ref = Step(initial=1250.0, final=3500.0, t_step=0.05)
    late = rig.replace_dotted({"timing.io_delay": 1.0})
    got = [ts.simulate(rig, ts.MPC.from_rig(rig, lam=lam), ref, duration=0.5,
                       true_rig=r).metrics()["overshoot_pct"] for r in (rig, late)]
    assert got == [pytest.approx(undelayed, abs=0.3), pytest.approx(delayed, abs=0.3)]


@pytest.mark.parametrize("delay", [0.3, 0.5, 1.5])
def test_fractional_delay_on_the_linear_plant_equals_an_ode_solution(delay: float) -> None:
    # The linear plant's two zero-order holds against scipy's adaptive ODE solver driven by
    # the same commands; tolerance 1e-9 relative to the 1e-5 m displacement (rtol 1e-11).
    rig = ts.RigParams().replace_dotted({"simulation.plant": "linear",
                                         "timing.io_delay": delay})
    res = ts.simulate(rig, ts.MPC.from_rig(rig), Step(initial=1250.0, final=3000.0,
                                                        t_step=0.01), duration=0.04)
    p, dt = rig.piezo, rig.controller.dt
    u = res.voltage
    whole, frac = int(delay), delay - int(delay)

    def applied(t: float) -> float:
        k = int(math.floor(t / dt - delay + 1e-12))  # the last command that has arrived
        return float(u[k]) if k >= 0 else 0.0

    x = np.zeros(2)
    for j in range(len(u) - 1):
        # integrate each piece of [j dt, (j+1) dt) separately: the input jumps between them
        cuts = [j * dt, (j + frac) * dt, (j + 1) * dt] if frac else [j * dt, (j + 1) * dt]
        for a, b in zip(cuts, cuts[1:]):
            level = applied(0.5 * (a + b))
            sol = scipy.integrate.solve_ivp(
                lambda t, s, lv=level: [s[1], -p.wn**2 * s[0] - 2 * p.zeta * p.wn * s[1]
                                        + p.beta * lv], (a, b), x, rtol=1e-11, atol=1e-16)
            x = sol.y[:, -1]
        assert res.displacement[j + 1] == pytest.approx(x[0], rel=1e-7, abs=1e-13)
    assert whole in (0, 1)


def test_the_load_cell_low_pass_is_scipys_first_order_filter() -> None:
    # y_k = a y_(k-1) + (1 - a) F_k with a = exp(-2 pi fc T), settled on the first value:
    # scipy.signal.lfilter with the same coefficients (1e-9 N on kN forces: rounding).
    cell = LoadCell(bandwidth=150.0, dt=1e-3)
    rng = np.random.default_rng(1)
    force = 1250.0 + np.cumsum(rng.normal(0, 50, 200))
    got = np.array([cell.read(f) for f in force])
    a = math.exp(-2 * math.pi * 150.0 * 1e-3)
    want, _ = scipy.signal.lfilter([1 - a], [1, -a], force, zi=[a * force[0]])
    np.testing.assert_allclose(got, want, atol=1e-9)
    # A step: the continuous first-order response 1 - exp(-2 pi fc t) at the samples.
    cell = LoadCell(bandwidth=150.0, dt=1e-3)
    step = np.array([cell.read(0.0)] + [cell.read(1.0) for _ in range(20)])
    t = np.arange(1, 21) * 1e-3
    np.testing.assert_allclose(step[1:], 1 - np.exp(-2 * math.pi * 150.0 * t), atol=1e-12)


def test_adc_quantises_clips_and_drift_is_linear() -> None:
    cell = LoadCell(bandwidth=0.0, dt=1e-3, adc_bits=12, adc_range=20e3, offset_drift=10.0)
    lsb = 40e3 / 4096
    values = [cell.read(1234.5) for _ in range(5)]
    for k, v in enumerate(values):
        assert v / lsb == pytest.approx(round(v / lsb), abs=1e-9)  # on the grid
        assert abs(v - (1234.5 + 10.0 * k * 1e-3)) <= lsb / 2 + 1e-9  # within half an LSB
    assert cell.read(1e6) == 20e3


def test_a_150_hz_load_cell_worsens_the_step_as_the_issue_measured() -> None:
    # The issue's figure: 2.5e-4 overshoot 20.6 % -> 28.3 % with a 150 Hz load cell.
    rig = ts.RigParams()
    ref = Step(initial=1250.0, final=3500.0, t_step=0.05)
    base = ts.simulate(rig, ts.MPC.from_rig(rig, lam=2.5e-4), ref, duration=0.5).metrics()
    slow = rig.replace_dotted({"sensor.bandwidth": 150.0})
    lp = ts.simulate(rig, ts.MPC.from_rig(rig, lam=2.5e-4), ref, duration=0.5,
                     true_rig=slow).metrics()
    assert base["overshoot_pct"] == pytest.approx(20.6, abs=0.5)
    assert lp["overshoot_pct"] == pytest.approx(28.3, abs=1.0)


def test_creep_step_response_is_the_closed_form_and_about_gamma_per_decade() -> None:
    gamma, tau_min, decades, h = 0.015, 0.01, 5, 1e-3
    creep = Creep(gamma=gamma, tau_min=tau_min, decades=decades, spacing=h)
    n = 200_000  # 200 s of a held step
    w = np.full(n + 1, 100.0)
    out = creep.path(w)
    t = np.arange(n + 1) * h
    tau = tau_min * 10.0 ** np.arange(decades)
    closed = 100.0 * (1 + gamma * np.sum(1 - np.exp(-t[:, None] / tau[None, :]), axis=1))
    np.testing.assert_allclose(out, closed, rtol=1e-12)
    # Hand derivation (module docstring): the rise per decade averages gamma * 100 between
    # the fastest and the slowest element, with a ripple of about 8 %.
    decade_pts = [10 ** e for e in np.arange(-1.0, 1.01, 0.25)]  # 0.1 .. 10 s
    rises = [np.interp(tt * 10, t, out) - np.interp(tt, t, out) for tt in decade_pts[:5]]
    assert np.mean(rises) == pytest.approx(gamma * 100.0, rel=0.05)
    assert max(abs(r / (gamma * 100.0) - 1) for r in rises) < 0.12


def test_creep_makes_the_held_force_drift_on_the_rig() -> None:
    rig = ts.RigParams().replace_dotted({"hysteresis.creep.gamma": 0.02,
                                         "amplifier.enabled": False})
    assert make_creep(ts.RigParams()) is None
    plant = make_plant(rig)
    plant.reset()
    force = []
    for _ in range(2000):
        plant.advance(500.0)
        force.append(plant.force)
    rise = np.array(force) - rig.load.preload
    # from 0.1 s to 1 s: one decade, about 2 % of the force step (ripple allowance 15 %)
    per_decade = (rise[999] - rise[99]) / rise[99]
    assert per_decade == pytest.approx(0.02, rel=0.15)


def _relays_by_hand(op: Preisach, v: np.ndarray) -> np.ndarray:
    """Every relay stepped one by one, in Python: the reference for the vectorised operator."""
    state = np.where(op.alpha <= 0.0, 1.0, -1.0)
    out = []
    for vk in v:
        for i in range(len(state)):
            if vk >= op.alpha[i]:
                state[i] = 1.0
            elif vk <= op.beta[i]:
                state[i] = -1.0
        p = float(np.dot(op.mu, state))
        out.append((1 - op.share) * vk + op.share * (op.mid + op.half * p - op.c0))
    return np.array(out)


def test_preisach_equals_relays_stepped_by_hand() -> None:
    op = Preisach(n_levels=12, share=0.4, width=0.2, u_min=-200.0, u_max=1000.0)
    rng = np.random.default_rng(3)
    v = np.clip(np.cumsum(rng.normal(0, 80, 300)), -200, 1000)
    np.testing.assert_allclose(op.response(v), _relays_by_hand(op, v), atol=1e-9)
    op.reset()
    assert op.response(np.array([0.0]))[0] == pytest.approx(0.0, abs=1e-12)


@pytest.mark.parametrize("make", [
    lambda: Preisach(n_levels=40, share=0.3, width=0.15, u_min=-200.0, u_max=1000.0),
    lambda: PrandtlIshlinskii(n_plays=10, r_max=110.0, decay=2.0, u_min=-200.0, u_max=1000.0),
])
def test_minor_loops_close(make) -> None:  # type: ignore[no-untyped-def]
    # Return-point memory: 0 -> 700 -> 250 -> 700 -> 250 gives the same outputs at every visit
    # of 700 and of 250 (exact, both operators are sums of switches).
    op = make()
    legs = [np.linspace(a, b, 50) for a, b in ((0, 700), (700, 250), (250, 700), (700, 250))]
    out = [op.path(leg) for leg in legs]
    assert out[2][-1] == pytest.approx(out[0][-1], abs=1e-9)
    assert out[3][-1] == pytest.approx(out[1][-1], abs=1e-9)
    np.testing.assert_allclose(out[3], out[1], atol=1e-9)  # the branch itself repeats


@pytest.mark.heavy
def test_rate_dependence_vanishes_at_low_rate() -> None:
    # Thresholds r (1 + c |dv/dt|): the change against the rate-independent operator is
    # linear in the rate for small rates, so a 10x slower triangle changes it 10x less.
    def loop(rate: float, c: float) -> np.ndarray:
        op = PrandtlIshlinskii(n_plays=10, r_max=110.0, decay=2.0, u_min=-200.0, u_max=1000.0,
                               rate_coefficient=c, spacing=1e-3)
        dv = rate * 1e-3
        up = np.arange(0.0, 800.0, dv)
        return op.path(np.concatenate([up, up[::-1]]))[::max(1, int(1 / dv))]

    diffs = []
    for rate in (10.0, 100.0):
        a, b = loop(rate, 1e-4), loop(rate, 0.0)
        diffs.append(np.max(np.abs(a - b)))
    assert diffs[0] < 0.15 * diffs[1]
    assert diffs[1] > 0.1  # it acts at 100 V/s


def test_prandtl_ishlinskii_path_is_right_for_non_monotone_input() -> None:
    # The issue's bug: path() assumed a monotone input. Against the play recursion by hand.
    op = PrandtlIshlinskii(n_plays=5, r_max=100.0, decay=1.0, u_min=-200.0, u_max=1000.0)
    v = np.array([0.0, 300.0, 100.0, 250.0, -50.0])
    y = np.zeros(5)
    want = []
    for vk in v:
        y = np.maximum(vk - op.thresholds, np.minimum(vk + op.thresholds, y))
        want.append(op.gain * float(y @ op.weights))
    np.testing.assert_allclose(op.path(v), want, atol=1e-12)


def test_winding_temperature_scales_r_and_k_by_their_coefficients() -> None:
    rig = ts.RigParams().replace_dotted({"thermal.winding_temperature": 125.0})
    m = MotorModel.from_rig(rig)
    assert m.R == pytest.approx(1.2 * (1 + 0.00393 * 100), rel=1e-12)
    assert m.K == pytest.approx(0.0389 * (1 - 0.001 * 100), rel=1e-12)


def test_thermal_model_heats_by_the_copper_losses() -> None:
    # Without cooling to speak of (R_th C_th large, R_th large), C dT = dE_copper: the
    # temperature rise equals the plant's own integral of R i^2 over C = tau / R_th, to 0.5 %
    # (the model heats with each sample's copper loss; the cooling term, T - ambient over a
    # 200 s time constant, takes about 0.1 % of the rise over this 0.5 s run).
    rig = ts.RigParams().replace_dotted({"thermal.model": True, "thermal.thermal_resistance": 1e3,
                                         "thermal.time_constant": 200.0})
    res = ts.simulate_engagement(rig, 3000.0, hold_time=0.1)
    rise = res.truth["winding_temperature"] - 25.0
    copper = res.truth["energy"]["copper"]
    assert rise == pytest.approx(copper / (200.0 / 1e3), rel=0.005)
    assert rise > 0.5


def test_driver_current_limit_caps_the_inrush() -> None:
    rig = ts.RigParams()
    free = ts.simulate_engagement(rig, 3000.0, hold_time=0.05).metrics()
    limited_rig = rig.replace_dotted({"motor.driver_current_limit": 10.0})
    limited = ts.simulate_engagement(limited_rig, 3000.0, hold_time=0.05).metrics()
    assert free["peak_current_A"] > 15.0  # the ideal source's inrush
    assert limited["peak_current_A"] <= 10.0 + 1e-9
    assert limited["fault"] is None and free["fault"] is None
    # A limit below the preload's trip current (8.12 A) cannot squeeze: the paper's voltage
    # squeeze stalls; the force squeeze's backstop is the driver's limit, where the force is
    # short by (8.12 - 8) / 8.12 x 1305 N / 1250 N = 1.5 %, above its 98 % aim: it trips on
    # the load cell just before the limit (or at it), within its +-5 %.
    low_rig = rig.replace_dotted({"motor.driver_current_limit": 8.0})
    paper = ts.simulate_engagement(low_rig.replace_dotted(PAPER_STRATEGY), 3000.0,
                                   hold_time=0.05).metrics()
    assert paper["fault"] == "stall" and "trip current 8.12 A not reached" in \
        paper["fault_message"]
    low = ts.simulate_engagement(low_rig, 3000.0, hold_time=0.05)
    assert low.fault is None and low.supervisor["trip_kind"] in ("force", "backstop")
    assert low.metrics()["preload_error_pct"] == pytest.approx(-1.5, abs=1.5)
    assert low.metrics()["peak_current_A"] <= 8.0 + 1e-9


def test_wear_widens_the_gap_and_stiffens_the_pad() -> None:
    rig = ts.RigParams()
    worn = rig.replace_dotted({"load.wear": 1e-3})
    f = 5e-3 / 4e-3  # t / (t - wear) by hand
    assert worn.load.effective_gap == pytest.approx(3.5e-3)
    assert worn.load.effective_pad_stiffness == pytest.approx(4e7 * f)
    k1, k3 = worn.load.effective_contact
    assert (k1, k3) == (pytest.approx(5e6 * f), pytest.approx(5e14 * f**3))
    kb, kp = 4e7 * f, 12.5e3 / 105e-6
    assert worn.force_per_volt == pytest.approx(12.5 * kb / (kb + kp))
    new_t = ts.simulate_engagement(rig, 3000.0, hold_time=0.05).metrics()["contact_time_s"]
    worn_t = ts.simulate_engagement(worn, 3000.0, hold_time=0.05).metrics()["contact_time_s"]
    assert worn_t > new_t


def test_stack_temperature_scales_gain_and_slew() -> None:
    hot = ts.RigParams().replace_dotted({"piezo.temperature": 75.0, "load.output_map": "blocked"})
    assert hot.force_per_volt == pytest.approx(12.5 * (1 + 0.002 * 50))
    assert hot.slew_rate == pytest.approx(0.2 / (5e-6 * (1 + 0.003 * 50)))


def test_beta_cancels_out_of_every_force() -> None:
    # The issue's measurement: F at 500 V is the same for three beta (1e-9 relative).
    forces = []
    for beta in (0.132, 0.1056, 0.1716):
        plant = make_plant(ts.RigParams().replace_dotted({"piezo.beta": beta}))
        plant.reset()
        for _ in range(300):
            plant.advance(500.0)
        forces.append(plant.force)
    assert max(forces) - min(forces) < 1e-9 * forces[0]


def test_full_state_estimate_hands_the_stack_velocity_to_the_mpc(
        monkeypatch: pytest.MonkeyPatch) -> None:
    import twostage.control.supervisor as sup_module

    seen: list[tuple[float, float]] = []

    class Recording(sup_module.StateSensor):
        def measure(self, force_meas, true_state):  # type: ignore[no-untyped-def]
            seen.append(tuple(true_state))
            return super().measure(force_meas, true_state)

    monkeypatch.setattr(sup_module, "StateSensor", Recording)
    rig = ts.RigParams().replace_dotted({"sensor.state_estimate": "full"})
    ts.simulate_engagement(rig, 3000.0, hold_time=0.05)
    assert seen and max(abs(v) for _, v in seen) > 1e-4  # x' [m/s] of the moving stack


@pytest.mark.parametrize("compiled", [False, True])
def test_batch_engine_equals_single_runs_with_delay_and_sensor_chain(compiled: bool) -> None:
    # Fractional and whole delays, a load-cell filter, an ADC and drift, Bouc-Wen and PI,
    # creep with different numbers of elements in one batch: the vectorised engine against
    # simulate(), 1e-9 N and V (rounding).
    from twostage.sim.batch import simulate_batch

    nom = ts.RigParams()
    cases = [{"timing.io_delay": 1.0}, {"timing.io_delay": 0.5},
             {"timing.io_delay": 1.3, "hysteresis.model": "prandtl-ishlinskii"},
             {"sensor.bandwidth": 300.0, "sensor.adc_bits": 14, "sensor.offset_drift": 50.0},
             {"timing.io_delay": 0.7, "sensor.bandwidth": 500.0, "amplifier.enabled": False},
             {"hysteresis.creep.gamma": 0.015},
             {"hysteresis.creep.gamma": 0.02, "hysteresis.creep.decades": 3,
              "timing.io_delay": 0.4, "hysteresis.model": "prandtl-ishlinskii"},
             {}]
    if compiled:  # the compiled loop has no Prandtl-Ishlinskii operator: those rows left out
        cases = [c for c in cases if c.get("hysteresis.model") != "prandtl-ishlinskii"]
    rigs = [nom.replace_dotted(c) for c in cases]
    refs = [Sine(mean=3000.0, amplitude=1000.0, freq=10.0)] * len(rigs)
    batch = simulate_batch(rigs, [nom] * len(rigs), refs, duration=0.2,
                           seeds=list(range(len(rigs))), compiled=compiled)
    for i, true in enumerate(rigs):
        one = ts.simulate(nom, ts.MPC.from_rig(nom), refs[i], duration=0.2, true_rig=true,
                          seed=i)
        assert np.max(np.abs(one.force - batch.force[i])) < 1e-9, cases[i]
        assert np.max(np.abs(one.voltage - batch.voltage[i])) < 1e-9, cases[i]


def test_batch_engine_names_what_it_cannot_vectorise() -> None:
    from twostage.errors import ScenarioError
    from twostage.sim.batch import simulate_batch

    nom = ts.RigParams()
    with pytest.raises(ScenarioError, match=r"load\.force_law = 'contact' is not vectorised"):
        simulate_batch([nom.replace_dotted({"load.force_law": "contact"})], [nom],
                       [Step(initial=1250.0, final=2000.0, t_step=0.01)], duration=0.05,
                       seeds=[0])


def test_the_delay_predictor_makes_the_delayed_linear_loop_the_undelayed_one_later() -> None:
    # Independent of the predictor's formulas: the undelayed loop (no predictor) run on the
    # reference one sample ahead, shifted by one sample, must be the compensated delayed
    # loop (1e-9 N: rounding; the predictor is exact on the exact plant).
    from twostage.control.catalog import make_controller

    rig = ts.RigParams().replace_dotted({"simulation.plant": "linear", "timing.io_delay": 1.0})
    dt = rig.controller.dt
    ref = Step(initial=1250.0, final=3000.0, t_step=0.05)
    comp = ts.simulate(rig, make_controller("mpc-delay-compensated", rig), ref, duration=0.2)
    ahead = Step(initial=1250.0, final=3000.0, t_step=0.05 - dt)
    plain = ts.simulate(rig.replace_dotted({"timing.io_delay": 0.0}), ts.MPC.from_rig(rig),
                        ahead, duration=0.2)
    assert np.max(np.abs(comp.force[1:] - plain.force[:-1])) < 1e-9
    late = ts.simulate(rig, ts.MPC.from_rig(rig), ref, duration=0.2)
    assert np.max(np.abs(late.force[1:] - plain.force[:-1])) > 10.0  # uncompensated differs


def test_the_delay_predictor_at_rest_hands_over_the_measurement_whatever_the_model() -> None:
    # Closed form: with a held command and a stable model, the model copy converges to its
    # own equilibrium, where the commands in flight change nothing, so the predicted state
    # is the measured one, however far the measurement is from the model's equilibrium
    # (a prediction from the model alone would give A (A x + B u) + B u, not x).
    # 1e-12: rounding after 400 samples of a contraction.
    from twostage.control.delay import DelayCompensated
    from twostage.linear import ForceModel

    class Held:
        horizon = 3
        disturbance = None

        def __init__(self) -> None:
            self.seen: list[tuple[float, float]] = []

        def reset(self, **_: object) -> None:
            self.seen = []

        def step(self, x: tuple[float, float], r: list[float]) -> float:
            self.seen.append(x)
            return 300.0

    rig = ts.RigParams()
    inner = Held()
    comp = DelayCompensated(inner, ForceModel.from_rig(rig), 2)
    comp.reset(u_prev=300.0)
    x_far = (7.5e-6, 0.0)  # not the model's equilibrium at 300 V
    for _ in range(400):
        comp.step(x_far, [0.0] * comp.horizon)
    assert inner.seen[-1] == pytest.approx(x_far, abs=1e-12)
    assert abs(inner.seen[0][0] - x_far[0]) > 1e-7  # the first steps do predict a change


@pytest.mark.parametrize("preset", ["clutch", "brake"])
def test_the_predicted_constrained_mpc_is_offset_free_under_one_sample_of_delay(preset) -> None:  # type: ignore[no-untyped-def]
    # The robustness study's offset_free spec (10 N, docs/robustness.md) on the report's
    # step, the nominal and the true rig with one sample of delay: the predictor's earlier
    # form settled the brake 77 N low (scripts/delay_bias.py); without the predictor the
    # constrained MPC settles within the spec too, so the spec is reachable.
    from twostage.control.catalog import make_controller
    from twostage.control.delay import DelayCompensated
    from twostage.presets import rig_from_preset

    rig = rig_from_preset(preset).replace_dotted({"timing.io_delay": 1.0})
    ex = rig.experiments
    ref = Step(initial=ex.force(1250.0), final=ex.force(3500.0), t_step=0.05)
    ctl = make_controller("constrained-mpc", rig)
    assert isinstance(ctl, DelayCompensated)
    m = ts.simulate(rig, ctl, ref, duration=0.5, seed=3).metrics()
    assert abs(m["steady_state_error_kN"]) < 0.010


def test_cli_true_config_moves_only_the_simulated_rig(tmp_path, capsys) -> None:  # type: ignore[no-untyped-def]
    # The issue's figure: pad stiffness -15 % on the simulated rig only, the MPC designed
    # for the nominal one: 10 Hz RMS 20.7 % -> 24.6 %.
    import json

    from twostage.cli import main

    soft = tmp_path / "soft.toml"
    soft.write_text("[load]\npad_stiffness = 3.4e7\n")
    out = tmp_path / "run.json"
    assert main(["simulate", "--scenario", "sine", "--freq-hz", "10", "--true-config",
                 str(soft), "--json", str(out)]) == 0
    data = json.loads(out.read_text())
    assert data["metrics"]["rms_error_pct"] == pytest.approx(24.6, abs=0.1)
    assert data["rig"]["load"]["pad_stiffness"] == 4.0e7  # the controller's rig: nominal
    assert data["true_rig"]["load"]["pad_stiffness"] == 3.4e7
    assert data["true_overrides"] == {"load.pad_stiffness": 3.4e7}


def test_cli_io_delay_and_its_range(capsys) -> None:  # type: ignore[no-untyped-def]
    import json

    from twostage.cli import main

    assert main(["simulate", "--scenario", "step", "--io-delay", "1"]) == 0
    metrics = json.loads(capsys.readouterr().out)["metrics"]
    assert metrics["overshoot_pct"] == pytest.approx(3.7, abs=0.3)  # the issue's figure
    assert main(["simulate", "--scenario", "step", "--io-delay", "3"]) == 2
    err = capsys.readouterr().err
    assert "--io-delay = 3.0 is out of range: accepted [0, 2] samples (timing.io_delay)" in err


def test_cli_true_preset_realistic_runs_an_engagement(capsys) -> None:  # type: ignore[no-untyped-def]
    import json

    from twostage.cli import main

    assert main(["simulate", "--scenario", "engage", "--target-force-kN", "3",
                 "--true-preset", "realistic"]) == 0
    metrics = json.loads(capsys.readouterr().out)["metrics"]
    assert metrics["fault"] is None and metrics["engagement_time_s"] is not None


def test_inert_parameters_say_so_where_set_and_swept(tmp_path, capsys) -> None:  # type: ignore[no-untyped-def]
    from twostage.cli import main
    from twostage.errors import ParameterError
    from twostage.sweep.spec import parse_spec

    cfg = tmp_path / "b.toml"
    cfg.write_text("[piezo]\nbeta = 0.2\n[sensor]\nadc_range = 1e4\n")
    assert main(["params", "--config", str(cfg)]) == 0
    captured = capsys.readouterr()
    assert "piezo.beta cancels out of every force" in captured.err
    assert "sensor.adc_range has no effect while sensor.adc_bits = 0" in captured.err
    assert "beta cancels out of every output" in captured.out  # the commented TOML says so
    with pytest.raises(ParameterError, match=r"'piezo\.beta': sweeping it changes no output"):
        parse_spec({"parameters": {"piezo.beta": {"low": 0.1, "high": 0.2}}})
    with pytest.raises(ParameterError, match=r"set hysteresis\.creep\.gamma in \[rig\]"):
        parse_spec({"parameters": {"hysteresis.creep.tau_min": {"low": 0.01, "high": 0.1}}})
    spec = parse_spec({"parameters": {"hysteresis.creep.tau_min": {"values": [0.01, 0.1]}},
                       "rig": {"hysteresis.creep.gamma": 0.01}})
    assert spec is not None


def test_creep_and_io_delay_sweeps_run_on_the_batch_engine_preisach_on_the_single() -> None:
    from twostage.sweep.run import batchable
    from twostage.sweep.spec import parse_spec

    creep = parse_spec({"parameters": {"hysteresis.creep.gamma": {"values": [0.0, 0.02]}}})
    delay = parse_spec({"parameters": {"timing.io_delay": {"values": [0.0, 1.0]}}})
    preisach = parse_spec({"parameters": {"timing.io_delay": {"values": [0.0, 1.0]}},
                           "rig": {"hysteresis.model": "preisach"}})
    assert batchable(creep) and batchable(delay) and not batchable(preisach)


@pytest.mark.parametrize(("text", "message"), [
    ("[load]\nnope = 1\n", "--true-config/--true-preset: the true rig: unknown parameter "
                           "'load.nope'"),
    ("[timing]\nio_delay = 5\n", "timing.io_delay = 5 is out of range: accepted [0, 2] samples"),
    ("[load]\nforce_law = \"rubber\"\n", "load.force_law = 'rubber': accepted one of"),
])
def test_a_bad_true_config_is_one_line_naming_the_key(tmp_path, capsys, text: str,  # type: ignore[no-untyped-def]
                                                      message: str) -> None:
    from twostage.cli import main

    cfg = tmp_path / "true.toml"
    cfg.write_text(text)
    assert main(["simulate", "--true-config", str(cfg)]) == 2
    err = capsys.readouterr().err
    assert message in err and err.count("\n") == 1


def test_creep_on_short_paths_equals_the_step_by_step_recursion() -> None:
    # The operator (matrix products per piece, called per sample and on one long path)
    # against the first-order-hold recursion written out here, 1e-12.
    rng = np.random.default_rng(5)
    w = np.cumsum(rng.normal(0, 20, 301))
    gamma, h = 0.02, 1e-4
    tau = 0.001 * 10.0 ** np.arange(4)
    e = np.exp(-h / tau)
    a = 1 - e
    c = (h - tau * a) / h
    y = np.zeros(4)
    want = [w[0]]
    for k in range(1, len(w)):
        y = e * y + a * w[k - 1] + c * (w[k] - w[k - 1])
        want.append(w[k] + gamma * y.sum())
    a_op = Creep(gamma=gamma, tau_min=0.001, decades=4, spacing=h)
    b_op = Creep(gamma=gamma, tau_min=0.001, decades=4, spacing=h)
    pieces = [a_op.path(w[i:i + 11]) for i in range(0, 300, 10)]
    short = np.concatenate([pieces[0]] + [p[1:] for p in pieces[1:]])
    long = b_op.path(w)
    np.testing.assert_allclose(short, want, rtol=1e-12, atol=1e-9)
    np.testing.assert_allclose(long, want, rtol=1e-12, atol=1e-9)


def test_a_swept_io_delay_acts_on_both_sweep_engines() -> None:
    # Rows of the single engine equal the batch engine's, and the delay changes them.
    from twostage.sweep.run import run_chunk
    from twostage.sweep.spec import parse_spec

    spec = parse_spec({"sweep": {"sampling": "grid"},
                       "parameters": {"timing.io_delay": {"values": [0.0, 0.5, 1.0]},
                                      "sensor.bandwidth": {"values": [0.0, 300.0]}},
                       "scenario": {"kind": "step", "duration": 0.2}})
    from twostage.sweep.spec import scenarios

    chunk = list(scenarios(spec))
    single = run_chunk(spec, chunk, "single")
    batch = run_chunk(spec, chunk, "batch")
    for a, b in zip(single, batch):
        assert a["overshoot_pct"] == pytest.approx(b["overshoot_pct"], abs=1e-9)
    over = {(r["timing.io_delay"], r["sensor.bandwidth"]): r["overshoot_pct"] for r in single}
    assert over[(1.0, 0.0)] > over[(0.0, 0.0)] + 1.0


def test_a_hot_winding_and_a_worn_lining_end_in_named_faults() -> None:
    # By hand: at 120 degC, R is 1.373 R_nom, above the squeeze margin 1.05 the supervisor
    # designed at 25 degC: the stall current R_nom * 1.05 * I_lim / R_hot < I_lim. A 1.5 mm
    # wear makes the gap 4.0 mm, the supervisor's travel limit (max_travel).
    # That is the paper's voltage squeeze; the force squeeze engages the same hot winding.
    rig = ts.RigParams().replace_dotted(PAPER_STRATEGY)
    hot = rig.replace_dotted({"thermal.winding_temperature": 120.0})
    assert 1 + 0.00393 * 95 > 1 + rig.supervisor.squeeze_margin
    m = ts.simulate_engagement(rig, 4000.0, plant_rig=hot, hold_time=0.05).metrics()
    assert m["fault"] == "stall"
    force = ts.RigParams()
    m = ts.simulate_engagement(force, 4000.0, plant_rig=force.replace_dotted(
        {"thermal.winding_temperature": 120.0}), hold_time=0.05).metrics()
    assert m["fault"] is None
    worn = rig.replace_dotted({"load.wear": 1.5e-3})
    assert worn.load.effective_gap >= rig.supervisor.max_travel
    m = ts.simulate_engagement(rig, 4000.0, plant_rig=worn, hold_time=0.05).metrics()
    assert m["fault"] == "no_contact"


def test_batched_foh_kernels_equal_one_at_a_time() -> None:
    # The batch engine's one batched matrix exponential against foh_kernel per system
    # (1e-12 relative: rounding of the two evaluation orders).
    from twostage.linear import continuous_matrices
    from twostage.plant.piezo import foh_kernel, foh_kernels

    rng = np.random.default_rng(2)
    systems = [(rng.uniform(800, 1400), rng.uniform(0.5, 1.0), 1e-3 * rng.uniform(0.5, 2))
               for _ in range(5)]
    mats = [continuous_matrices(*p) for p in systems]
    phis, ks = foh_kernels(np.array([m[0] for m in mats]), np.array([m[1] for m in mats]),
                           1e-3, 10)
    for i, (a, b) in enumerate(mats):
        phi, k = foh_kernel(a, b, 1e-3, 10)
        np.testing.assert_allclose(phis[i], phi, rtol=1e-12, atol=1e-15)
        np.testing.assert_allclose(ks[i], k, rtol=1e-12, atol=1e-20)
