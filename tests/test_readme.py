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


def test_speed_blocks_are_the_generated_ones(monkeypatch: pytest.MonkeyPatch) -> None:
    """The README's headline speed figures and the speed tables of docs/controllers.md and
    docs/export.md are exactly what benchmarks/run.py renders from docs/speed.json (the
    run that wrote docs/speed.md): a figure edited by hand, or a stale block after a new
    run, fails here. Every headline figure carries its ratio to its baseline."""
    import json

    root = README.parent
    monkeypatch.syspath_prepend(str(root / "benchmarks" / "speed"))
    import docs_blocks as _speed

    results = json.loads((root / "docs" / "speed.json").read_text())
    made = _speed.blocks(results)
    seen = set()
    for page in _speed.PAGES:
        for m in _speed.BLOCK.finditer((root / page).read_text()):
            seen.add(m.group("name"))
            assert m.group("body") == "\n".join(made[m.group("name")]) + "\n", (
                f"{page}: the speed block {m.group('name')!r} differs from docs/speed.json; "
                "run python benchmarks/run.py")
    assert seen == set(made)
    figures = [line for line in made["headline"] if line.startswith("- ")]
    assert figures and all(re.search(r"\d+\.\d\dx (faster|slower) than", f) for f in figures)
    # speed.md itself is the rendering of the same results
    assert (root / "docs" / "speed.md").read_text() == _speed.render(results)
