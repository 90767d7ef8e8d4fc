"""Models out and in: scipy and python-control state-space systems (issue 17, part 1).

Independent references: python-control's own ``c2d`` of the continuous model, scipy's
``dlsim`` against the package's simulator, and round trips.
"""

from __future__ import annotations

import numpy as np
import pytest
import scipy.signal

import twostage as ts
from twostage.control import MPC
from twostage.control.law import design_mpc
from twostage.linear import ForceModel

MODEL = ForceModel.from_rig(ts.RigParams())


def test_to_control_equals_python_controls_zoh_of_eq_8() -> None:
    """The done-when: ``to_control()`` equals ``control.c2d(control.ss(Ac, Bc, C, 0), dt,
    'zoh')`` to 1e-12 (relative to each matrix's largest entry)."""
    control = pytest.importorskip("control")
    m = MODEL
    # the force in N out (the model's C is in kN)
    ref = control.c2d(control.ss(m.Ac, m.Bc.reshape(-1, 1), 1e3 * m.C.reshape(1, -1), 0), m.dt,
                      "zoh")
    sys = m.to_control()
    assert sys.dt == m.dt
    for name in ("A", "B", "C", "D"):
        a, b = np.asarray(getattr(sys, name)), np.asarray(getattr(ref, name))
        assert np.max(np.abs(a - b)) <= 1e-12 * max(1.0, float(np.max(np.abs(b)))), name
    cont = m.to_control(continuous=True)
    assert cont.dt == 0 and np.array_equal(np.asarray(cont.A), m.Ac)
    assert (sys.input_labels, sys.output_labels, sys.state_labels) == (
        ["voltage_V"], ["force_N"], ["x_m", "xdot_m_per_s"])
    kn = m.to_control(force_unit="kN")
    assert kn.output_labels == ["force_kN"] and np.array_equal(np.asarray(kn.C), m.C[None])


@pytest.mark.parametrize("kind", ["scipy", "control"])
def test_a_model_round_trips_unchanged(kind: str) -> None:
    """to_statespace / to_control then from_statespace: A, B, C, dt and the offset
    unchanged; Ac and Bc (recovered by the matrix logarithm) to 1e-9 relative."""
    if kind == "control":
        pytest.importorskip("control")
    sys = MODEL.to_statespace() if kind == "scipy" else MODEL.to_control()
    # scipy's system does not say its unit; python-control's names it (force_N)
    unit = {"force_unit": "N"} if kind == "scipy" else {}
    back = ForceModel.from_statespace(sys, y_offset=1e3 * MODEL.y_offset, **unit)
    for name in ("A", "B"):
        assert np.array_equal(getattr(back, name), getattr(MODEL, name)), name
    np.testing.assert_allclose(back.C, MODEL.C, rtol=1e-15)  # N -> kN, one rounding
    assert back.dt == MODEL.dt and back.y_offset == pytest.approx(MODEL.y_offset, rel=1e-15)
    np.testing.assert_allclose(back.Ac, MODEL.Ac, rtol=1e-9, atol=1e-9 * np.abs(MODEL.Ac).max())
    np.testing.assert_allclose(back.Bc, MODEL.Bc, rtol=1e-9, atol=1e-9 * np.abs(MODEL.Bc).max())
    cont = ForceModel.from_statespace(MODEL.to_statespace(continuous=True), dt=MODEL.dt,
                                      force_unit="N")
    assert np.array_equal(cont.A, MODEL.A) and np.array_equal(cont.B, MODEL.B)


def test_scipy_simulates_the_exported_model_as_the_package_does() -> None:
    """scipy's dlsim of to_statespace() against the package's own recursion of eq. (9):
    the same force to 1e-12 kN over 200 samples of a random voltage."""
    sys = MODEL.to_statespace(force_unit="kN")
    u = np.random.default_rng(3).uniform(-200, 1000, 200)
    _, y, _ = scipy.signal.dlsim(sys, u)
    x = np.zeros(2)
    ours = []
    for uk in u:
        ours.append(float(MODEL.C @ x))
        x = MODEL.A @ x + MODEL.B * uk
    np.testing.assert_allclose(y[:, 0], ours, rtol=0, atol=1e-12)


def test_a_users_model_designs_the_same_mpc() -> None:
    """An MPC designed from the model that came back from scipy steps as the rig's."""
    rig = ts.RigParams()
    back = ForceModel.from_statespace(MODEL.to_statespace(force_unit="kN"),
                                      y_offset=MODEL.y_offset, force_unit="kN")
    law = design_mpc(back, horizon=10, lam=5e-4, u_min=-200.0, u_max=1000.0)
    ours, ref = MPC(law), MPC.from_rig(rig)
    ours.reset(), ref.reset()
    for k in range(30):
        x = (1e-6 * k, 1e-4)
        assert ours.step(x, [3000.0] * 10) == ref.step(x, [3000.0] * 10)


@pytest.mark.parametrize(("sys", "text"), [
    (scipy.signal.StateSpace(np.eye(3), np.ones((3, 1)), np.ones((1, 3)), 0, dt=1e-3),
     "accepted second order"),
    (scipy.signal.StateSpace(np.eye(2) * 0.5, np.ones((2, 1)), np.ones((1, 2)), 1.0, dt=1e-3),
     "D = 1.0"),
    (scipy.signal.TransferFunction([1.0], [1.0, 2.0, 1.0]), "not a state-space system"),
    (scipy.signal.StateSpace(-0.5 * np.eye(2), np.ones((2, 1)), np.ones((1, 2)), 0, dt=1e-3),
     "negative real axis"),
    (scipy.signal.StateSpace(-np.eye(2), np.ones((2, 1)), np.ones((1, 2)), 0),
     "needs dt > 0"),
])
def test_other_systems_are_refused_with_the_reason(sys: object, text: str) -> None:
    with pytest.raises(ts.ParameterError, match=text):
        ForceModel.from_statespace(sys, force_unit="kN")


def test_a_system_that_does_not_say_its_force_unit_is_refused() -> None:
    """A scipy system carries no names: its force unit must be given, never guessed (a
    guess a thousand times off designs a wrong MPC without a word); a python-control
    system named force_kN says it, and a contradicting force_unit is refused."""
    with pytest.raises(ts.ParameterError, match="force_unit is needed"):
        ForceModel.from_statespace(MODEL.to_statespace())
    with pytest.raises(ts.ParameterError, match="force_unit = 'lbf'"):
        ForceModel.from_statespace(MODEL.to_statespace(), force_unit="lbf")
    pytest.importorskip("control")
    sys = MODEL.to_control(force_unit="kN")
    assert np.array_equal(ForceModel.from_statespace(sys).C, MODEL.C)
    with pytest.raises(ts.ParameterError, match="named force_kN"):
        ForceModel.from_statespace(sys, force_unit="N")
