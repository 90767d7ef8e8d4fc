"""Sphinx configuration of the API reference (``sphinx-build -W -b html docs/api OUT``).

numpydoc renders the docstrings and validates every documented object against
:data:`numpydoc_validation_checks`; with ``-W`` (``.ci/run``) a docstring that fails one is
an error, so the reference cannot drift from the code.
"""

from __future__ import annotations

import twostage

project = "twostage"
author = "the twostage developers"
copyright = "2026, " + author  # noqa: A001  (Sphinx's name)
release = version = twostage.__version__

extensions = ["sphinx.ext.autodoc", "numpydoc"]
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
html_theme = "alabaster"
html_title = f"twostage {release} API reference"
exclude_patterns = ["_build"]
nitpicky = False
