"""Plants: exact discretisation, convergence of the substeps, amplifier, noise."""

from __future__ import annotations

import numpy as np
import pytest

import twostage as ts
from twostage.linear import continuous_matrices
from twostage.plant import HystereticPlant, LinearPlant, foh_kernel
from twostage.sim.references import Sine, Step


def test_foh_kernel_with_constant_input_is_zoh(rig: ts.RigParams) -> None:
    model = ts.ForceModel.from_rig(rig)
    phi, K = foh_kernel(model.Ac, model.Bc, rig.controller.dt, 10)
    np.testing.assert_allclose(phi, model.A, rtol=1e-12, atol=1e-15)
    np.testing.assert_allclose(K.sum(axis=1), model.B, rtol=1e-10)


def test_foh_kernel_is_exact_for_a_ramp() -> None:
    # x' = -a x + u with u = t: x(T) = (T/a - 1/a^2 (1 - e^{-aT})) from x(0) = 0.
    a, T = 40.0, 0.05
    _, K = foh_kernel(np.array([[-a]]), np.array([1.0]), T, 3)
    u = np.linspace(0, T, 4)
    expected = T / a - (1 - np.exp(-a * T)) / a**2
    assert float((K @ u)[0]) == pytest.approx(expected, rel=1e-12)


def test_hysteretic_plant_without_nonlinearity_equals_linear(rig: ts.RigParams) -> None:
    bare = rig.replace_dotted({"hysteresis.model": "none", "amplifier.enabled": False})
    hp, lp = HystereticPlant(bare), LinearPlant(bare)
    rng = np.random.default_rng(0)
    for u in rng.uniform(-200, 1000, 300):
        hp.advance(u)
        lp.advance(u)
        # Same exact ZOH map up to rounding: 1e-9 N on forces of kN.
        assert hp.force == pytest.approx(lp.force, abs=1e-9)


# Convergence tolerance: halving the substep must change the force by less than
# 0.5 N (0.02 % of the 2.25 kN step, 1/10 of the load-cell noise).
CONVERGENCE_N = 0.5


@pytest.mark.parametrize("model", ["bouc-wen", "prandtl-ishlinskii"])
def test_halving_the_substep_changes_little(rig: ts.RigParams, model: str) -> None:
    forces = {}
    for substeps in (10, 20, 160):
        r = rig.replace_dotted({"hysteresis.model": model, "simulation.substeps": substeps,
                                "sensor.noise_std": 0.0})
        res = ts.simulate(r, ts.MPC.from_rig(r), Step(initial=1250.0, final=3500.0,
                                                      t_step=0.02), duration=0.15)
        forces[substeps] = res.force
    assert np.abs(forces[20] - forces[10]).max() < CONVERGENCE_N
    # And the default is close to a much finer integration too.
    assert np.abs(forces[160] - forces[10]).max() < CONVERGENCE_N


def test_amplifier_slew_limit(rig: ts.RigParams) -> None:
    plant = HystereticPlant(rig.replace_dotted({"hysteresis.model": "none"}))
    volts = []
    for _ in range(40):
        plant.advance(1000.0)
        volts.append(plant.voltage)
    # 0.2 A into 5 uF = 4e4 V/s = 40 V per 1 ms sample, until 1000 V is reached.
    np.testing.assert_allclose(volts[:25], 40.0 * np.arange(1, 26), rtol=1e-12)
    assert volts[-1] == 1000.0


def test_noise_is_seeded_and_has_the_stated_size(rig: ts.RigParams) -> None:
    ctl = ts.OpenLoop.from_rig(rig)
    ref = Sine(mean=3000.0, amplitude=500.0, freq=2.0)
    a = ts.simulate(rig, ctl, ref, duration=1.0, seed=11)
    b = ts.simulate(rig, ctl, ref, duration=1.0, seed=11)
    c = ts.simulate(rig, ctl, ref, duration=1.0, seed=12)
    np.testing.assert_array_equal(a.force_measured, b.force_measured)
    assert not np.array_equal(a.force_measured, c.force_measured)
    # 1000 samples: the standard deviation's standard error is ~2.2 %; allow 10 %.
    assert np.std(a.force_measured - a.force) == pytest.approx(5.0, rel=0.10)


def test_continuous_matrices_layout() -> None:
    Ac, Bc = continuous_matrices(10.0, 0.5, 2.0)
    np.testing.assert_array_equal(Ac, [[0, 1], [-100, -10]])
    np.testing.assert_array_equal(Bc, [0, 2])


def test_sensor_difference_velocity(rig: ts.RigParams) -> None:
    from twostage.plant import StateSensor

    s = StateSensor(mode="difference", force_per_displacement=1e7, preload=1000.0, dt=1e-3)
    assert s.measure(1000.0, (0.0, 0.0)) == (0.0, 0.0)
    x, v = s.measure(1010.0, (9.0, 9.0))
    assert x == pytest.approx(1e-6) and v == pytest.approx(1e-3)


@pytest.mark.parametrize("overrides", [
    {},                                       # b = g: the branch below zero is a ramp (c = 0)
    {"hysteresis.bouc_wen.g": -0.002},        # the branch above zero is a ramp
    {"hysteresis.bouc_wen.g": 0.001},         # both branches exponential
    {"hysteresis.bouc_wen.alpha": 0.0},       # no hysteretic part
    {"amplifier.current_limit": 0.02},        # a slow amplifier: ramps over many samples
])
def test_sample_map_equals_the_array_path(overrides: dict[str, float]) -> None:
    """The default rig's closed-form sample (plant.sample_map) against the array path it
    replaces (amplifier path, Bouc-Wen along it, K @ u_eff), driven by the same random
    commands: big jumps across z = 0, small moves, holds, rail hits. Both compute one
    sum of the same terms in another order, so they agree to rounding: 1e-9 N on forces of
    kilonewtons (1e-12 relative), and the amplifier's output exactly."""
    rig = ts.RigParams().replace_dotted(overrides)
    fast, slow = HystereticPlant(rig), HystereticPlant(rig, closed_form=False)
    assert fast._map is not None and slow._map is None
    rng = np.random.default_rng(11)
    for _ in range(3000):
        kind = rng.integers(4)
        if kind == 0:
            u = rng.uniform(-400.0, 1400.0)          # anywhere, rails included
        elif kind == 1:
            u = fast.voltage + rng.normal(0.0, 2.0)  # tracking-size moves
        elif kind == 2:
            u = fast.voltage                         # hold
        else:
            u = float(rng.choice([0.0, 150.0, -200.0, 1000.0]))
        fast.advance(float(u))
        slow.advance(float(u))
        assert fast.voltage == slow.voltage
        assert abs(fast.force - slow.force) <= 1e-9
        assert abs(fast.hysteresis.z - slow.hysteresis.z) <= 1e-12


def test_sample_map_is_used_where_it_applies_and_only_there() -> None:
    """The closed form runs on the default rig (every sample) and steps aside for a delayed
    command, an ideal amplifier, creep and the other operators."""
    rig = ts.RigParams()
    plant = HystereticPlant(rig)
    assert plant._map is not None
    assert plant._map.advance(100.0) is not None
    assert HystereticPlant(rig.replace_dotted({"amplifier.enabled": False}))._map is None
    assert HystereticPlant(rig.replace_dotted({"hysteresis.creep.gamma": 0.02}))._map is None
    assert HystereticPlant(
        rig.replace_dotted({"hysteresis.model": "prandtl-ishlinskii"}))._map is None
    # a delayed command takes the array path and leaves both memories consistent
    fast, slow = HystereticPlant(rig), HystereticPlant(rig)
    slow._map = None
    for u, before in ((80.0, 0.0), (120.0, 80.0), (60.0, 120.0)):
        fast.advance(u, before, 0.4)
        slow.advance(u, before, 0.4)
        fast.advance(u)
        slow.advance(u)
        assert abs(fast.force - slow.force) <= 1e-9
