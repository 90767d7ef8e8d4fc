"""Hysteresis operators: exact solutions against numerical integration and recurrences."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

import twostage as ts
from twostage.hysteresis import BoucWen, NoHysteresis, PrandtlIshlinskii, Preisach, make_hysteresis
from twostage.sim.metrics import hysteresis_width_pct
from twostage.sim.references import Sine


def _bouc_wen_euler(v: np.ndarray, alpha: float, b: float, g: float, gain: float,
                    per_volt: int = 200) -> np.ndarray:
    """Bouc-Wen by explicit Euler on tiny input increments (a different algorithm)."""
    z, out, prev = 0.0, [], 0.0
    for target in v:
        n = max(1, int(abs(target - prev) * per_volt))
        dv = (target - prev) / n
        for _ in range(n):
            z += alpha * dv - b * abs(dv) * z - g * dv * abs(z)
        prev = target
        out.append(gain * (target - z))
    return np.array(out)


def test_bouc_wen_exact_solution_matches_fine_euler() -> None:
    bw = BoucWen(alpha=0.3, b=2e-3, g=2e-3, u_min=-200.0, u_max=1000.0)
    v = np.array([0, 300, 900, 1000, 400, -200, 100, 50, 700, -100, 0], dtype=float)
    # Euler with 0.005 V increments: its O(h) error is ~ alpha * b * h * |z| ~ 1e-3 V.
    np.testing.assert_allclose(bw.response(v),
                               _bouc_wen_euler(v, 0.3, 2e-3, 2e-3, bw.gain), atol=2e-3)


@settings(max_examples=30, deadline=None)
@given(points=st.lists(st.floats(-200.0, 1000.0), min_size=2, max_size=12),
       refine=st.integers(2, 7), model=st.sampled_from(["bw", "pi", "preisach"]))
def test_operators_are_rate_independent(points: list[float], refine: int, model: str) -> None:
    """Inserting intermediate samples on each monotone piece changes nothing."""
    def make():  # type: ignore[no-untyped-def]
        if model == "bw":
            return BoucWen(alpha=0.3, b=2e-3, g=2e-3, u_min=-200.0, u_max=1000.0)
        if model == "preisach":
            return Preisach(n_levels=40, share=0.3, width=0.25, u_min=-200.0, u_max=1000.0)
        return PrandtlIshlinskii(n_plays=10, r_max=110.0, decay=2.0, u_min=-200.0,
                                 u_max=1000.0)
    v = np.array([0.0, *points])
    fine = np.concatenate([np.linspace(a, b, refine, endpoint=False) for a, b in
                           zip(v[:-1], v[1:])] + [v[-1:]])
    coarse_out = make().response(v)
    fine_out = make().response(fine)
    # Common points are every refine-th sample; exact operators agree to rounding.
    np.testing.assert_allclose(fine_out[::refine], coarse_out, atol=1e-9)


def _play_recurrence(v: np.ndarray, r: float) -> np.ndarray:
    y, out = 0.0, []
    for x in v:
        y = max(x - r, min(x + r, y))
        out.append(y)
    return np.array(out)


def test_prandtl_ishlinskii_equals_textbook_recurrence() -> None:
    pi = PrandtlIshlinskii(n_plays=10, r_max=110.0, decay=2.0, u_min=-200.0, u_max=1000.0)
    rng = np.random.default_rng(3)
    v = np.cumsum(rng.normal(0, 80, 400)).clip(-200, 1000)
    thresholds = np.linspace(0, 110.0, 10)
    w = np.exp(-2.0 * thresholds / 110.0)
    w /= w.sum()
    expected = pi.gain * sum(wi * _play_recurrence(v, r) for wi, r in zip(w, thresholds))
    np.testing.assert_allclose(pi.response(v), expected, atol=1e-9)


@pytest.mark.parametrize("model", ["bouc-wen", "prandtl-ishlinskii", "preisach"])
def test_normalised_full_range_loop_spans_voltage_range(rig: ts.RigParams, model: str) -> None:
    h = make_hysteresis(rig.replace_dotted({"hysteresis.model": model}))
    # Six full cycles: the Bouc-Wen loop converges geometrically to the periodic one.
    cycle = [np.linspace(1000, -200, 50), np.linspace(-200, 1000, 50)]
    v = np.concatenate([np.linspace(0, 1000, 50)] + cycle * 6)
    y = h.response(v)
    tail = y[-100:]
    # The free stroke stays beta/wn^2 * 1200 V over the major loop (to 1e-6 V).
    assert np.ptp(tail) == pytest.approx(1200.0, abs=1e-6)


@pytest.mark.parametrize("model", ["bouc-wen", "prandtl-ishlinskii", "preisach"])
def test_defaults_give_10_to_15_percent_open_loop_hysteresis(rig: ts.RigParams,
                                                             model: str) -> None:
    """The paper: "Hysteresis ... approximately 10-15%" (its Fig. 9, open loop, 1 Hz)."""
    r = rig.replace_dotted({"hysteresis.model": model})
    res = ts.simulate(r, ts.OpenLoop.from_rig(r), Sine(mean=3000.0, amplitude=1000.0,
                                                        freq=1.0), duration=2.0)
    width = res.metrics()["hysteresis_width_pct"]
    assert 10.0 <= width <= 15.0


def test_no_hysteresis_is_identity() -> None:
    v = np.array([0.0, 5.0, -3.0, 900.0])
    np.testing.assert_array_equal(NoHysteresis().response(v), v)


def test_loop_width_of_known_loop() -> None:
    # x = cos t, y = x + w sin t: vertical gap 2 w sqrt(1 - x^2), widest 2w at x = 0;
    # y spans 2 sqrt(1 + w^2). So the width is 100 w / sqrt(1 + w^2) %.
    w = 0.2
    t = np.linspace(0, 2 * np.pi, 20001)
    x = np.cos(t)
    width = hysteresis_width_pct(x, x + w * np.sin(t))
    assert width == pytest.approx(100 * w / np.sqrt(1 + w**2), rel=1e-4)
