"""What every controller's ``step`` checks before it touches its memory.

:func:`checked_step_inputs` refuses, with the package's errors, a state that is not two
numbers, a preview that is not ``horizon`` numbers (``None``, strings, 2-D arrays, a wrong
length), and non-finite values -- before the controller's memory changes, so the next
valid step is unaffected. It is cheap: a few additions, no array conversion.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from ..errors import ParameterError, Range, TwostageError, check_range, shown


class NonFiniteInput(TwostageError, ValueError):
    """A controller was given a NaN or infinite measurement or reference (or values so
    large that the move overflows)."""


def check_limits(u_min: float, u_max: float) -> None:
    """Finite saturation limits [V] with ``u_min < u_max``; :class:`ParameterError` otherwise."""
    for name, value in (("u_min", u_min), ("u_max", u_max)):
        check_range(name, value, Range(None, None, unit="V"), note=" (a finite voltage)")
    if not u_min < u_max:
        raise ParameterError(f"u_min = {u_min!r} must be below u_max = {u_max!r}")


def checked_step_inputs(owner: str, x_meas: Any, r_preview: Any, horizon: int
                        ) -> tuple[float, float]:
    """``(x, x')`` of ``x_meas``, after checking both inputs of ``owner.step``.

    Raises :class:`ParameterError` for the wrong kind or length and
    :class:`NonFiniteInput` for NaN or infinite values; the caller's memory is untouched.
    """
    try:
        if len(x_meas) != 2 or len(r_preview) != horizon:
            raise ValueError
        xs, rs = _plain(x_meas), _plain(r_preview)
        x0, x1 = xs[0] + 0.0, xs[1] + 0.0  # numbers, or a TypeError
        total = x0 + x1 + sum(rs)
    except (TypeError, ValueError, IndexError, KeyError):
        raise ParameterError(
            f"{owner}.step: x_meas = {shown(x_meas)}, r_preview = {shown(r_preview)}: expected "
            f"the state [x, x'] (2 numbers) and the reference for the next horizon = {horizon} "
            "samples (numbers)") from None
    if not isinstance(total, float):  # arrays of arrays, or other number-like objects
        raise ParameterError(f"{owner}.step: x_meas and r_preview must hold plain numbers, "
                             f"got {type(total).__name__}")
    if total - total != 0.0:
        raise NonFiniteInput(f"{owner}.step got a non-finite input (x_meas = {shown(x_meas)}, "
                             "or a reference); state unchanged")
    return float(x0), float(x1)


def _plain(values: Any) -> Any:
    """An array as a list of Python numbers (summing those is 4x faster than numpy's
    scalars); anything else as it is."""
    return values.tolist() if isinstance(values, np.ndarray) else values


def as_floats(values: Any) -> list[float]:
    """A checked preview as a list of floats."""
    if isinstance(values, np.ndarray) and values.dtype.kind == "f":
        return values.tolist()  # type: ignore[no-any-return]
    return [float(v) for v in values]
