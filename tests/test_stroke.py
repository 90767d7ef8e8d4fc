"""Stroke-phase physics against closed forms: motor, screw, contact law, energy."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

import twostage as ts
from twostage.plant.actuator import TwoStagePlant
from twostage.plant.stroke import ContactLoad, MotorModel, ScrewModel


def free_rig(**extra: float) -> ts.RigParams:
    """No load at all: no spring, the rotor 10 cm away."""
    return ts.RigParams().replace_dotted({"load.gap": 0.1, "load.return_spring_force": 0.0,
                                          "load.return_spring_rate": 0.0, **extra})


def test_speed_step_matches_the_closed_form_second_order_response() -> None:
    # With T_L = 0, eq. (1)-(2) give omega/U = K / ((L s + R)(J s + f) + K^2): two real
    # poles s1, s2 from the quadratic formula, and from rest
    # omega(t) = omega_ss (1 + (s2 e^{s1 t} - s1 e^{s2 t}) / (s1 - s2)).
    rig = free_rig()
    R, L, K, J, f = 1.2, 0.34e-3, 0.0389, 8.8e-6, 6.3e-6
    a, b, c = L * J, R * J + L * f, R * f + K * K
    disc = math.sqrt(b * b - 4 * a * c)
    s1, s2 = (-b + disc) / (2 * a), (-b - disc) / (2 * a)
    w_ss = 24.0 * K / c
    plant = TwoStagePlant(rig)
    for k in range(1, 41):
        plant.advance(24.0, 0.0)
        t = k * 1e-3
        w = w_ss * (1 + (s2 * math.exp(s1 * t) - s1 * math.exp(s2 * t)) / (s1 - s2))
        # exact ZOH integration: agreement to rounding (1e-9 relative)
        assert plant.speed == pytest.approx(w, rel=1e-9, abs=1e-9)
    # The time constants are the closed forms L/R and J R / (K^2 + R f) to within the
    # ratio tau_e / tau_m = 4 % that separates them (the poles are only approximately these).
    motor = MotorModel.from_rig(rig)
    assert motor.electrical_time_constant == pytest.approx(L / R)
    assert -1.0 / s2 == pytest.approx(motor.electrical_time_constant, rel=0.06)
    assert -1.0 / s1 == pytest.approx(motor.mechanical_time_constant, rel=0.06)
    assert motor.mechanical_time_constant == pytest.approx(6.94e-3, rel=1e-3)  # by hand


def test_locked_rotor_current_rises_with_the_electrical_time_constant() -> None:
    # A 1 kg m^2 rotor hardly turns in 2 ms (back-EMF < 1e-4 V), so the current is the RL
    # step i = U/R (1 - exp(-t R / L)); sampled at 1 ms, checked at 50 substep points.
    rig = free_rig(**{"motor.inertia": 1.0, "controller.dt": 4e-5, "simulation.motor_substeps": 1})
    plant = TwoStagePlant(rig)
    for k in range(1, 51):
        plant.advance(2.0, 0.0)
        t = k * 4e-5
        assert plant.current == pytest.approx(2.0 / 1.2 * (1 - math.exp(-t * 1.2 / 0.34e-3)),
                                              rel=1e-4)


def test_screw_static_torque_force_relation_by_hand() -> None:
    screw = ScrewModel.from_rig(ts.RigParams())
    lam = math.atan(2e-3 / (math.pi * 9e-3))  # Tr10x2: lead 2 mm, mean diameter 9 mm
    phi = math.atan(0.15 / math.cos(math.radians(15)))  # 30 deg thread, mu = 0.15
    assert math.degrees(lam) == pytest.approx(4.05, abs=0.01)  # RIG.md: 4.05 deg
    assert math.degrees(phi) == pytest.approx(8.83, abs=0.01)  # RIG.md: 8.8 deg
    eta = math.tan(lam) / math.tan(lam + phi)
    assert screw.efficiency == pytest.approx(eta, rel=1e-12)
    assert eta == pytest.approx(0.31, abs=0.005)  # RIG.md: about 0.31
    # Holding 1.25 kN needs F lead / (2 pi eta) = 1.28 N m at the screw (RIG.md).
    assert screw.screw_torque(1250.0) == pytest.approx(1250 * 2e-3 / (2 * math.pi * eta))
    assert screw.screw_torque(1250.0) == pytest.approx(1.28, abs=0.01)
    # Motor side: through the 5:1 gear at 85 %, forward; backward the motor must still push.
    t_fwd, t_bwd = screw.motor_torques(1250.0)
    assert t_fwd == pytest.approx(screw.screw_torque(1250.0) / (5 * 0.85))
    assert t_bwd == pytest.approx(1250 * 4.5e-3 * math.tan(lam - phi) / (5 * 0.85))
    assert t_bwd < 0.0 < t_fwd
    # RIG.md's trip current for 1.25 kN: about 7.8 A.
    assert screw.trip_current(1250.0, 0.0389) == pytest.approx(7.8, abs=0.05)


def test_self_locking_condition() -> None:
    assert ScrewModel.from_rig(ts.RigParams()).self_locking
    slippery = ts.RigParams().replace_dotted({"screw.friction_coefficient": 0.03})
    screw = ScrewModel.from_rig(slippery)
    assert not screw.self_locking  # phi = 1.8 deg < lambda = 4.05 deg
    t_fwd, t_bwd = screw.motor_torques(1000.0)
    assert t_bwd > 0.0  # the load now drives the motor backward


def _clamp_then_cut(rig: ts.RigParams) -> tuple[TwoStagePlant, float, float]:
    """Drive into the pad at 9 V until stalled, cut the voltage; (plant, s, F) at the cut."""
    plant = TwoStagePlant(rig)
    for _ in range(400):
        plant.advance(9.0, 0.0)
    assert plant.force > 500.0 and abs(plant.speed) < 1e-6
    return plant, plant.position, plant.force


def test_self_locking_screw_holds_the_clamp_with_the_motor_off() -> None:
    plant, s0, f0 = _clamp_then_cut(ts.RigParams())
    for _ in range(1000):  # 1 s with 0 V
        plant.advance(0.0, 0.0)
    assert plant.position == s0  # not a nanometre lost
    assert plant.force == f0
    assert abs(plant.current) < 1e-9


def test_a_screw_that_is_not_self_locking_is_back_driven() -> None:
    rig = ts.RigParams().replace_dotted({"screw.friction_coefficient": 0.03})
    plant, s0, f0 = _clamp_then_cut(rig)
    for _ in range(1000):
        plant.advance(0.0, 0.0)
    assert plant.force < 0.01 * f0  # the pad and spring pushed the nut back
    assert plant.position < s0 - 0.05e-3


def test_energy_balance_over_a_stroke() -> None:
    # Supply energy = copper + viscous + screw work + kinetic + magnetic (the integrator);
    # and the screw work times eta_s eta_g = the elastic energy, computed in closed form
    # from the contact law (k1 d^2/2 + k3 d^4/4), the stack (F^2 / 2 K_p) and the spring.
    rig = ts.RigParams()
    plant, _, _ = _clamp_then_cut(rig)
    for _ in range(50):
        plant.advance(0.0, 0.0)
    e = plant.energy
    stored = plant.kinetic_energy + plant.magnetic_energy
    # Trapezoidal sums over 50 us substeps: their error is O(h^2), 1.5e-4 / 1e-5 / 6e-7 at
    # 5 / 20 / 80 substeps (scaling measured, docs/engagement.md); 1e-4 at 20.
    assert e["supply"] == pytest.approx(e["copper"] + e["viscous"] + e["screw"] + stored,
                                        rel=1e-4)
    s = plant.position
    load = ContactLoad.from_rig(rig)
    d = load.compression(s - rig.load.gap)
    F = 5e6 * d + 5e14 * d**3
    elastic = (50.0 * s + 0.5 * 2e3 * s * s + 0.5 * 5e6 * d * d + 0.25 * 5e14 * d**4
               + F * F / (2 * rig.stack_stiffness))
    assert plant.elastic_energy == pytest.approx(elastic, rel=1e-12)
    eta = ScrewModel.from_rig(rig).efficiency * 0.85
    # T_L is held over a substep while the force grows: an O(h) error, 7e-3 / 1.8e-3 /
    # 4.5e-4 at 5 / 20 / 80 substeps; 5e-3 at 20.
    assert e["screw"] * eta == pytest.approx(elastic, rel=5e-3)


@settings(max_examples=200, deadline=None)
@given(st.floats(min_value=1e-9, max_value=1e-3), st.floats(min_value=0.3, max_value=3.0))
def test_series_contact_solution_satisfies_its_equation(e: float, scale: float) -> None:
    load = ContactLoad(gap=0.0, k1=5e6 * scale, k3=5e14 * scale, stack_stiffness=1.19e8,
                       spring_force=0.0, spring_rate=0.0)
    d = load.compression(e)
    force = load.k1 * d + load.k3 * d**3
    assert 0.0 < d <= e
    assert d + force / load.stack_stiffness == pytest.approx(e, rel=1e-12)
    assert load.approach_for_force(force) == pytest.approx(e, rel=1e-9)


def test_contact_law_anchors_from_rig_md() -> None:
    load = ContactLoad.from_rig(ts.RigParams())
    assert load.pad_force_of_compression(0.1e-3) == pytest.approx(1000.0)  # 1 kN at 0.1 mm
    assert load.pad_force_of_compression(0.2e-3) == pytest.approx(5000.0)  # 5 kN at 0.2 mm
    assert load.pad_force(-1e-6) == 0.0


def test_the_plant_measures_first_touch_at_the_gap() -> None:
    plant = TwoStagePlant(ts.RigParams())
    positions = []
    while plant.touch_time is None:
        plant.advance(9.0, 0.0)
        positions.append(plant.position)
    # The nut moved ~15 um per sample: the touch lies in the last sample, at s = gap.
    assert positions[-2] < 2.5e-3 <= positions[-1]
    assert plant.touch_time == pytest.approx(plant.time, abs=1e-3)
    assert np.isfinite(plant.force)
