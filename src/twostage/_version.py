"""The package version and the distribution's name, in one place (pyproject.toml reads the
version from here; ``tests/test_packaging.py`` checks the name against pyproject.toml).

The distribution is ``twostage-actuator`` on the package index (PyPI's ``twostage`` is an
unrelated 2017 number-theory package); the import name stays ``twostage``, as
``scikit-learn`` imports as ``sklearn``: every user script and entry point says
``import twostage`` and the ``twostage`` command, and renaming them would break each of
them for a clash that exists only on the index.
"""

__version__ = "0.11.0"

#: The name to ``pip install`` (the import name is ``twostage``).
DISTRIBUTION = "twostage-actuator"


def install_hint(extra: str) -> str:
    """The command that installs ``extra`` of this distribution, as messages print it:
    ``pip install 'twostage-actuator[fmi]'``.

    Parameters
    ----------
    extra : str
        The optional-dependency group (``pyproject.toml``'s ``[project.optional-dependencies]``).

    Returns
    -------
    str
        The one-line command.
    """
    return f"pip install '{DISTRIBUTION}[{extra}]'"
