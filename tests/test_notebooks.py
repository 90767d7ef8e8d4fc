"""Every notebook in examples/ runs from top to bottom (from the repository's root, as a
user opens them), so none can rot; each asserts its own claims in its cells."""

from __future__ import annotations

from pathlib import Path

import pytest

EXAMPLES = Path(__file__).resolve().parents[1] / "examples"
#: quickstart.ipynb is executed, and its outputs checked, by tests/test_plotting.py.
NOTEBOOKS = sorted(p.name for p in EXAMPLES.glob("*.ipynb") if p.name != "quickstart.ipynb")


def test_the_examples_are_there() -> None:
    assert NOTEBOOKS == ["compare_your_controller.ipynb", "design_your_rig.ipynb",
                         "identify_from_a_log.ipynb", "reproduce.ipynb", "robustness.ipynb"]


@pytest.mark.parametrize("name", NOTEBOOKS)
@pytest.mark.heavy
def test_notebook_runs(name: str) -> None:
    import nbclient  # the test extra: nbclient, nbformat, ipykernel
    import nbformat

    nb = nbformat.read(EXAMPLES / name, as_version=4)
    client = nbclient.NotebookClient(nb, timeout=300, kernel_name="python3",
                                     resources={"metadata": {"path": str(EXAMPLES.parent)}})
    client.execute()  # raises CellExecutionError, with the cell and its traceback
    code = [c for c in nb.cells if c.cell_type == "code"]
    assert all(c.execution_count for c in code)
    errors = [o for c in code for o in c.outputs if o.get("output_type") == "error"]
    assert errors == []
