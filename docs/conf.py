"""Sphinx configuration of the documentation site (``sphinx-build -W -b html docs OUT``).

The site holds the guides (``docs/*.md``, MyST Markdown), the example notebooks
(``examples/*.ipynb``, executed by myst-nb at build time, so a notebook that no longer runs
fails the build) and the API reference (``docs/api``, numpydoc). numpydoc validates every
documented object against :data:`numpydoc_validation_checks`; with ``-W`` (``.ci/run``) a
docstring that fails one, a broken cross-reference or a notebook cell that raises is an
error, so the site cannot drift from the code.
"""

from __future__ import annotations

import os
import shutil
from pathlib import Path

import twostage

HERE = Path(__file__).resolve().parent
ROOT = HERE.parent

project = "twostage"
author = "the twostage developers"
copyright = "2026, " + author  # noqa: A001  (Sphinx's name)
release = version = twostage.__version__

extensions = ["myst_nb", "sphinx.ext.autodoc", "sphinx.ext.intersphinx", "numpydoc"]
source_suffix = {".rst": "restructuredtext", ".md": "myst-nb", ".ipynb": "myst-nb"}
root_doc = "index"
exclude_patterns = ["_build", "_inventories", "**.ipynb_checkpoints"]

# --- the notebooks: examples/ is their home (the tests run them there); the site builds a
# copy in docs/notebooks (git-ignored) and executes it, with the repository's root on the
# kernel's path so `from examples.my_controller import ...` works as from a clone
_NOTEBOOKS = HERE / "notebooks"
_NOTEBOOKS.mkdir(exist_ok=True)
for _nb in sorted((ROOT / "examples").glob("*.ipynb")):
    _dest = _NOTEBOOKS / _nb.name
    if not _dest.exists() or _dest.read_bytes() != _nb.read_bytes():
        shutil.copyfile(_nb, _dest)
os.environ["PYTHONPATH"] = os.pathsep.join(
    [str(ROOT), *filter(None, [os.environ.get("PYTHONPATH")])])
os.environ.setdefault("MPLBACKEND", "Agg")
nb_execution_mode = "force"  # every build runs them: the site shows this version's outputs
nb_execution_timeout = 600
nb_execution_raise_on_error = True  # a cell that raises fails the build
nb_execution_show_tb = True
nb_merge_streams = True

# --- MyST: the guides are plain Markdown (GitHub renders them too)
myst_enable_extensions = ["dollarmath", "colon_fence", "deflist"]
myst_heading_anchors = 3
suppress_warnings = ["myst.header"]  # a guide may start at ## under a page title

# --- the API reference
autodoc_member_order = "bysource"
autodoc_typehints = "none"  # the docstrings give the types; signatures stay readable
autodoc_default_options = {"members": True, "undoc-members": False, "show-inheritance": False}
numpydoc_show_class_members = False  # autodoc lists the members
numpydoc_class_members_toctree = False
numpydoc_xref_param_type = False
#: The checks every documented object passes (numpydoc.validate codes): a docstring,
#: every parameter documented and none that does not exist, each with a description,
#: known sections in the standard order, and a one-line summary ending with a period.
numpydoc_validation_checks = {"GL08", "PR01", "PR02", "PR07", "GL06", "GL07", "SS03"}
#: A typing.Protocol has no constructor of its own (numpydoc sees ``*args, **kwargs``):
#: its members are what it documents.
numpydoc_validation_exclude = {r"^twostage\.Controller$"}

# --- links to the libraries the API speaks (numpy arrays, scipy and python-control systems).
# The build must not depend on the network (CI's machine reaches PyPI only, and a build
# should give the same site offline), so each library's inventory is first read from a
# local file of the objects these pages link to, written below from :data:`_LINKED` in
# Sphinx's inventory format; online, the library's full inventory is the fallback.
_LINKED = {
    "numpy": ("https://numpy.org/doc/stable", "NumPy", {
        "numpy.ndarray": ("py:class", "reference/generated/numpy.ndarray.html"),
        "numpy.random.Generator": ("py:class",
                                   "reference/random/generator.html#numpy.random.Generator"),
    }),
    "scipy": ("https://docs.scipy.org/doc/scipy", "SciPy", {
        "scipy.signal": ("py:module", "reference/signal.html#module-scipy.signal"),
        "scipy.signal.StateSpace": ("py:class",
                                    "reference/generated/scipy.signal.StateSpace.html"),
        "scipy.signal.cont2discrete": (
            "py:function", "reference/generated/scipy.signal.cont2discrete.html"),
        "scipy.linalg.expm": ("py:function", "reference/generated/scipy.linalg.expm.html"),
    }),
    "control": ("https://python-control.readthedocs.io/en/stable", "python-control", {
        "control.StateSpace": ("py:class", "generated/control.StateSpace.html"),
        "control.margin": ("py:function", "generated/control.margin.html"),
    }),
    "matplotlib": ("https://matplotlib.org/stable", "Matplotlib", {
        "matplotlib.figure.Figure": ("py:class", "api/_as_gen/matplotlib.figure.Figure.html"),
        "matplotlib.axes.Axes": ("py:class", "api/_as_gen/matplotlib.axes.Axes.html"),
        "matplotlib.pyplot": ("py:module", "api/pyplot_summary.html#module-matplotlib.pyplot"),
    }),
    "pandas": ("https://pandas.pydata.org/docs", "pandas", {
        "pandas.DataFrame": ("py:class", "reference/api/pandas.DataFrame.html"),
        "pandas.CategoricalDtype": ("py:class", "reference/api/pandas.CategoricalDtype.html"),
    }),
}


def _write_inventory(path: Path, project: str, objects: dict[str, tuple[str, str]]) -> None:
    import zlib

    head = (f"# Sphinx inventory version 2\n# Project: {project}\n# Version: \n"
            "# The remainder of this file is compressed using zlib.\n")
    body = "".join(f"{name} {role} 1 {uri} -\n" for name, (role, uri) in objects.items())
    data = head.encode() + zlib.compress(body.encode())
    if not path.exists() or path.read_bytes() != data:
        path.write_bytes(data)


_INVENTORIES = HERE / "_inventories"
_INVENTORIES.mkdir(exist_ok=True)
intersphinx_mapping = {}
for _key, (_url, _project, _objects) in _LINKED.items():
    _write_inventory(_INVENTORIES / f"{_key}.inv", _project, _objects)
    intersphinx_mapping[_key] = (_url, (str(_INVENTORIES / f"{_key}.inv"), None))

html_theme = "furo"
html_title = f"twostage {release}"
html_static_path: list[str] = []
nitpicky = False
