"""Shared fixtures. Each tolerance in the tests is named where it is used, with its reason."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import pytest

import twostage as ts


@pytest.fixture
def rig() -> ts.RigParams:
    """The default rig (Table 1 and docs/parameters.md)."""
    return ts.RigParams()


@pytest.fixture
def linear_rig() -> ts.RigParams:
    """The default rig with the exact linear plant (noise-free, ideal amplifier)."""
    return ts.RigParams().replace_dotted({"simulation.plant": "linear"})


@pytest.fixture(scope="session")
def reproduction(tmp_path_factory: pytest.TempPathFactory) -> tuple[Path, str]:
    """One real ``twostage reproduce`` (a subprocess, the command's smoke test), shared by
    every test that reads the report: (its output folder, its stderr). In the heavy tier;
    under pytest-xdist the other worker runs other tests meanwhile."""
    out = tmp_path_factory.mktemp("reproduce") / "report"
    proc = subprocess.run([sys.executable, "-m", "twostage.cli", "reproduce", "--out", str(out)],
                          stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True,
                          timeout=600)
    assert proc.returncode == 0, proc.stderr
    return out, proc.stderr
