"""What every command shares: the one configuration loader, the one writer, and errors told
in the terms of the option that set the parameter."""

from __future__ import annotations

import argparse
import sys
from collections.abc import Callable, Mapping, Sequence
from pathlib import Path
from typing import Any

from ..errors import TwostageError
from ..params import RigParams, load_toml

#: Options that set a configuration key: destination -> dotted key.
RIG_OPTIONS = {"lam": "controller.lam", "horizon": "controller.horizon",
               "hysteresis": "hysteresis.model", "plant": "simulation.plant",
               "seed": "simulation.seed", "noise_N": "sensor.noise_std"}

#: A library parameter an option sets: parameter -> (destination, option strings, SI per
#: option unit, option unit), so that an error about it is told in the option's terms.
OPTION_OF: dict[str, tuple[tuple[str, tuple[str, ...], float, str], ...]] = {
    "controller.lam": (("lam", ("--lam",), 1.0, ""),),
    "lam": (("lam", ("--lam",), 1.0, ""),),
    "controller.horizon": (("horizon", ("--horizon",), 1.0, ""),),
    "horizon": (("horizon", ("--horizon",), 1.0, ""), ("horizons", ("--horizons",), 1.0, "")),
    "simulation.seed": (("seed", ("--seed",), 1.0, ""),),
    "sensor.noise_std": (("noise_N", ("--noise-N",), 1.0, "N"),),
    "duration": (("duration", ("--duration-s", "--duration"), 1.0, "s"),),
    "max_duration": (("duration", ("--duration-s", "--duration"), 1.0, "s"),),
    "freq": (("freq", ("--freq-hz", "--freq"), 1.0, "Hz"),),
    "t_step": (("t_step", ("--t-step-s", "--t-step"), 1.0, "s"),),
    "target_force": (("target_force_kN", ("--target-force-kN",), 1e3, "kN"),),
    "hold_time": (("hold_s", ("--hold-s",), 1.0, "s"),),
    "load.gap": (("gap_mm", ("--gap-mm",), 1e-3, "mm"),),
    "stiffness_scale": (("stiffness_scale", ("--stiffness-scale",), 1.0, ""),),
    "settling_time": (("settling_ms", ("--settling-ms",), 1e-3, "ms"),),
    "overshoot_pct": (("overshoot_pct", ("--overshoot-pct",), 1.0, "%"),),
    "workers": (("workers", ("--workers",), 1.0, ""),),
}


class OptionError(TwostageError):
    """An option given where it cannot act, or missing where it must be given."""


def typed(flags: Sequence[str], argv: Sequence[str]) -> str | None:
    """The option string of ``flags`` the user typed in ``argv``, or None."""
    for flag in flags:
        if any(a == flag or a.startswith(flag + "=") for a in argv):
            return flag
    return None


def in_option_terms(exc: TwostageError, args: argparse.Namespace, argv: Sequence[str]) -> str:
    """The message of ``exc``, told in the terms of the option that set its parameter (when
    the user gave that option; otherwise the library's own message)."""
    if exc.accepted is None:
        return str(exc)
    for dest, flags, scale, unit in OPTION_OF.get(exc.parameter or "", ()):
        flag = typed(flags, argv)
        value = getattr(args, dest, None)
        if flag is None or value is None:
            continue
        if isinstance(value, list):  # --horizons N ...: the one that failed
            value = exc.value
        note = f" ({exc.parameter})" if "." in (exc.parameter or "") else ""
        return (f"{flag} = {value!r} is out of range: accepted "
                f"{exc.accepted.text(scale, unit)}{note}")
    return str(exc)


# --- the one configuration loader and the one writer ---------------------------------
def load_rig(args: argparse.Namespace) -> RigParams:
    """The rig of ``--config`` (the defaults without one) with the options' overrides."""
    path = getattr(args, "config", None)
    try:
        rig = load_toml(path) if path else RigParams()
    except TwostageError as exc:
        exc.parameter = None  # an error in the file: about the file, never an option
        raise
    overrides: dict[str, Any] = {key: getattr(args, dest) for dest, key in RIG_OPTIONS.items()
                                 if getattr(args, dest, None) is not None}
    if getattr(args, "no_amplifier_limit", False):
        overrides["amplifier.enabled"] = False
    return rig.replace_dotted(overrides) if overrides else rig


def write_files(out: str | Path, files: Mapping[str, bytes | str], *, last: str | None = None
                ) -> None:
    """Write ``files`` (relative path -> content) into ``out``, each atomically; ``last``
    is written last, so that its presence means the rest is complete."""
    from .. import io

    for name in sorted(files, key=lambda n: n == last):
        data = files[name]
        io.atomic_write_bytes(Path(out) / name, data.encode("utf-8") if isinstance(data, str)
                              else data)


def say_to_stderr(prefix: str = "") -> Callable[[str], None]:
    """A progress callback: each line to stderr, after ``prefix``, at once."""
    def say(text: str) -> None:
        print(f"{prefix}{text}", file=sys.stderr, flush=True)
    return say
