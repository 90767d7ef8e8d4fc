"""The field machinery of every parameter section: a field's unit, accepted range and
one-line doc (:func:`_spec`), the checks every section runs on construction
(:class:`_Section`), and the Parameters section each class's docstring is given from
its fields (:func:`_document`)."""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Mapping
from dataclasses import field
from typing import Any, ClassVar

from ..errors import ParameterError, Range, check_range


def _spec(
    default: Any,
    unit: str,
    lo: float | None,
    hi: float | None,
    doc: str,
    *,
    lo_open: bool = False,
    hi_open: bool = False,
    choices: tuple[str, ...] | None = None,
) -> Any:
    """A dataclass field with its unit, accepted range and one-line doc."""
    meta = {"unit": unit, "lo": lo, "hi": hi, "lo_open": lo_open, "hi_open": hi_open,
            "doc": doc, "choices": choices,
            "range": Range(lo, hi, lo_open, hi_open, unit)}  # built once: checked often
    return field(default=default, metadata=meta)


def _range_text(meta: Mapping[str, Any]) -> str:
    if meta["choices"] is not None:
        return "one of " + ", ".join(repr(c) for c in meta["choices"])
    return str(meta["range"].text())


class _Section:
    """Validation shared by every parameter section (a frozen dataclass)."""

    section: ClassVar[str] = ""

    def __post_init__(self) -> None:
        checked = _CHECKED.get(type(self))
        if checked is None:  # the fields with a spec, once per class
            checked = _CHECKED[type(self)] = tuple(
                f for f in dataclasses.fields(self) if f.metadata)  # type: ignore[arg-type]
        for f in checked:
            _check_value(self.section, f, getattr(self, f.name))
        self._check_consistency()

    def _check_consistency(self) -> None:
        """Cross-field checks; overridden where a section has them."""


#: Each section class's fields that carry a spec (their values are checked).
_CHECKED: dict[type, tuple[dataclasses.Field[Any], ...]] = {}


def _check_value(section: str, f: dataclasses.Field[Any], value: Any) -> None:
    meta = f.metadata
    kind = f.type if isinstance(f.type, str) else f.type.__name__
    if kind == "float" and type(value) is float and value in meta["range"]:
        return  # the common case: a finite float in range (the checks below would pass)
    key = f"{section}.{f.name}"
    if kind == "bool":
        if not isinstance(value, bool):
            raise ParameterError(f"{key} = {value!r}: expected true or false")
        return
    if kind == "str":
        if value not in meta["choices"]:
            raise ParameterError(f"{key} = {value!r}: accepted {_range_text(meta)}")
        return
    if kind == "int":
        if isinstance(value, bool) or not isinstance(value, int):
            raise ParameterError(f"{key} = {value!r}: expected an integer in {_range_text(meta)}")
    elif isinstance(value, bool) or not isinstance(value, (int, float)):
        raise ParameterError(f"{key} = {value!r}: expected a number in {_range_text(meta)}")
    if isinstance(value, float) and not math.isfinite(value):
        raise ParameterError(f"{key} = {value!r}: expected a finite number in {_range_text(meta)}")
    check_range(key, value, meta["range"])


def _parameters_section(cls: type, where: str) -> str:
    """The numpydoc Parameters section of a section class, from its fields' specs (the one
    place each parameter's doc, unit and range are written)."""
    lines = ["", "", "    Parameters", "    ----------"]
    for f in dataclasses.fields(cls):
        kind = f.type if isinstance(f.type, str) else f.type.__name__
        if f.metadata:
            doc = f.metadata["doc"]
            accepted = "true or false" if kind == "bool" else _range_text(f.metadata)
            text = f"{doc[:1].upper()}{doc[1:]}; accepted {accepted}."
        else:
            text = f"The ``{where}{f.name}`` section."
        lines.append(f"    {f.name} : {kind}")
        lines.extend("        " + part for part in _wrap(text))
    return "\n".join(lines) + "\n    "


def _wrap(text: str, width: int = 80) -> list[str]:
    import textwrap

    return textwrap.wrap(text, width) or [""]


def _document(cls: type, where: str) -> None:
    """Append the generated Parameters section to ``cls``'s docstring (and its nested
    sections' to theirs), unless it has one."""
    doc = (cls.__doc__ or "").rstrip()
    if "\n    Parameters\n" not in doc:
        cls.__doc__ = doc + _parameters_section(cls, where)
    for f in dataclasses.fields(cls):
        nested = f.default_factory  # a nested section's class
        if not f.metadata and isinstance(nested, type) and dataclasses.is_dataclass(nested):
            _document(nested, f"{where}{f.name}.")
