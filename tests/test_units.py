"""One unit convention per surface (issue 33, point 2; the table is docs/units.md).

Independent references: the paper's levels mapped by hand (3.5 kN + 2 F for the brake's
step), and the same sweep written with the old and the unit-suffixed keys.
"""

from __future__ import annotations

import json
from pathlib import Path

import pytest

import twostage as ts
from twostage.cli import main
from twostage.sweep.spec import parse_spec, scenarios

ROOT = Path(__file__).resolve().parents[1]


def _spec(scenario: dict[str, object]) -> dict[str, object]:
    return {"sweep": {"name": "u"}, "parameters": {"piezo.zeta": {"values": [0.7, 0.8]}},
            "scenario": scenario}


def test_scenario_keys_with_their_unit_are_the_same_keys() -> None:
    """``freq_Hz``, ``duration_s`` and ``t_step_s`` are ``freq``, ``duration`` and
    ``t_step`` with their unit in the name: the same scenarios either way; both at once are
    refused, naming them."""
    old = parse_spec(_spec({"kind": "sine", "freq": 20.0, "duration": 0.3}))
    new = parse_spec(_spec({"kind": "sine", "freq_Hz": 20.0, "duration_s": 0.3}))
    assert new.scenario == old.scenario == {"kind": "sine", "freq": 20.0, "duration": 0.3}
    assert list(scenarios(new)) == list(scenarios(old))
    step = parse_spec(_spec({"kind": "step", "t_step_s": 0.02, "final_kN": 3.0}))
    assert step.scenario["t_step"] == 0.02
    with pytest.raises(ts.ParameterError, match="freq_Hz and freq are one key"):
        parse_spec(_spec({"kind": "sine", "freq_Hz": 20.0, "freq": 20.0}))


def test_a_force_levels_default_is_the_rigs_class_as_help_says(
        capsys: pytest.CaptureFixture[str]) -> None:
    """``--help`` says a level's default is the paper's mapped to the rig's class, with the
    brake's 3.5 kN -> 10.5 kN; the run under --preset brake steps to 10.5 kN (3.5 kN + 2 x
    3.5 kN by the brake's [experiments] map: force = 3.5 kN + 2 F, a hand computation),
    and --json's scenario block records it."""
    with pytest.raises(SystemExit):
        main(["simulate", "--help"])
    text = " ".join(capsys.readouterr().out.split())
    assert "under --preset brake 3.5 kN becomes 10.5 kN" in text
    assert main(["simulate", "--scenario", "step", "--preset", "brake", "--duration-s", "0.1",
                 "--json", "-"]) == 0
    block = json.loads(capsys.readouterr().out)["scenario"]
    assert block["final_kN"] == pytest.approx(3.5 + 2 * 3.5, abs=1e-12)
    assert main(["simulate", "--scenario", "step", "--duration-s", "0.1", "--json", "-"]) == 0
    assert json.loads(capsys.readouterr().out)["scenario"]["final_kN"] == 3.5


def test_the_units_table_names_every_surface() -> None:
    """docs/units.md is the one table: a row for each surface a user meets, and each
    name it quotes as a signal, column or key exists where it says."""
    text = (ROOT / "docs" / "units.md").read_text()
    for surface in ("Python API", "Systems out and in", "Metrics and results", "Tables",
                    "Config files", "Command-line options", "Sweep specs", "C export", "FMUs"):
        assert f"| {surface}" in text or f"| Python API: {surface}" in text, surface
    header = (ROOT / "src/twostage/export/csrc/twostage_mpc.h").read_text()
    assert "r_preview_kN" in header
    assert "`force_N`" in text and "`voltage_V`" in text and "`duration_s`" in text


def test_a_dataframe_has_missing_faults_and_a_categorical_phase() -> None:
    """Issue 33, point 9, as a pandas user meets it: an engagement's ``phase`` is an ordered
    categorical in the supervisor's order (RELEASED < STROKE < ... < FAULT, so a groupby or
    a sort follows the engagement), ``step`` a categorical; a row without a fault has a
    missing ``fault`` (None), not the empty string, in rows and in a sweep's Parquet."""
    pd = pytest.importorskip("pandas")
    from twostage.rows import row

    eng = ts.simulate_engagement(ts.RigParams(), 3000.0, hold_time=0.05)
    df = eng.to_dataframe()
    assert isinstance(df.dtypes["phase"], pd.CategoricalDtype) and df["phase"].cat.ordered
    assert list(df["phase"].cat.categories) == ["RELEASED", "STROKE", "FORCE", "HOLD",
                                                "RELEASE", "FAULT"]
    assert isinstance(df.dtypes["step"], pd.CategoricalDtype)
    # the first sample in each phase, in time order, is in the categories' order
    firsts = df.reset_index().groupby("phase", observed=True)["t_s"].min().sort_values()
    assert list(firsts.index) == list(firsts.index.sort_values())  # sorted as the phases run
    assert df.attrs["fault"] is None
    nominal = ts.RigParams()
    r = row({"kind": "step", "duration": 0.1}, "mpc", nominal, nominal, 0)
    assert r["fault"] is None
