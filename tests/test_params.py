"""Rig parameters: the paper's values, derived quantities by hand, TOML, clear errors."""

from __future__ import annotations

import math
import re

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

import twostage as ts
from twostage.errors import ParameterError


def test_defaults_are_table_1(rig: ts.RigParams) -> None:
    # Published values: Table 1 and the rig description of the paper.
    assert rig.piezo.wn == 1113.0
    assert rig.piezo.zeta == 0.75
    assert rig.piezo.beta == 0.132
    assert rig.controller.dt == 1e-3
    assert (rig.piezo.u_min, rig.piezo.u_max) == (-200.0, 1000.0)
    assert rig.controller.horizon == 10
    assert rig.piezo.blocked_force == 12.5e3
    assert rig.piezo.free_stroke == 105e-6
    assert rig.load.preload == 1250.0


def test_static_gain_is_106_6_um_at_1000_V(rig: ts.RigParams) -> None:
    # Hand computation (RIG.md): 0.132 / 1113^2 * 1000 = 106.56 um. Tolerance: the
    # published figure's rounding to 0.1 um.
    assert abs(rig.static_gain * 1000.0 - 106.6e-6) < 0.05e-6


def test_force_per_volt_series_map_by_hand(rig: ts.RigParams) -> None:
    # Eq. (3) by hand: K_p = 12.5 kN / 105 um; F(1000 V) = 12.5 kN * K_b / (K_b + K_p).
    kp = 12.5e3 / 105e-6
    kb = 4.0e7
    expected = 12.5e3 * kb / (kb + kp) / 1000.0
    assert rig.force_per_volt == pytest.approx(expected, rel=1e-12)
    # ... which puts 1000 V at about 4.4 kN total, the paper's plotted range.
    assert 4.2e3 < rig.load.preload + 1000.0 * rig.force_per_volt < 4.6e3
    # K_F maps the state of eq. (8) to force: K_F * static gain = force per volt.
    assert rig.force_per_displacement * rig.static_gain == pytest.approx(expected, rel=1e-12)


def test_blocked_map_by_hand(rig: ts.RigParams) -> None:
    blocked = rig.replace_dotted({"load.output_map": "blocked"})
    assert blocked.force_per_volt == pytest.approx(12.5, rel=1e-12)  # 12.5 kN / 1000 V


def test_slew_rate_is_current_over_capacitance(rig: ts.RigParams) -> None:
    assert rig.slew_rate == pytest.approx(0.2 / 5e-6, rel=1e-12)


def test_toml_round_trip_of_defaults(rig: ts.RigParams) -> None:
    assert ts.loads_toml(ts.dumps_toml(rig)) == rig


def test_toml_accepts_units() -> None:
    rig = ts.loads_toml('[load]\npreload = "1.5 kN"\n[piezo]\nfree_stroke = "90 um"\n')
    assert rig.load.preload == 1500.0
    assert rig.piezo.free_stroke == pytest.approx(90e-6, rel=1e-15)


@settings(max_examples=40, deadline=None)
@given(wn=st.floats(1.0, 1e5), zeta=st.floats(0.01, 5.0), lam=st.floats(1e-8, 1e3),
       horizon=st.integers(1, 50), preload=st.floats(0.0, 1e4),
       model=st.sampled_from(["bouc-wen", "prandtl-ishlinskii", "none"]))
def test_toml_round_trip_random(wn: float, zeta: float, lam: float, horizon: int,
                                preload: float, model: str) -> None:
    rig = ts.RigParams().replace_dotted({
        "piezo.wn": wn, "piezo.zeta": zeta, "controller.lam": lam,
        "controller.horizon": horizon, "load.preload": preload, "hysteresis.model": model})
    assert ts.loads_toml(ts.dumps_toml(rig)) == rig


@pytest.mark.parametrize("text, pattern", [
    ("[piezo]\nwn_hz = 177.0\n", r"unknown parameter 'piezo\.wn_hz'.*accepted keys.*wn"),
    ("[piezoo]\nwn = 1.0\n", r"unknown section \[piezoo\]"),
    ("[piezo]\nwn = -5.0\n", r"piezo\.wn = -5\.0 is out of range: accepted \[1, 1e\+06\] rad/s"),
    ("[piezo]\nzeta = 0\n", r"piezo\.zeta = 0 is out of range: accepted \[0\.001, 10\]"),
    ("[load]\npreload = \"1.25 mm\"\n", r"load\.preload = '1\.25 mm'.*accepted unit.*kN"),
    ("[load]\npreload = \"heavy\"\n", r"load\.preload = 'heavy'"),
    ("[controller]\nhorizon = 10.5\n", r"controller\.horizon = 10\.5: expected an integer"),
    ("[controller]\nhorizon = 0\n",
     r"controller\.horizon = 0 is out of range: accepted \[1, 500\]"),
    ("[controller]\nlam = true\n", r"controller\.lam = True: expected a number"),
    ("[hysteresis]\nmodel = \"maxwell\"\n", r"hysteresis\.model = 'maxwell': accepted one of"),
    ("[piezo]\nu_min = -200.0\nu_max = -300.0\n", r"piezo\.u_max = -300\.0 is out of range"),
    ("[piezo]\nu_min = 0.0\nu_max = 0.0\n", r"piezo\.u_max = 0\.0 is out of range"),
    ("[hysteresis.bouc_wen]\nb = 1e-3\ng = 2e-3\n", r"\|g\| <= b"),
    ("[amplifier]\ncurrent_limit = 0.0\n", r"amplifier\.current_limit = 0\.0 is out of range"),
    ("[sensor]\nnoise_std = nan\n", r"sensor\.noise_std = nan: expected a finite number"),
    ("[piezo\nwn = 1\n", r"not valid TOML"),
])
def test_bad_values_name_key_value_and_range(text: str, pattern: str) -> None:
    with pytest.raises(ParameterError, match=pattern):
        ts.loads_toml(text)


def test_constructor_validates_directly() -> None:
    with pytest.raises(ParameterError, match=r"controller\.dt = 0\.0 is out of range"):
        ts.params.ControllerParams(dt=0.0)


def test_replace_dotted_rejects_unknown_key(rig: ts.RigParams) -> None:
    with pytest.raises(ParameterError, match=r"unknown parameter 'controller\.lambda'"):
        rig.replace_dotted({"controller.lambda": 1e-3})


def test_dump_documents_every_key_with_unit_and_range(rig: ts.RigParams) -> None:
    text = ts.dumps_toml(rig)
    for line in text.splitlines():
        if "=" in line and not line.startswith("#"):
            assert re.search(r"# .*accepted ", line), line
    assert "wn = 1113.0  # [rad/s]" in text
    assert math.isclose(ts.loads_toml(text).static_gain, rig.static_gain)
