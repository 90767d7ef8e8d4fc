"""How complete the public docstrings are: objects without a ``Returns`` section although
they return something (numpydoc's RT01) and parameters without a type (PR04), over every
public function, class and method of the package (``python scripts/docstring_coverage.py``;
the ``docs`` extra). The API reference's -W build checks a smaller set
(``docs/conf.py``'s ``numpydoc_validation_checks``); this prints the rest of the debt.
"""

from __future__ import annotations

import importlib
import inspect
import pkgutil


def public_objects() -> list[str]:
    """The dotted names of every public function, class and method of twostage."""
    import twostage

    names: list[str] = []
    for info in pkgutil.walk_packages(twostage.__path__, "twostage."):
        module = importlib.import_module(info.name)
        for name, obj in vars(module).items():
            if name.startswith("_") or getattr(obj, "__module__", None) != module.__name__:
                continue
            if inspect.isfunction(obj) or inspect.isclass(obj):
                names.append(f"{module.__name__}.{name}")
            if inspect.isclass(obj):
                names += [f"{module.__name__}.{name}.{m}" for m, f in vars(obj).items()
                          if not m.startswith("_") and inspect.isfunction(f)]
    return names


def main() -> None:
    from numpydoc.validate import validate

    total = no_returns = untyped = 0
    for name in public_objects():
        try:
            codes = [code for code, _ in validate(name)["errors"]]
        except StopIteration:  # numpydoc cannot find a generated method's source line
            continue
        total += 1
        no_returns += "RT01" in codes
        untyped += codes.count("PR04")
    print(f"{total} public objects: {no_returns} return something without a Returns section "
          f"({100 * no_returns / total:.0f} %); {untyped} parameters have no type")


if __name__ == "__main__":
    main()
