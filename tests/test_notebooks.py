"""The documentation site (issue 33, point 5) and every notebook in examples/.

The site is built as ``.ci/run`` and a user build it, ``sphinx-build -W -b html docs OUT``:
myst-nb executes each notebook of examples/ (from a copy, with the repository's root on the
kernel's path, as a user opens them from a clone), so a cell that raises -- each notebook
asserts its own claims in its cells -- or any warning (a broken cross-reference, a
docstring numpydoc refuses) fails the build. The test then reads the built pages: the
guides, the executed notebooks with their outputs, and the API reference are all in it.
"""

from __future__ import annotations

import re
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
EXAMPLES = ROOT / "examples"
#: quickstart.ipynb is also executed, and its outputs checked, by tests/test_plotting.py.
NOTEBOOKS = sorted(p.stem for p in EXAMPLES.glob("*.ipynb"))


def test_the_examples_are_there() -> None:
    assert NOTEBOOKS == ["compare_your_controller", "design_your_rig", "identify_from_a_log",
                         "quickstart", "reproduce", "robustness"]


def test_every_guide_is_in_the_site() -> None:
    """Each ``docs/*.md`` guide is in a toctree of the front page (a guide left out would
    build as an orphan and -W would fail only on the warning, not say which)."""
    index = (ROOT / "docs" / "index.md").read_text()
    listed = set(re.findall(r"^([a-z_/-]+)$", index, flags=re.M))
    guides = {p.stem for p in (ROOT / "docs").glob("*.md")} - {"index"}
    assert guides <= listed, sorted(guides - listed)
    assert {f"notebooks/{n}" for n in NOTEBOOKS} <= listed
    assert "api/index" in listed


@pytest.mark.heavy
def test_the_site_builds_with_the_guides_the_executed_notebooks_and_the_api(
        tmp_path: Path) -> None:
    pytest.importorskip("myst_nb")  # the docs extra (in the test extra too)
    out = tmp_path / "site"
    proc = subprocess.run([sys.executable, "-m", "sphinx", "-W", "--keep-going", "-q", "-b",
                           "html", str(ROOT / "docs"), str(out)],
                          capture_output=True, text=True, timeout=900, cwd=ROOT)
    warnings = [line for line in proc.stderr.splitlines()
                if "WARNING" in line and "IPKernelApp" not in line or "ERROR" in line]
    assert proc.returncode == 0 and not warnings, proc.stderr[-4000:]
    front = (out / "index.html").read_text()
    assert "Control for two-stage hybrid actuators" in front
    for guide in ("model", "controllers", "engagement", "sweep-spec", "uncertainty-set",
                  "units", "fmi"):
        assert (out / f"{guide}.html").exists(), guide
        assert f'href="{guide}.html"' in front, guide
    for name in NOTEBOOKS:
        page = (out / "notebooks" / f"{name}.html").read_text()
        # executed: a cell's output is on the page (text or a figure)
        assert 'class="cell_output' in page, name
        assert "Traceback" not in page, name
    assert (out / "api" / "index.html").exists()
    # intersphinx: a scipy or python-control class in a docstring links to its own docs
    pages = "".join(p.read_text() for p in (out / "api").glob("*.html"))
    assert "python-control.readthedocs.io/en/stable/generated/control.StateSpace.html" in pages
    assert "docs.scipy.org/doc/scipy/reference/generated/scipy.signal.StateSpace.html" in pages
