"""The ``twostage`` command: parse, build the configuration, call the library, save.

Thin by design: one place loads the configuration (:func:`load_rig`), one loop writes
the files (:func:`write_files`), and values are checked by the library alone -- an
error about a parameter that an option set is told in the option's terms
(``--hold-s = nan ...`` for the library's ``hold_time``), from the library's own
range (:attr:`twostage.errors.TwostageError.accepted`). Options that do not apply
to the chosen scenario or controller are refused.

The scheme, the same in every command: ``--config FILE.toml``; ``--out DIR``, a folder
of results; ``--controller NAME`` (names of :mod:`twostage.control.catalog`); units as
suffixes (``--duration-s``, ``--freq-hz``, ``--hold-s``, ``--gap-mm``, ``--target-force-kN``).
Every option name an earlier release documented is still accepted (``--duration``,
``--freq``, ``--t-step``, ``tune --kind``, ``export-c --constrained``,
``identify --out rig.toml``).

Errors a user can cause (bad parameters, files, scenarios) end the command with a
one-line message and exit status 2, never a traceback; a fault of a simulated
engagement exits with 3.
"""

from __future__ import annotations

import argparse
import json
import os
import sys
import time
from collections.abc import Callable, Mapping, Sequence
from pathlib import Path
from typing import Any

from . import __version__
from .control.catalog import CATALOG, NAMES, entry, make_controller
from .errors import TwostageError
from .params import RigParams, dumps_toml, load_toml, to_dict
from .sim.engage import INJECTIONS

SCENARIOS = ("step", "square", "sine", "ramp", "csv", "engage")

#: Exit status of a run that ended in a fault (bad input exits with 2).
FAULT_EXIT = 3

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
    from . import io

    for name in sorted(files, key=lambda n: n == last):
        data = files[name]
        io.atomic_write_bytes(Path(out) / name, data.encode("utf-8") if isinstance(data, str)
                              else data)


def _say(prefix: str = "") -> Callable[[str], None]:
    def say(text: str) -> None:
        print(f"{prefix}{text}", file=sys.stderr, flush=True)
    return say


# --- simulate ----------------------------------------------------------------------
#: simulate's scenario options: (flags, destination, default, scenarios, help).
SCENARIO_OPTIONS: tuple[tuple[tuple[str, ...], str, Any, tuple[str, ...], str], ...] = (
    (("--freq-hz", "--freq"), "freq", 1.0, ("sine", "square"),
     "sine or square frequency [Hz] (default 1)"),
    (("--initial-kN",), "initial_kN", None, ("step", "ramp"),
     "step/ramp start [kN] (default: the preload)"),
    (("--final-kN",), "final_kN", 3.5, ("step", "ramp"), "step/ramp end [kN] (default 3.5)"),
    (("--t-step-s", "--t-step"), "t_step", 0.05, ("step", "ramp"),
     "step/ramp start time [s] (default 0.05)"),
    (("--ramp-s",), "ramp_s", 0.2, ("ramp",), "ramp duration [s] (default 0.2)"),
    (("--mean-kN",), "mean_kN", 3.0, ("sine",), "sine mean [kN] (default 3)"),
    (("--amplitude-kN",), "amplitude_kN", 1.0, ("sine",), "sine amplitude [kN] (default 1)"),
    (("--low-kN",), "low_kN", 2.0, ("square",), "square low level [kN] (default 2)"),
    (("--high-kN",), "high_kN", 4.0, ("square",), "square high level [kN] (default 4)"),
)
#: simulate's engage options: (flags, destination, default, help); engage only.
ENGAGE_OPTIONS: tuple[tuple[tuple[str, ...], str, Any, str], ...] = (
    (("--target-force-kN",), "target_force_kN", None, "clamp force to reach [kN]"),
    (("--gap-mm",), "gap_mm", None, "the rig's true pad-rotor gap [mm] (the supervisor is "
                                    "not told; default: load.gap)"),
    (("--stiffness-scale",), "stiffness_scale", None,
     "scale the true contact stiffness (k1 and k3) by X (default 1)"),
    (("--hold-s",), "hold_s", 0.3, "time to hold the clamp before releasing [s] (default 0.3)"),
)


def _given(args: argparse.Namespace, dest: str) -> bool:
    value = getattr(args, dest, None)
    return value is not None and value is not False


def _option(args: argparse.Namespace, dest: str, default: Any) -> Any:
    value = getattr(args, dest, None)
    return default if value is None else value


def _refuse_unused(args: argparse.Namespace, argv: Sequence[str]) -> None:
    """Refuse options that do not act on the chosen scenario or controller."""
    scenario = args.scenario
    for flags, dest, _, scenarios, _ in SCENARIO_OPTIONS:
        if _given(args, dest) and scenario not in scenarios:
            raise OptionError(f"{typed(flags, argv) or flags[0]} applies to --scenario "
                              f"{' or '.join(scenarios)} only (got --scenario {scenario})")
    engage_only = [(flags, d) for flags, d, _, _ in ENGAGE_OPTIONS] + [
        (("--release",), "release"), (("--inject",), "inject")]
    for flags, dest in engage_only:
        if _given(args, dest) and scenario != "engage":
            raise OptionError(f"{flags[0]} applies to --scenario engage only (got --scenario "
                              f"{scenario})")
    if _given(args, "reference") and scenario != "csv":
        raise OptionError(f"--reference applies to --scenario csv only (got --scenario "
                                  f"{scenario})")
    name = args.controller or "mpc"
    if scenario == "engage" and name != "mpc":
        raise OptionError(f"--controller {name} does not apply to --scenario engage: "
                                  "its force phase runs the paper's MPC (mpc)")
    e = entry(name)
    for dest, acts in (("lam", e.uses_lam), ("horizon", e.uses_horizon)):
        if _given(args, dest) and not acts:
            raise OptionError(f"--{dest} does not apply to --controller {name} "
                                      f"(it has no {'lambda' if dest == 'lam' else 'horizon'})")


def _reference(args: argparse.Namespace, rig: RigParams) -> tuple[Any, float]:
    """The scenario's reference [N] and its duration [s]."""
    from .sim.references import Ramp, Reference, Sine, Square, Step

    kN = 1e3
    opt = {dest: _option(args, dest, default) for _, dest, default, _, _ in SCENARIO_OPTIONS}
    start = (opt["initial_kN"] if opt["initial_kN"] is not None else rig.load.preload / kN) * kN
    if args.scenario == "step":
        ref: Reference = Step(initial=start, final=opt["final_kN"] * kN, t_step=opt["t_step"])
        default = 0.5
    elif args.scenario == "sine":
        ref = Sine(mean=opt["mean_kN"] * kN, amplitude=opt["amplitude_kN"] * kN,
                   freq=opt["freq"])
        default = max(1.0, 3.0 / opt["freq"])
    elif args.scenario == "square":
        ref = Square(low=opt["low_kN"] * kN, high=opt["high_kN"] * kN, freq=opt["freq"])
        default = max(1.0, 2.0 / opt["freq"])
    elif args.scenario == "ramp":
        ref = Ramp(start=start, end=opt["final_kN"] * kN, t0=opt["t_step"],
                   t1=opt["t_step"] + opt["ramp_s"])
        default = opt["t_step"] + opt["ramp_s"] + 0.2
    else:
        if args.reference is None:
            raise OptionError("--scenario csv needs --reference FILE.csv "
                                      "(columns t_s, reference_kN)")
        from .io import read_reference_csv

        ref = read_reference_csv(args.reference)
        default = float(ref.times[-1])
    return ref, args.duration if args.duration is not None else default


def _model_block(rig: RigParams, ctl: Any = None) -> dict[str, Any]:
    """The JSON ``model`` block: the nominal model and the controller's design."""
    from .linear import ForceModel

    law = getattr(ctl, "law", None)
    return {
        "state": ["x_m", "xdot_m_per_s"],
        **ForceModel.from_rig(rig).summary(),
        "C_units": "kN per state unit (kN/m, kN s/m)",
        "horizon": law.horizon if law is not None else rig.controller.horizon,
        "lam": law.lam if law is not None else rig.controller.lam,
        "u_min_V": rig.piezo.u_min,
        "u_max_V": rig.piezo.u_max,
        "cost": "J = ||R - Y||^2 + lam ||dU||^2, Y in kN, U in V (eq. 19)",
    }


def _run_files(args: argparse.Namespace, result: Any, payload: dict[str, Any]) -> None:
    """Write ``--csv``, ``--json``, ``--plot`` and, with ``--out DIR``, all three there."""
    from .io import csv_text, json_text

    files: dict[str, bytes | str] = {"run.csv": csv_text(result.columns()),
                                     "run.json": json_text(payload)}
    if args.plot or args.out:
        from .plotting import to_png

        files["run.png"] = to_png(result.plot())
    for path, name in ((args.csv, "run.csv"), (args.json, "run.json"), (args.plot, "run.png")):
        if path:
            write_files(Path(path).parent, {Path(path).name: files[name]})
    if args.out:
        write_files(args.out, files, last="run.json")


def cmd_engage(args: argparse.Namespace, rig: RigParams) -> int:
    """``twostage simulate --scenario engage``: a whole engagement, RELEASED to RELEASED."""
    from .sim.engage import inject, simulate_engagement, with_contact_stiffness

    if args.target_force_kN is None:
        raise OptionError("--scenario engage needs --target-force-kN F (the clamp "
                                  "force, kN)")
    target = args.target_force_kN
    plant_rig = rig.replace_dotted({"load.gap": args.gap_mm * 1e-3}) \
        if args.gap_mm is not None else rig
    if args.stiffness_scale is not None:
        plant_rig = with_contact_stiffness(plant_rig, args.stiffness_scale)
    faults: tuple[Any, ...] = ()
    if args.inject is not None:
        plant_rig, faults = inject(args.inject, plant_rig)
    hold = _option(args, "hold_s", 0.3)
    result = simulate_engagement(rig, target * 1e3, plant_rig=plant_rig, hold_time=hold,
                                 release=bool(args.release), faults=faults,
                                 max_duration=args.duration if args.duration is not None else 5.0)
    metrics = result.metrics()
    _run_files(args, result, {
        "twostage_version": __version__,
        "scenario": {"name": "engage", "target_force_kN": target, "hold_s": hold,
                     "release": bool(args.release), "inject": args.inject,
                     "true_gap_mm": plant_rig.load.gap * 1e3,
                     "stiffness_scale": args.stiffness_scale or 1.0,
                     "seed": rig.simulation.seed},
        "metrics": metrics,
        "transitions": result.transition_log(),
        "model": _model_block(rig, result),
        "rig": to_dict(rig),
        "true_rig": to_dict(plant_rig),
    })
    summary = {k: metrics[k] for k in ("contact_time_s", "detection_delay_s", "preload_kN",
                                       "engagement_time_s", "release_time_s", "fault")}
    print(json.dumps({"metrics": summary}, indent=2))
    if result.fault is not None:
        print(f"twostage: fault: {result.fault.name}: {result.fault.message}", file=sys.stderr)
        return FAULT_EXIT
    return 0


def cmd_simulate(args: argparse.Namespace) -> int:
    """``twostage simulate``: one run; writes --csv, --json, --plot (or --out DIR)."""
    from .sim import simulate

    _refuse_unused(args, args.argv)
    rig = load_rig(args)
    if args.scenario == "engage":
        return cmd_engage(args, rig)
    ref, duration = _reference(args, rig)
    name = args.controller or "mpc"
    ctl = make_controller(name, rig, lam=args.lam, horizon=args.horizon)
    law = getattr(ctl, "law", None)
    label = entry(name).label if law is None else \
        f"{entry(name).label} (lambda = {law.lam:g}, N = {law.horizon})"
    result = simulate(rig, ctl, ref, duration=duration, name=label)
    metrics = result.metrics()
    _run_files(args, result, {
        "twostage_version": __version__,
        "scenario": {"name": args.scenario, "duration_s": duration,
                     "plant": rig.simulation.plant, "controller": name,
                     "seed": rig.simulation.seed},
        "metrics": metrics,
        "model": _model_block(rig, ctl),
        "rig": to_dict(rig),
    })
    print(json.dumps({"metrics": metrics}, indent=2))
    return 0


# --- the other commands ----------------------------------------------------------------
def cmd_params(args: argparse.Namespace) -> int:
    """``twostage params``: print the full parameter set (defaults or --config) as TOML."""
    sys.stdout.write(dumps_toml(load_rig(args)))
    return 0


def cmd_reproduce(args: argparse.Namespace) -> int:
    """``twostage reproduce``: every paper experiment, written as a report in --out."""
    from .experiments.reproduce import reproduce
    from .report import render_report

    rig = load_rig(args)
    start = time.perf_counter()
    rep = reproduce(rig, _say())
    print(f"simulated in {time.perf_counter() - start:.1f} s; writing the report",
          file=sys.stderr, flush=True)
    write_files(args.out, render_report(rep), last="report.html")
    print(f"report: {Path(args.out) / 'report.html'} ({time.perf_counter() - start:.1f} s)",
          file=sys.stderr)
    return 0


def cmd_compare(args: argparse.Namespace) -> int:
    """``twostage compare``: the controllers on the same scenarios, written to --out."""
    from .experiments.compare import COMPARED, SCENARIO_KEYS, run_comparison_runs
    from .report import render_comparison

    rig = load_rig(args)
    start = time.perf_counter()
    runs = run_comparison_runs(rig, _say("[compare] "), names=args.controller or COMPARED,
                               scenarios=args.scenario or SCENARIO_KEYS, tune=not args.no_tune)
    write_files(args.out, render_comparison(runs), last="compare.html")
    line = []
    if runs.verdict is not None:
        v = runs.verdict
        line.append(f"best at 10 Hz: {v.best}, {v.best_rms_pct:.2f} % RMS (paper's MPC: "
                    f"{v.reference_rms_pct:.2f} %)")
    if runs.tune is not None:
        line.append(f"tuner: {runs.tune.result.summary()}")
    print("; ".join(line) or f"{len(runs.rows)} runs")
    print(f"report: {Path(args.out) / 'compare.html'} ({time.perf_counter() - start:.1f} s)",
          file=sys.stderr)
    return 0


#: tune's controllers and the kinds of :mod:`twostage.experiments.tuning`.
TUNE_CONTROLLERS = {"mpc": "paper", "constrained-mpc": "constrained"}


def cmd_tune(args: argparse.Namespace) -> int:
    """``twostage tune``: the lambda and horizon that meet a settling time and overshoot."""
    from . import io
    from .experiments.tuning import step_response, tune_lambda

    kind = TUNE_CONTROLLERS[args.controller] if args.controller else (args.kind or "paper")
    if args.controller and args.kind and args.kind != kind:
        raise OptionError(f"--controller {args.controller} and --kind {args.kind} "
                                  "disagree: give one")
    rig = load_rig(args)
    result = tune_lambda(rig, settling_time=args.settling_ms * 1e-3,
                         overshoot_pct=args.overshoot_pct,
                         horizons=tuple(args.horizons) if args.horizons else (5, 10, 20),
                         kind=kind)
    print(result.summary())
    if args.json:
        check = step_response(rig, result.kind, result.lam, result.horizon)
        io.write_json(args.json, {
            "twostage_version": __version__, "feasible": result.feasible, "lam": result.lam,
            "horizon": result.horizon, "kind": result.kind, "spec": result.spec,
            "settling_time_s": check[0], "overshoot_pct": check[1], "table": result.table})
    return 0 if result.feasible else 1


def cmd_identify(args: argparse.Namespace) -> int:
    """``twostage identify``: fit the rig's model to bench logs, write a rig config."""
    import warnings

    from . import io
    from .ident import ResampleWarning, identify

    base = load_rig(args)
    units: dict[str, str] = {}
    for item in args.units or []:
        if "=" not in item:
            raise OptionError(f"--units {item!r}: expected QUANTITY=UNIT, e.g. "
                                      "force=kN")
        q, u = item.split("=", 1)
        units[q.strip()] = u.strip()
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always", ResampleWarning)
        step = io.read_log(args.step, units)
        sines = [io.read_log(p, units) for p in args.sine or []]
    for w in caught:
        print(f"twostage: warning: {w.message}", file=sys.stderr)
    idn = identify(step, sines, base=base)
    legacy = str(args.out).endswith(".toml")  # the earlier form: --out names the config file
    toml_path = Path(args.out) if legacy else Path(args.out) / "rig.toml"
    report = Path(args.report) if args.report else (None if legacy else Path(args.out))
    text = ("# identified by 'twostage identify' from " + ", ".join([args.step, *(args.sine or [])])
            + "\n" + dumps_toml(idn.rig))
    write_files(toml_path.parent, {toml_path.name: text})
    if report is not None:
        from .report import render_identification

        write_files(report, render_identification(idn, str(toml_path)), last="identify.html")
    s = idn.summary()
    print(json.dumps({k: v for k, v in s.items() if not k.startswith("hysteresis_")}, indent=2))
    print(f"wrote {toml_path}" + (f" and {report / 'identify.html'}" if report else ""),
          file=sys.stderr)
    return 0


#: export-c's controllers: name -> constrained.
EXPORT_CONTROLLERS = {"mpc": False, "constrained-mpc": True}


def cmd_export_c(args: argparse.Namespace) -> int:
    """``twostage export-c``: the MPC as a dependency-free C99 module in --out."""
    from .export import export_c
    from .export.c import model_summary

    constrained = EXPORT_CONTROLLERS[args.controller] if args.controller else args.constrained
    if args.controller and args.constrained and not constrained:
        raise OptionError("--controller mpc and --constrained disagree: give one")
    rig = load_rig(args)
    files: dict[str, bytes | str] = dict(export_c(rig, float32=args.float32,
                                                  constrained=constrained))
    from .io import json_text

    files["export.json"] = json_text({
        "twostage_version": __version__, "horizon": rig.controller.horizon,
        "lam": rig.controller.lam, "float32": args.float32, "constrained": constrained,
        "model": model_summary(rig), "rig": to_dict(rig)})
    write_files(args.out, files, last="export.json")
    print(f"wrote {', '.join(str(Path(args.out) / n) for n in files)}")
    return 0


def cmd_sweep(args: argparse.Namespace) -> int:
    """``twostage sweep``: run (or resume) a sweep into --out, then summarise it."""
    from .sweep.spec import load_spec

    try:
        import pyarrow.parquet as pq

        from .sweep.run import run_sweep
        from .sweep.summary import summarise, summary_files
    except ImportError as exc:
        raise OptionError(f"twostage sweep needs pyarrow ({exc.name} is missing): "
                                  "pip install 'twostage[sweep]'") from None
    spec = load_spec(args.spec)
    backend = "dask" if args.scheduler or args.dask else "local"
    final = run_sweep(spec, args.out, backend=backend, workers=args.workers,
                      scheduler=args.scheduler)
    table = pq.read_table(final)
    write_files(args.out, dict(summary_files(spec, table)))
    print(json.dumps(summarise(spec, table), indent=2))
    return 0


# --- the parser ----------------------------------------------------------------------
def _config_option(p: argparse.ArgumentParser, text: str = "rig parameters (see "
                                                          "'twostage params')") -> None:
    p.add_argument("--config", metavar="FILE.toml", help=text)


def _out_option(p: argparse.ArgumentParser, default: str | None, what: str) -> None:
    p.add_argument("--out", default=default, required=default is None, metavar="DIR",
                   help=f"folder for {what}" + (f" (default ./{default})" if default else ""))


def _controller_help(names: Sequence[str]) -> str:
    return "; ".join(f"{n}: {CATALOG[n].summary}" for n in names)


def build_parser() -> argparse.ArgumentParser:
    """The argument parser of the ``twostage`` command and its subcommands."""
    parser = argparse.ArgumentParser(
        prog="twostage", description="Control of two-stage (DC motor + piezo) actuators.")
    parser.add_argument("--version", action="version", version=f"twostage {__version__}")
    sub = parser.add_subparsers(dest="command", required=True)

    p = sub.add_parser("params", help="print the full parameter set as TOML")
    _config_option(p)
    p.set_defaults(func=cmd_params)

    p = sub.add_parser("simulate", help="simulate one closed-loop (or open-loop) run")
    _config_option(p)
    p.add_argument("--scenario", choices=SCENARIOS, default="step")
    p.add_argument("--controller", choices=NAMES, metavar="NAME",
                   help="the controller (default mpc): " + _controller_help(NAMES))
    p.add_argument("--lam", type=float, help="lambda of eq. (19) [kN^2/V^2] (default: "
                                             "config's controller.lam for mpc, the tuned value "
                                             "for the others)")
    p.add_argument("--horizon", type=int, help="horizon N (default: config)")
    p.add_argument("--hysteresis", choices=("bouc-wen", "prandtl-ishlinskii", "none"))
    p.add_argument("--plant", choices=("hysteretic", "linear"))
    p.add_argument("--duration-s", "--duration", dest="duration", type=float, metavar="S",
                   help="simulated time [s] (engage: the longest it may run, default 5)")
    p.add_argument("--seed", type=int, help="load-cell noise seed (default: config)")
    p.add_argument("--no-amplifier-limit", action="store_true",
                   help="ideal amplifier (no slew-rate limit)")
    p.add_argument("--noise-N", type=float, dest="noise_N", metavar="N",
                   help="load-cell noise standard deviation [N]")
    for flags, dest, _, scenarios, text in SCENARIO_OPTIONS:
        p.add_argument(*flags, type=float, dest=dest, help=f"{text}; --scenario "
                                                           f"{'/'.join(scenarios)}")
    p.add_argument("--reference", metavar="FILE.csv",
                   help="reference for --scenario csv (columns t_s, reference_kN)")
    g = p.add_argument_group("engage scenario (the whole two-stage engagement)")
    for flags, dest, _, text in ENGAGE_OPTIONS:
        g.add_argument(*flags, type=float, dest=dest, metavar="X", help=text)
    g.add_argument("--release", action="store_const", const=True, default=None,
                   help="release after the hold and back off to the home gap")
    g.add_argument("--inject", choices=tuple(INJECTIONS),
                   help="simulate a fault: " + "; ".join(
                       f"{k}: {v}" for k, v in INJECTIONS.items()).replace("%", "%%"))
    p.add_argument("--csv", metavar="OUT.csv", help="write the time series")
    p.add_argument("--json", metavar="OUT.json", help="write metrics and the model")
    p.add_argument("--plot", metavar="OUT.png", help="write a plot of the run")
    p.add_argument("--out", metavar="DIR", help="write run.csv, run.json and run.png there")
    p.set_defaults(func=cmd_simulate)

    p = sub.add_parser("compare", help="the controllers on the same scenarios: table, plots")
    _config_option(p)
    _out_option(p, "twostage-compare", "compare.html, compare.csv, compare.json, figures")
    p.add_argument("--controller", nargs="+", choices=NAMES, metavar="NAME",
                   help="the controllers to compare (default: all of " + ", ".join(NAMES) + ")")
    from .experiments.compare import SCENARIO_KEYS

    p.add_argument("--scenario", nargs="+", choices=SCENARIO_KEYS, metavar="KEY",
                   help="the scenarios (default: all of " + ", ".join(SCENARIO_KEYS) + ")")
    p.add_argument("--no-tune", action="store_true", help="skip the tuner example")
    p.set_defaults(func=cmd_compare)

    p = sub.add_parser("tune", help="find lambda (and the horizon) for a settling time and "
                                    "overshoot")
    _config_option(p)
    p.add_argument("--settling-ms", type=float, required=True, metavar="MS",
                   help="longest 2 %% settling time of the step preload -> 3.5 kN [ms]")
    p.add_argument("--overshoot-pct", type=float, required=True, metavar="PCT",
                   help="largest overshoot [%%]")
    p.add_argument("--horizons", type=int, nargs="+", metavar="N",
                   help="horizons to try (default 5 10 20)")
    p.add_argument("--controller", choices=tuple(TUNE_CONTROLLERS), metavar="NAME",
                   help="mpc (the paper's, clipped; default) or constrained-mpc (the QP)")
    p.add_argument("--kind", choices=("paper", "constrained"),
                   help="the same as --controller mpc / constrained-mpc (earlier name)")
    p.add_argument("--json", metavar="OUT.json", help="write the answer and every candidate")
    p.set_defaults(func=cmd_tune)

    p = sub.add_parser("sweep", help="run a parameter sweep or Monte Carlo study (resumable)")
    p.add_argument("spec", metavar="SPEC.toml", help="the sweep specification")
    _out_option(p, None, "the results (resumed if it holds finished parts)")
    p.add_argument("--workers", type=int, default=max(1, os.cpu_count() or 1),
                   help="local processes, or Dask workers (default: the CPU count)")
    p.add_argument("--scheduler", metavar="ADDRESS", help="a Dask scheduler (tcp://host:8786)")
    p.add_argument("--dask", action="store_true", help="a Dask local cluster of --workers")
    p.set_defaults(func=cmd_sweep)

    p = sub.add_parser("export-c", help="write the MPC as a dependency-free C99 module")
    _config_option(p)
    p.add_argument("--lam", type=float, help="lambda of eq. (19) [kN^2/V^2] (default: config)")
    p.add_argument("--horizon", type=int, help="horizon N (default: config)")
    _out_option(p, None, "the C files and export.json")
    p.add_argument("--controller", choices=tuple(EXPORT_CONTROLLERS), metavar="NAME",
                   help="mpc (the paper's; default) or constrained-mpc (voltage and slew "
                        "bounds, an embedded QP)")
    p.add_argument("--constrained", action="store_true",
                   help="the same as --controller constrained-mpc (earlier name)")
    p.add_argument("--float32", action="store_true", help="compute in float instead of double")
    p.set_defaults(func=cmd_export_c)

    p = sub.add_parser("identify", help="fit the model to bench logs and write a rig config")
    _config_option(p, "base parameters for what the logs do not determine")
    p.add_argument("--step", required=True, metavar="STEP.csv",
                   help="step or square-wave test: time, voltage on the stack, load cell "
                        "(optional displacement)")
    p.add_argument("--sine", action="append", metavar="SINE.csv",
                   help="sine test for the hysteresis fit (repeatable)")
    p.add_argument("--out", required=True, metavar="DIR",
                   help="folder for rig.toml and the report (identify.html, identify.json, "
                        "figures); a path ending in .toml is the earlier form: the config "
                        "file alone")
    p.add_argument("--report", metavar="DIR", help="write the report into DIR instead")
    p.add_argument("--units", nargs="+", metavar="QUANTITY=UNIT",
                   help="units of columns without one, e.g. t=ms force=kN voltage=V")
    p.set_defaults(func=cmd_identify)

    p = sub.add_parser("reproduce", help="run the paper's experiments and write a report")
    _config_option(p)
    _out_option(p, "twostage-report", "the report")
    p.set_defaults(func=cmd_reproduce)
    return parser


def main(argv: list[str] | None = None) -> int:
    """Entry point of the ``twostage`` console script."""
    argv = list(sys.argv[1:] if argv is None else argv)
    parser = build_parser()
    args = parser.parse_args(argv)
    args.argv = argv
    try:
        return int(args.func(args))
    except TwostageError as exc:
        print(f"twostage: error: {in_option_terms(exc, args, argv)}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print("twostage: interrupted", file=sys.stderr)
        return 130


if __name__ == "__main__":
    sys.exit(main())
