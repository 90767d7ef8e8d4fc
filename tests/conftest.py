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


_REPRODUCTION: dict[str, object] = {}


def pytest_collection_modifyitems(session: pytest.Session, config: pytest.Config,
                                  items: list[pytest.Item]) -> None:
    """Start the one ``twostage reproduce`` subprocess as soon as collection shows a test
    needs it, so that it runs beside the in-process tests on the second core."""
    if not any("reproduction" in getattr(item, "fixturenames", ()) for item in items):
        return
    out = Path(config._tmp_path_factory.mktemp("reproduce")) / "report"  # type: ignore[attr-defined]
    _REPRODUCTION["out"] = out
    _REPRODUCTION["proc"] = subprocess.Popen(
        [sys.executable, "-m", "twostage.cli", "reproduce", "--out", str(out)],
        stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True)


def pytest_sessionfinish(session: pytest.Session, exitstatus: int) -> None:
    proc = _REPRODUCTION.get("proc")
    if isinstance(proc, subprocess.Popen) and proc.poll() is None:
        proc.kill()
        proc.communicate()


@pytest.fixture(scope="session")
def reproduction() -> tuple[Path, str]:
    """One real ``twostage reproduce`` (a subprocess, the command's smoke test), shared by
    every test that reads the report: (its output folder, its stderr)."""
    proc = _REPRODUCTION["proc"]
    assert isinstance(proc, subprocess.Popen)
    if "stderr" not in _REPRODUCTION:
        _, stderr = proc.communicate(timeout=600)
        _REPRODUCTION["stderr"] = stderr
    stderr = str(_REPRODUCTION["stderr"])
    assert proc.returncode == 0, stderr
    out = _REPRODUCTION["out"]
    assert isinstance(out, Path)
    return out, stderr
