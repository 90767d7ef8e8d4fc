"""The package as installed: one version, a light import."""

from __future__ import annotations

import subprocess
import sys
from importlib import metadata

import pytest

import twostage as ts


def test_the_version_has_one_source() -> None:
    """pyproject.toml reads it from twostage/_version.py: the installed metadata agrees."""
    assert metadata.version("twostage-actuator") == ts.__version__


def test_import_twostage_loads_neither_scipy_signal_nor_linalg_nor_matplotlib() -> None:
    """What made ``import twostage`` take 0.7 s: scipy.signal (for one ZOH), scipy.linalg
    and matplotlib are imported where they are used, never at import (benchmarks/
    bench_import.py measures the time)."""
    code = ("import sys, twostage\n"
            "heavy = [m for m in ('scipy.signal', 'scipy.linalg', 'scipy.optimize', "
            "'matplotlib', 'daqp') if m in sys.modules]\n"
            "print(','.join(heavy))\n")
    proc = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                          timeout=60)
    assert proc.returncode == 0 and proc.stdout.strip() == "", proc.stdout + proc.stderr


def test_every_benchmark_and_script_imports(monkeypatch: pytest.MonkeyPatch) -> None:
    """Benchmarks and calibration scripts are not run by the tests (they time things or
    take minutes), but each must at least import against the current package: a renamed
    function would otherwise go unnoticed until someone runs them. Each is imported as
    ``python benchmarks/x.py`` runs it, its folder first on ``sys.path`` (so the shared
    ``benchmarks/_timer.py`` imports); modules named ``_*`` are helpers, not scripts."""
    import importlib.util
    from pathlib import Path

    root = Path(__file__).resolve().parents[1]
    monkeypatch.syspath_prepend(str(root / "benchmarks"))
    for path in sorted([*root.glob("benchmarks/[!_]*.py"), *root.glob("scripts/[!_]*.py")]):
        spec = importlib.util.spec_from_file_location(f"_check_{path.stem}", path)
        assert spec is not None and spec.loader is not None
        module = importlib.util.module_from_spec(spec)
        spec.loader.exec_module(module)  # module level only: main() is behind __name__
        assert callable(getattr(module, "main", None)), path.name


def test_the_limits_table_states_the_enforced_values() -> None:
    """docs/limits.md's table names a constant beside each limit; its value there is the
    constant's (so the documented limits are the enforced ones)."""
    import importlib
    import re
    from pathlib import Path

    text = (Path(__file__).resolve().parents[1] / "docs" / "limits.md").read_text()
    rows = [line.split("|")[1:-1] for line in text.splitlines()
            if line.startswith("| ") and "`twostage." in line]
    checked = {}
    for cells in rows:
        name = re.fullmatch(r"\s*`(twostage\.[\w.]+)`\s*", cells[2])
        assert name, cells
        module, _, attr = name.group(1).rpartition(".")
        value = getattr(importlib.import_module(module), attr)
        assert float(cells[1]) == float(value), (name.group(1), cells[1], value)
        checked[name.group(1)] = value
    # every limit the package defines is in the table
    assert {"twostage.limits.MAX_SAMPLES", "twostage.limits.MAX_HORIZON",
            "twostage.limits.MAX_SCENARIOS", "twostage.limits.MAX_FORCE",
            "twostage.textfiles.MAX_CSV_ROWS", "twostage.textfiles.MAX_TEXT_BYTES",
            "twostage.export.c.MAX_CONSTRAINED_HORIZON",
            "twostage.export.c.QP_MAX_ITER"} <= set(checked)


def test_the_distribution_is_named_once_and_every_install_hint_names_it() -> None:
    """Issue 33's done-when: ``pip install 'NAME[extra]'`` names the right project in every
    message. The distribution's name in pyproject.toml is ``twostage._version.DISTRIBUTION``
    (PyPI's ``twostage`` is an unrelated package, so a hint saying ``twostage[fmi]``
    installs the wrong thing); every ``pip install '...[extra]'`` in the package's source,
    docs, notebooks and README names that distribution and an extra pyproject.toml has."""
    import re
    import tomllib
    from pathlib import Path

    from twostage._version import DISTRIBUTION, install_hint

    root = Path(__file__).resolve().parents[1]
    project = tomllib.loads((root / "pyproject.toml").read_text())["project"]
    assert project["name"] == DISTRIBUTION == "twostage-actuator"
    assert metadata.metadata(DISTRIBUTION)["Name"] == DISTRIBUTION  # what pip installed
    extras = set(project["optional-dependencies"])
    assert {"notebooks", "dask", "all", "control", "pandas", "mdf", "fmi", "sweep"} <= extras
    # `all` is every user extra (not the developers' test/dev/docs/bench)
    users = extras - {"test", "dev", "docs", "bench", "all"}
    wanted = {r for e in users for r in project["optional-dependencies"][e]}
    assert wanted <= set(project["optional-dependencies"]["all"])
    assert not any(r.startswith("dask") for r in project["optional-dependencies"]["sweep"])
    files = [*root.glob("src/twostage/**/*.py"), *root.glob("docs/**/*.md"),
             *root.glob("examples/*.ipynb"), root / "README.md"]
    hint = re.compile(r"pip install (?:-e )?'([A-Za-z0-9_.-]+)\[([a-z,]+)\]'")
    seen = 0
    for path in files:
        for name, group in hint.findall(path.read_text()):
            if name == ".":  # the README's install from a clone
                continue
            seen += 1
            assert name == DISTRIBUTION, f"{path.name}: pip install '{name}[{group}]'"
            assert set(group.split(",")) <= extras, f"{path.name}: extra {group!r}"
    assert seen >= 5  # the docstrings', docs' and notebook's hints exist
    # the messages built at run time use the one helper: the pandas, control, mdf (2),
    # sweep (2) and dask hints
    source = "".join(p.read_text() for p in root.glob("src/twostage/**/*.py"))
    assert source.count("install_hint(") >= 8
    assert install_hint("fmi") == "pip install 'twostage-actuator[fmi]'"
    assert "'twostage[" not in "".join(p.read_text() for p in files)
