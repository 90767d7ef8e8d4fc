"""What the simulated truth may be, apart from the nominal rig the controllers are built for.

A *true rig* is the nominal rig with overrides: ``--true-config FILE.toml`` (any subset of
``twostage params``' keys) or ``--true-preset NAME``. The controllers, the state estimate
and the supervisor are always designed from the nominal rig (``--config``); the true rig
only decides what is simulated -- plant, sensor chain, timing, temperature, wear.

:data:`TRUE_PRESETS` ``realistic`` is the bench the realism issue asks the paper's checks
to survive: one sample of I/O delay (the conservative case of a dSPACE-class rig at 1 kHz,
``../shared/RIG.md``), a 500 Hz load cell (strain-gauge cells with their amplifiers are
band-limited to a few hundred Hz to ~1 kHz), a 16-bit ADC over +-20 kN, logarithmic creep
of 1.5 % per decade (the middle of the 1-2 % stack makers quote), and the stiffening
contact law of the pad in the force phase instead of the linear pad of eq. (3).
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

from .errors import ParameterError
from .params import RigParams
from .textfiles import parse_toml, read_text

#: Named true-rig overrides (dotted keys); see the module docstring for their sources.
TRUE_PRESETS: dict[str, dict[str, Any]] = {
    "realistic": {
        "timing.io_delay": 1.0,
        "sensor.bandwidth": 500.0,
        "sensor.adc_bits": 16,
        "sensor.adc_range": 20e3,
        "hysteresis.creep.gamma": 0.015,
        "load.force_law": "contact",
    },
}


def flatten(data: dict[str, Any], prefix: str = "") -> dict[str, Any]:
    """A nested table as dotted keys (``{"piezo": {"wn": 1}}`` -> ``{"piezo.wn": 1}``)."""
    out: dict[str, Any] = {}
    for key, value in data.items():
        dotted = f"{prefix}{key}"
        if isinstance(value, dict):
            out.update(flatten(value, dotted + "."))
        else:
            out[dotted] = value
    return out


def load_overrides(path: str | Path) -> dict[str, Any]:
    """The dotted overrides of a true-rig file (a partial ``twostage params`` file)."""
    path = Path(path)
    data = parse_toml(read_text(path, ParameterError), str(path), ParameterError)
    return flatten(data)


def true_rig(nominal: RigParams, overrides: dict[str, Any]) -> RigParams:
    """``nominal`` with ``overrides`` (dotted keys, units allowed as in a config file)."""
    try:
        return nominal.replace_dotted(overrides)
    except ParameterError as exc:
        raise ParameterError(f"the true rig: {exc}") from None


def preset_overrides(name: str) -> dict[str, Any]:
    """The overrides of a named true-rig preset; ParameterError naming the accepted ones."""
    if name not in TRUE_PRESETS:
        raise ParameterError(f"true-rig preset {name!r}: accepted " + ", ".join(TRUE_PRESETS))
    return dict(TRUE_PRESETS[name])


def differences(nominal: RigParams, truth: RigParams) -> dict[str, tuple[Any, Any]]:
    """Dotted key -> (nominal value, true value) for every parameter that differs."""
    from .params import to_dict

    a, b = flatten(to_dict(nominal)), flatten(to_dict(truth))
    return {k: (a[k], b[k]) for k in a if a[k] != b[k]}
