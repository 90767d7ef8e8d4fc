"""What every command shares: the one configuration loader, the one writer, and errors told
in the terms of the option that set the parameter."""

from __future__ import annotations

import argparse
import os
import sys
from collections.abc import Callable, Mapping, Sequence
from pathlib import Path
from typing import Any

from ..errors import ParameterError, TwostageError
from ..params import RigParams, from_dict, inert_notes, to_dict
from ..textfiles import parse_toml, read_text

#: Options that set a configuration key: destination -> dotted key.
RIG_OPTIONS = {"lam": "controller.lam", "horizon": "controller.horizon",
               "hysteresis": "hysteresis.model", "plant": "simulation.plant",
               "seed": "simulation.seed", "noise_N": "sensor.noise_std",
               "io_delay": "timing.io_delay"}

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
    "timing.io_delay": (("io_delay", ("--io-delay",), 1.0, "samples"),),
    "io_delay": (("io_delay", ("--io-delay",), 1.0, "samples"),),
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
        default = ""
        if flag is None:  # not given: the option's default, which the user may not know
            value = getattr(args, "defaults_used", {}).get(dest)
            flag, default = flags[0], " (its default)"
        if value is None:
            continue
        if isinstance(value, list):  # --horizons N ...: the one that failed
            value = exc.value
        name = f" ({exc.parameter})" if "." in (exc.parameter or "") else ""
        return (f"{flag} = {value!r}{default} is out of range: accepted "
                f"{exc.accepted.text(scale, unit)}{name}{exc.note}")
    return str(exc)


# --- the one configuration loader and the one writer ---------------------------------
def load_rig(args: argparse.Namespace) -> RigParams:
    """The rig of ``--preset`` (the defaults, the clutch, without one), then ``--config``'s
    keys over it, then the options' overrides."""
    from ..presets import flatten, rig_from_preset

    path = getattr(args, "config", None)
    preset = getattr(args, "preset", None)
    data: dict[str, Any] = {}
    text = ""
    base = rig_from_preset(preset)
    try:
        if path:  # read and parsed once: the rig, and the keys the file sets
            text = read_text(Path(path), ParameterError)
            data = parse_toml(text, str(path), ParameterError)
        rig = base.replace_dotted(flatten(data)) if preset and data else \
            base if preset else from_dict(data)
    except TwostageError as exc:
        exc.parameter = None  # an error in the file: about the file, never an option
        if preset and path:
            raise ParameterError(f"{path} over --preset {preset}: {exc}") from None
        raise
    overrides: dict[str, Any] = {key: getattr(args, dest) for dest, key in RIG_OPTIONS.items()
                                 if getattr(args, dest, None) is not None}
    if getattr(args, "no_amplifier_limit", False):
        overrides["amplifier.enabled"] = False
    rig = rig.replace_dotted(overrides) if overrides else rig
    if data and not written_by_twostage(text):
        # a key at the value it has anyway changes nothing; a whole set the tool wrote
        # ('params', 'identify', 'size') holds its preset's inert keys on purpose
        defaults = flatten(to_dict(base))
        given = {k: v for k, v in flatten(data).items() if defaults.get(k, v) != v
                 or isinstance(v, str)}
        for note in inert_notes(rig, given):
            print(f"twostage: warning: {note}", file=sys.stderr)
    return rig


#: The comment line every whole parameter set the tool writes carries (:func:`dumps_toml`).
WHOLE_SET_MARK = "# twostage rig parameters."


def written_by_twostage(text: str) -> bool:
    """Whether a config's text is a whole parameter set the tool wrote (``twostage params``,
    ``identify``'s rig.toml, ``size``'s design-<k>.toml): its mark in the first five lines.

    Parameters
    ----------
    text : str
        The file's text.
    """
    return any(line.startswith(WHOLE_SET_MARK) for line in text.splitlines()[:5])


def load_true_rig(args: argparse.Namespace, nominal: RigParams) -> tuple[RigParams,
                                                                         dict[str, Any]]:
    """The simulated truth: ``nominal`` with ``--true-preset`` and then ``--true-config``
    applied (neither: the nominal rig itself), and the overrides applied."""
    from ..presets import load_overrides, preset_overrides, true_rig

    overrides: dict[str, Any] = {}
    if getattr(args, "true_preset", None):
        overrides.update(preset_overrides(args.true_preset))
    path = getattr(args, "true_config", None)
    if path:
        try:
            overrides.update(load_overrides(path))
        except TwostageError as exc:
            exc.parameter = None
            raise
    if not overrides:
        return nominal, {}
    try:
        return true_rig(nominal, overrides), overrides
    except TwostageError as exc:
        exc.parameter = None
        raise ParameterError(f"--true-config/--true-preset: {exc}") from None


#: Destinations that name files the command reads, and those it writes.
INPUTS = ("config", "true_config", "reference", "step", "sine", "spec", "set")
OUTPUT_FILES = ("csv", "json", "plot", "mat")
OUTPUT_FOLDERS = ("out", "report")


def _paths(args: argparse.Namespace, dests: Sequence[str]) -> list[tuple[str, str]]:
    """(option, path) of every given ``dests`` (list-valued ones, each)."""
    found = []
    for dest in dests:
        value = getattr(args, dest, None)
        for item in value if isinstance(value, list) else [value]:
            if item is not None:
                flag = f"--{dest}" if dest != "spec" else "SPEC"
                if "\x00" in str(item) or not str(item):
                    raise OptionError(f"{flag} {str(item)!r}: not a file name (empty, or with "
                                      "a NUL byte)")
                found.append((flag, str(item)))
    return found


def _same(a: str, b: str) -> bool:
    if a == "-" or b == "-":
        return a == b
    pa, pb = Path(a), Path(b)
    if pa.exists() and pb.exists():
        return os.path.samefile(pa, pb)
    return pa.resolve() == pb.resolve()


def input_paths(args: argparse.Namespace) -> list[Path]:
    """The files the command reads (never to be written)."""
    return [Path(p) for _, p in _paths(args, INPUTS) if p != "-"]


def check_outputs(args: argparse.Namespace) -> None:
    """Refuse, before any work, an output that is an input or another output.

    A folder output that is an input file is refused too (``identify --step s.csv --out
    s.csv``); files written inside an output folder are checked as they are written
    (:func:`write_files`).
    """
    inputs = _paths(args, INPUTS)
    files = _paths(args, OUTPUT_FILES)
    folders = _paths(args, OUTPUT_FOLDERS)
    if getattr(args, "command", "") == "identify" and str(args.out).endswith(".toml"):
        files.append(("--out", str(args.out)))  # its earlier form: the config file itself
        folders = [f for f in folders if f[0] != "--out"]
    for i, (flag, path) in enumerate(files):
        for other, other_path in files[:i]:
            if _same(path, other_path):
                raise OptionError(f"{other} and {flag} are the same file {path!r}: one would "
                                  "overwrite the other")
        for source, source_path in inputs:
            if _same(path, source_path):
                raise OptionError(f"{flag} {path!r} is the input {source}: writing it would "
                                  "destroy it")
    for flag, path in folders:
        for source, source_path in inputs:
            if _same(path, source_path):
                raise OptionError(f"{flag} {path!r} is the input {source}: give a folder for "
                                  "the results")
        if Path(path).exists() and not Path(path).is_dir():
            raise OptionError(f"{flag} {path!r} is a file, not a folder for the results")
    plot = getattr(args, "plot", None)
    if plot and plot != "-":
        from ..plotting.base import figure_format

        try:
            figure_format(str(plot))
        except ValueError as exc:
            raise OptionError(f"--plot {exc}") from None


def write_file(path: str | Path, data: bytes | str, *, protect: Sequence[Path] = ()) -> None:
    """Write one output file (``-``: standard output); see :func:`write_files`."""
    if str(path) == "-":
        from .. import io

        io.atomic_write_bytes("-", data.encode("utf-8") if isinstance(data, str) else data)
        return
    path = Path(path)
    write_files(path.parent, {path.name: data}, protect=protect)


def write_files(out: str | Path, files: Mapping[str, bytes | str], *, last: str | None = None,
                protect: Sequence[Path] = ()) -> None:
    """Write ``files`` (relative path -> content) into ``out``, each atomically.

    ``last`` is written last, after the old one is removed, so that its presence means the
    rest is complete (an interrupted run leaves no ``last`` beside new files). The
    temporaries an earlier interrupted run left in the folders written are removed. A
    file in ``protect`` (the command's inputs) is never written: refused before any write.
    """
    from .. import io

    out = Path(out)
    if out.exists() and not out.is_dir():
        raise OptionError(f"{str(out)!r} is a file, not a folder for the results")
    targets = {name: out / name for name in files}
    for target in targets.values():
        for source in protect:
            if _same(str(target), str(source)):
                raise OptionError(f"writing {str(target)!r} would destroy the input "
                                  f"{str(source)!r}: give another folder")
    for folder in sorted({t.parent for t in targets.values()}):
        io.remove_temporaries(folder)
    if last is not None and last in targets:
        targets[last].unlink(missing_ok=True)
    for name in sorted(files, key=lambda n: n == last):
        data = files[name]
        io.atomic_write_bytes(targets[name], data.encode("utf-8") if isinstance(data, str)
                              else data)


def print_summary(args: argparse.Namespace, data: dict[str, Any]) -> None:
    """The command's summary as JSON (non-finite numbers as null: valid JSON) on standard
    output -- on standard error when an output file is standard output (``-``)."""
    from ..io import json_text

    to_stdout = all(path != "-" for _, path in _paths(args, OUTPUT_FILES))
    print(json_text(data), end="", file=sys.stdout if to_stdout else sys.stderr)


def progress(args: argparse.Namespace, prefix: str = "") -> Callable[[str], None]:
    """The command's progress callback: each line to stderr, after ``prefix``, at once --
    never to standard output, so piped JSON or CSV stays clean; nothing with ``--quiet``
    (warnings and errors are not progress: they are still printed)."""
    if getattr(args, "quiet", False):
        return _silent
    return say_to_stderr(prefix)


def _silent(text: str) -> None:
    """Progress that says nothing (``--quiet``)."""


def say_to_stderr(prefix: str = "") -> Callable[[str], None]:
    """A progress callback: each line to stderr, after ``prefix``, at once."""
    def say(text: str) -> None:
        print(f"{prefix}{text}", file=sys.stderr, flush=True)
    return say
