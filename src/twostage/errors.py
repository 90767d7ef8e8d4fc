"""Exceptions raised by twostage, and the one range check that raises them.

Every error a user can cause derives from :class:`TwostageError`, so a script
can catch them all in one place; the CLI turns them into one-line messages.
An error about one parameter carries it (:attr:`TwostageError.parameter`, its
``value`` and the ``accepted`` :class:`Range`), so a front end that named the
parameter differently -- the CLI's ``--hold-s`` for ``hold_time`` -- can say it
in its own words without checking the value a second time.
"""

from __future__ import annotations

import math
import numbers
from dataclasses import dataclass
from typing import Any


@dataclass(frozen=True)
class Range:
    """An accepted interval of numbers, with its unit, as the messages print it.

    ``lo``/``hi`` None means unbounded; ``lo_open``/``hi_open`` exclude the bound;
    ``integer`` accepts integers only.
    """

    lo: float | None = None
    hi: float | None = None
    lo_open: bool = False
    hi_open: bool = False
    unit: str = ""
    integer: bool = False

    def __contains__(self, value: object) -> bool:
        kind = type(value)
        if kind is not float and kind is not int:  # the common cases first: ABCs are slow
            if isinstance(value, bool) or not isinstance(value, numbers.Real):
                return False
            kind = int if isinstance(value, numbers.Integral) else float
        if self.integer and kind is not int:
            return False
        try:
            v = float(value)  # type: ignore[arg-type]
        except OverflowError:  # an integer beyond any float: out of every range
            return False
        if not math.isfinite(v):
            return False
        if self.lo is not None and (v <= self.lo if self.lo_open else v < self.lo):
            return False
        return not (self.hi is not None and (v >= self.hi if self.hi_open else v > self.hi))

    def text(self, scale: float = 1.0, unit: str | None = None) -> str:
        """``"(0, inf) N"``; with ``scale`` the bounds in units of ``scale`` (SI per unit)."""
        def bound(v: float | None, inf: str) -> str:
            return inf if v is None else f"{v / scale:g}"

        left = "(" if self.lo_open or self.lo is None else "["
        right = ")" if self.hi_open or self.hi is None else "]"
        body = f"{left}{bound(self.lo, '-inf')}, {bound(self.hi, 'inf')}{right}"
        unit = self.unit if unit is None else unit
        kind = "integers in " if self.integer else ""
        return f"{kind}{body}" + (f" {unit}" if unit else "")


class TwostageError(Exception):
    """Base class of every error twostage raises on purpose.

    Attributes
    ----------
    parameter
        the parameter the error is about (``"hold_time"``, ``"load.gap"``), or None
    value
        the value it was given
    accepted
        the accepted :class:`Range`, when the value was out of one
    note
        the rest of the message after the range (an estimate, a hint)
    """

    parameter: str | None = None
    value: Any = None
    accepted: Range | None = None
    note: str = ""  #: What the message adds after the range (an estimate, a hint).


class ParameterError(TwostageError, ValueError):
    """A parameter is unknown, has the wrong type or unit, or is out of range.

    The message names the parameter (``section.key``), the value given and the
    accepted range or choices.
    """


class ScenarioError(TwostageError, ValueError):
    """A scenario or reference cannot be built from the given options."""


class DataError(TwostageError, ValueError):
    """An input data file (e.g. a reference CSV) is malformed."""


def shown(value: Any, most: int = 40) -> str:
    """``repr(value)``, shortened when long (a 400-digit integer, a long string)."""
    text = repr(value)
    if len(text) <= most:
        return text
    if isinstance(value, int) and not isinstance(value, bool):
        return f"a {len(str(abs(value)))}-digit integer"
    return text[:most - 3] + "..."


def check_int(name: str, value: Any, lo: int, hi: int | None = None) -> int:
    """An integer in [``lo``, ``hi``]; :class:`ParameterError` naming ``name`` otherwise."""
    if isinstance(value, bool) or not isinstance(value, int) or value < lo or \
            (hi is not None and value > hi):
        accepted = f">= {lo}" if hi is None else f"in [{lo}, {hi}]"
        raise ParameterError(f"{name} = {value!r}: expected an integer {accepted}")
    return value


def check_range(name: str, value: Any, accepted: Range,
                error: type[TwostageError] = ParameterError, *, note: str = "") -> Any:
    """``value`` if it is a number in ``accepted``; otherwise ``error``, naming all three.

    The message is ``"{name} = {value!r} is out of range: accepted {range}{note}"``;
    the exception carries ``parameter``, ``value`` and ``accepted``.
    """
    if value in accepted:
        return value
    exc = error(f"{name} = {shown(value)} is out of range: accepted {accepted.text()}{note}")
    exc.parameter, exc.value, exc.accepted, exc.note = name, value, accepted, note
    raise exc
