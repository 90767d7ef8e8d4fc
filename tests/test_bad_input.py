"""Bad input, item by item (the bad-input issue's list): each a clear error naming what is
wrong, never a traceback, never a silently wrong result."""

from __future__ import annotations

import math
from pathlib import Path

import pytest

import twostage as ts
from twostage.cli import main


def _cli(capsys: pytest.CaptureFixture[str], *args: str) -> tuple[int, str]:
    code = main(list(args))
    err = capsys.readouterr().err
    return code, err


def _one_line(err: str) -> str:
    lines = err.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("twostage: error: "), err
    return lines[0]


# --- 8. in-range values that crashed ---------------------------------------------------
@pytest.mark.parametrize("section, key, value, text", [
    ("piezo", "wn", "1e-300", "piezo.wn = 1e-300 is out of range: accepted [1, 1e+06] rad/s"),
    ("piezo", "u_max", "1e-300", "piezo.u_max = 1e-300 is out of range: accepted [1, 10000] V"),
])
def test_no_accepted_range_includes_a_value_that_cannot_work(
        tmp_path: Path, capsys: pytest.CaptureFixture[str], section: str, key: str, value: str,
        text: str) -> None:
    cfg = tmp_path / "rig.toml"
    cfg.write_text(f"[{section}]\n{key} = {value}\n")
    for command in (["simulate"], ["simulate", "--scenario", "engage", "--target-force-kN", "3"],
                    ["export-c", "--out", str(tmp_path / "c")]):
        code, err = _cli(capsys, *command, "--config", str(cfg))
        assert code == 2 and text in _one_line(err)


def test_design_refuses_infinite_limits_and_a_degenerate_model() -> None:
    from twostage.control.law import design_mpc
    from twostage.linear import ForceModel

    model = ForceModel.from_rig(ts.RigParams())
    with pytest.raises(ts.ParameterError, match="u_min = -inf is out of range"):
        design_mpc(model, horizon=10, lam=5e-4, u_min=-math.inf, u_max=math.inf)
    import dataclasses

    import numpy as np

    broken = dataclasses.replace(model, B=np.array([np.inf, 0.0]))
    with np.errstate(invalid="ignore"), \
            pytest.raises(ts.ParameterError, match="the MPC design is degenerate"):
        design_mpc(broken, horizon=10, lam=5e-4, u_min=-200.0, u_max=1000.0)


def test_an_engagement_shorter_than_two_samples_is_refused(
        tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    cfg = tmp_path / "rig.toml"
    cfg.write_text("[controller]\ndt = 1.0\n")
    code, err = _cli(capsys, "simulate", "--scenario", "engage", "--target-force-kN", "3",
                     "--duration", "0.05", "--config", str(cfg))
    assert code == 2 and "--duration = 0.05 is out of range: accepted [2, inf) s" in err
