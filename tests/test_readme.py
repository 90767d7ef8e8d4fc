"""The README's example runs as written (documentation that cannot rot silently)."""

from __future__ import annotations

import re
from pathlib import Path

import pytest

README = Path(__file__).resolve().parents[1] / "README.md"


def test_readme_python_example_runs(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    blocks = re.findall(r"```python\n(.*?)```", README.read_text(), flags=re.S)
    assert blocks, "README has no python example"
    monkeypatch.chdir(tmp_path)
    namespace: dict[str, object] = {}
    exec(compile(blocks[0], "README.md", "exec"), namespace)
    metrics = namespace["res"].metrics()  # type: ignore[attr-defined]
    # The example is the 10 Hz sine at lambda = 0.0005: its RMS error is finite and the run
    # tracks (RMS error below the 1 kN amplitude).
    assert 0 < metrics["rms_error_kN"] < 1.0
    assert (tmp_path / "run.png").stat().st_size > 1000
    # The engagement example ends RELEASED with a preload near the wanted 1.25 kN.
    eng = namespace["eng"]
    assert eng.transitions[-1].target == "RELEASED"  # type: ignore[attr-defined]
    assert abs(eng.metrics()["preload_kN"] - 1.25) < 0.125  # type: ignore[attr-defined]
