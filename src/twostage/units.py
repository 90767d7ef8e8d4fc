"""Units accepted in configuration files.

Inside twostage every quantity is SI (N, m, s, V, A, F). A configuration value
may be a bare number, read in the SI unit of its key, or a string ``"value
unit"`` such as ``"1.25 kN"`` or ``"105 um"``; the unit must belong to the
key's dimension, so ``preload = "1.25 mm"`` is rejected.
"""

from __future__ import annotations

import math
import re

#: For each SI unit (the dimension of a key), the accepted spellings and their
#: factor to SI.
UNITS: dict[str, dict[str, float]] = {
    "N": {"N": 1.0, "kN": 1e3},
    "m": {"m": 1.0, "mm": 1e-3, "um": 1e-6, "µm": 1e-6},
    "s": {"s": 1.0, "ms": 1e-3, "us": 1e-6, "µs": 1e-6},
    "V": {"V": 1.0, "kV": 1e3},
    "A": {"A": 1.0, "mA": 1e-3},
    "F": {"F": 1.0, "uF": 1e-6, "µF": 1e-6, "nF": 1e-9},
    "N/m": {"N/m": 1.0, "N/um": 1e6, "N/µm": 1e6, "kN/mm": 1e6},
    "rad/s": {"rad/s": 1.0},
    "m/(V s^2)": {"m/(V s^2)": 1.0},
    "1/V": {"1/V": 1.0},
    "V/s": {"V/s": 1.0, "kV/s": 1e3, "V/ms": 1e3},
    "Hz": {"Hz": 1.0, "kHz": 1e3},
    "Ohm": {"Ohm": 1.0, "mOhm": 1e-3},
    "H": {"H": 1.0, "mH": 1e-3, "uH": 1e-6, "µH": 1e-6},
    "rad": {"rad": 1.0, "deg": math.pi / 180.0},
    "N m/A": {"N m/A": 1.0, "mN m/A": 1e-3},
    "kg m^2": {"kg m^2": 1.0, "g cm^2": 1e-7},
    "N m s": {"N m s": 1.0},
    "N/m^3": {"N/m^3": 1.0},
    "N/s": {"N/s": 1.0, "kN/s": 1e3, "N/ms": 1e3},
    "degC": {"degC": 1.0},
    "1/K": {"1/K": 1.0},
    "K/W": {"K/W": 1.0},
    "s/V": {"s/V": 1.0},
    "samples": {"samples": 1.0},
}

_QUANTITY = re.compile(r"^\s*([-+]?(?:\d+\.?\d*|\.\d+)(?:[eE][-+]?\d+)?)\s*(\S.*?)?\s*$")


def parse_quantity(text: str, si_unit: str) -> tuple[float, str] | None:
    """Parse ``"value unit"`` into an SI value.

    Parameters
    ----------
    text : str
        The configuration string, e.g. ``"1.25 kN"``.
    si_unit : str
        The SI unit of the key (a key of :data:`UNITS`).

    Returns
    -------
    (value, unit) or None
        The value converted to SI and the unit as written, or ``None`` when
        the string is not a number followed by an accepted unit.
    """
    match = _QUANTITY.match(text)
    if match is None:
        return None
    number, unit = match.group(1), match.group(2) or si_unit
    factor = UNITS.get(si_unit, {si_unit: 1.0}).get(unit)
    if factor is None:
        return None
    value = float(number) * factor
    if not math.isfinite(value):
        return None
    return value, unit


def accepted_units(si_unit: str) -> str:
    """The spellings accepted for a dimension, for error messages."""
    return ", ".join(UNITS.get(si_unit, {si_unit: 1.0}))
