"""What every controller's ``step`` checks before it touches its memory.

:func:`checked_step_inputs` refuses, with the package's errors, a state that is not two
numbers, a preview that is not ``horizon`` numbers (``None``, strings, 2-D arrays, a wrong
length), and non-finite or absurdly large values (adding up beyond :data:`INPUT_MAX`) --
before the controller's memory changes, so the next valid step is unaffected. It is
cheap: a few additions, no numpy call beyond ``tolist``.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from ..errors import ParameterError, Range, TwostageError, check_range, shown

_ndarray = np.ndarray

#: The most a step's inputs' magnitudes may add up to (the state in m and m/s, the
#: references in N): far beyond any stack or force (a force is at most 1e6 N), far below
#: where the law's sums overflow -- a state of 1e308 used to leave a NaN in the
#: controllers' memory. The exported C's ``TSMPC_INPUT_MAX``.
INPUT_MAX = 1e12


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
                        ) -> tuple[float, float, list[float]]:
    """``(x, x', r)``: ``x_meas`` as two floats and ``r_preview`` as a list of its numbers
    (Python floats for a float array), after checking both inputs of ``owner.step``.

    Raises :class:`ParameterError` for the wrong kind or length and
    :class:`NonFiniteInput` for NaN or infinite values; the caller's memory is untouched.
    """
    try:
        # arrays as lists of Python numbers: summing those is 4x faster than numpy scalars
        xs = x_meas.tolist() if type(x_meas) is _ndarray else x_meas
        rs = r_preview.tolist() if type(r_preview) is _ndarray else r_preview
        if len(xs) != 2 or len(rs) != horizon:
            raise ValueError
        x0, x1 = xs[0] + 0.0, xs[1] + 0.0  # numbers, or a TypeError
        total = abs(x0) + abs(x1) + sum(map(abs, rs))
    except OverflowError:  # an integer beyond any float
        total = float("inf")
    except (TypeError, ValueError, IndexError, KeyError):
        raise ParameterError(
            f"{owner}.step: x_meas = {shown(x_meas)}, r_preview = {shown(r_preview)}: expected "
            f"the state [x, x'] (2 numbers) and the reference for the next horizon = {horizon} "
            "samples (numbers)") from None
    if not isinstance(total, float):  # arrays of arrays, or other number-like objects
        raise ParameterError(f"{owner}.step: x_meas and r_preview must hold plain numbers, "
                             f"got {type(total).__name__}")
    if not total <= INPUT_MAX:  # NaN, infinite, or so large that the law's sums overflow
        raise NonFiniteInput(f"{owner}.step got a non-finite input, or one beyond "
                             f"{INPUT_MAX:g} in magnitude (x_meas = {shown(x_meas)}, or a "
                             "reference); state unchanged")
    return float(x0), float(x1), rs if type(rs) is list else list(rs)
