"""The ``twostage`` command: parse, build the configuration, call the library, save.

Errors a user can cause (bad parameters, files, scenarios) end the command
with a one-line message and exit status 2, never a traceback.
"""

from __future__ import annotations

import argparse
import json
import os
import sys
import time
from pathlib import Path
from typing import Any

from . import __version__
from .control import MPC, OpenLoop
from .errors import ParameterError, TwostageError
from .linear import ForceModel
from .params import RigParams, dumps_toml, load_toml, to_dict
from .sim import simulate
from .sim.engage import INJECTIONS
from .sim.references import Ramp, Reference, Sine, Square, Step

SCENARIOS = ("step", "square", "sine", "ramp", "csv", "engage")

#: Exit status of a run that ended in a fault (bad input exits with 2).
FAULT_EXIT = 3


def _rig_from_args(args: argparse.Namespace) -> RigParams:
    rig = load_toml(args.config) if args.config else RigParams()
    overrides: dict[str, Any] = {}
    for option, key in (("lam", "controller.lam"), ("horizon", "controller.horizon"),
                        ("hysteresis", "hysteresis.model"), ("plant", "simulation.plant"),
                        ("seed", "simulation.seed")):
        value = getattr(args, option, None)
        if value is not None:
            overrides[key] = value
    if getattr(args, "no_amplifier_limit", False):
        overrides["amplifier.enabled"] = False
    if getattr(args, "noise_N", None) is not None:
        overrides["sensor.noise_std"] = args.noise_N
    return rig.replace_dotted(overrides) if overrides else rig


def _reference(args: argparse.Namespace, rig: RigParams) -> tuple[Reference, float]:
    """The scenario's reference [N] and its duration [s]."""
    pre_kN = rig.load.preload / 1e3
    kN = 1e3
    if args.scenario == "step":
        ref: Reference = Step(initial=(args.initial_kN if args.initial_kN is not None
                                       else pre_kN) * kN,
                              final=args.final_kN * kN, t_step=args.t_step)
        default = 0.5
    elif args.scenario == "sine":
        ref = Sine(mean=args.mean_kN * kN, amplitude=args.amplitude_kN * kN, freq=args.freq)
        default = max(1.0, 3.0 / args.freq)
    elif args.scenario == "square":
        ref = Square(low=args.low_kN * kN, high=args.high_kN * kN, freq=args.freq)
        default = max(1.0, 2.0 / args.freq)
    elif args.scenario == "ramp":
        start = args.initial_kN if args.initial_kN is not None else pre_kN
        ref = Ramp(start=start * kN, end=args.final_kN * kN, t0=args.t_step,
                   t1=args.t_step + args.ramp_s)
        default = args.t_step + args.ramp_s + 0.2
    else:
        if args.reference is None:
            raise ParameterError("--scenario csv needs --reference FILE.csv "
                                 "(columns t_s, reference_kN)")
        from .io import read_reference_csv

        ref = read_reference_csv(args.reference)
        default = float(ref.times[-1])
    return ref, args.duration if args.duration is not None else default


def _model_block(rig: RigParams) -> dict[str, Any]:
    model = ForceModel.from_rig(rig)
    return {
        "state": ["x_m", "xdot_m_per_s"],
        "A": model.A.tolist(),
        "B": model.B.tolist(),
        "C": model.C.tolist(),
        "C_units": "kN per state unit (kN/m, kN s/m)",
        "output_offset_kN": model.y_offset,
        "sample_time_s": model.dt,
        "horizon": rig.controller.horizon,
        "lam": rig.controller.lam,
        "u_min_V": rig.piezo.u_min,
        "u_max_V": rig.piezo.u_max,
        "Ac": model.Ac.tolist(),
        "Bc": model.Bc.tolist(),
        "cost": "J = ||R - Y||^2 + lam ||dU||^2, Y in kN, U in V (eq. 19)",
    }


def cmd_params(args: argparse.Namespace) -> int:
    """``twostage params``: print the full parameter set (defaults or --config) as TOML."""
    rig = load_toml(args.config) if args.config else RigParams()
    sys.stdout.write(dumps_toml(rig))
    return 0


def _save(args: argparse.Namespace, result: Any, payload: dict[str, Any]) -> None:
    """Write ``--csv`` (``result.columns()``), ``--json`` (``payload``) and ``--plot``."""
    from . import io

    if args.csv:
        io.write_csv(args.csv, result.columns())
    if args.json:
        io.write_json(args.json, payload)
    if args.plot:
        from .plotting import to_png

        io.atomic_write_bytes(args.plot, to_png(result.plot()))


def _engage_plant(args: argparse.Namespace, rig: RigParams) -> tuple[RigParams, tuple[Any, ...]]:
    """The true rig of ``--scenario engage`` (``--gap-mm``, ``--stiffness-scale``,
    ``--inject``) and the injected sensor faults."""
    from .sim.engage import inject

    overrides: dict[str, Any] = {}
    if args.gap_mm is not None:
        overrides["load.gap"] = args.gap_mm * 1e-3
    if args.stiffness_scale is not None:
        if not (args.stiffness_scale > 0 and args.stiffness_scale < float("inf")):
            raise ParameterError(f"--stiffness-scale = {args.stiffness_scale!r} is out of range: "
                                 "accepted (0, inf)")
        overrides["load.contact_k1"] = rig.load.contact_k1 * args.stiffness_scale
        overrides["load.contact_k3"] = rig.load.contact_k3 * args.stiffness_scale
    try:
        plant_rig = rig.replace_dotted(overrides) if overrides else rig
    except ParameterError as exc:
        raise ParameterError(f"--gap-mm: {exc}" if args.gap_mm is not None else str(exc)) \
            from None
    if args.inject is None:
        return plant_rig, ()
    return inject(args.inject, plant_rig)


def cmd_engage(args: argparse.Namespace, rig: RigParams) -> int:
    """``twostage simulate --scenario engage``: a whole engagement, RELEASED to RELEASED."""
    from .sim.engage import simulate_engagement

    if args.target_force_kN is None:
        raise ParameterError("--scenario engage needs --target-force-kN F (the clamp force, kN)")
    target = args.target_force_kN
    if not (target > 0 and target < float("inf")):
        raise ParameterError(f"--target-force-kN = {target!r} is out of range: accepted (0, inf) "
                             "kN")
    if not (args.hold_s >= 0 and args.hold_s < float("inf")):
        raise ParameterError(f"--hold-s = {args.hold_s!r} is out of range: accepted [0, inf) s")
    if args.duration is not None and not (args.duration >= 0.01 and args.duration < float("inf")):
        raise ParameterError(f"--duration = {args.duration!r} is out of range: accepted "
                             "[0.01, inf) s (the longest the engagement may run)")
    plant_rig, faults = _engage_plant(args, rig)
    result = simulate_engagement(rig, target * 1e3, plant_rig=plant_rig, hold_time=args.hold_s,
                                 release=args.release, faults=faults,
                                 max_duration=args.duration if args.duration is not None else 5.0)
    metrics = result.metrics()
    _save(args, result, {
        "twostage_version": __version__,
        "scenario": {"name": "engage", "target_force_kN": target, "hold_s": args.hold_s,
                     "release": args.release, "inject": args.inject,
                     "true_gap_mm": plant_rig.load.gap * 1e3,
                     "stiffness_scale": args.stiffness_scale or 1.0,
                     "seed": rig.simulation.seed},
        "metrics": metrics,
        "transitions": result.transition_log(),
        "model": _model_block(rig),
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
    """``twostage simulate``: one run; writes --csv, --json, --plot and prints the metrics."""

    rig = _rig_from_args(args)
    if args.scenario == "engage":
        return cmd_engage(args, rig)
    for flag, value in (("--target-force-kN", args.target_force_kN), ("--gap-mm", args.gap_mm),
                        ("--stiffness-scale", args.stiffness_scale), ("--inject", args.inject),
                        ("--release", args.release or None)):
        if value is not None:
            raise ParameterError(f"{flag} applies to --scenario engage only "
                                 f"(got --scenario {args.scenario})")
    ref, duration = _reference(args, rig)
    if args.controller == "mpc":
        ctl: MPC | OpenLoop = MPC.from_rig(rig)
        name = f"MPC (lambda = {rig.controller.lam:g}, N = {rig.controller.horizon})"
    else:
        ctl = OpenLoop.from_rig(rig)
        name = "open loop"
    result = simulate(rig, ctl, ref, duration=duration, name=name)
    metrics = result.metrics()
    _save(args, result, {
        "twostage_version": __version__,
        "scenario": {"name": args.scenario, "duration_s": duration,
                     "plant": rig.simulation.plant, "controller": args.controller,
                     "seed": rig.simulation.seed},
        "metrics": metrics,
        "model": _model_block(rig),
        "rig": to_dict(rig),
    })
    print(json.dumps({"metrics": metrics}, indent=2))
    return 0


def cmd_reproduce(args: argparse.Namespace) -> int:
    """``twostage reproduce``: every paper experiment, written as a report in --out."""
    from . import io
    from .experiments.paper import run_all
    from .report import build_report, run_comparison_runs, run_engagements

    rig = load_toml(args.config) if args.config else RigParams()
    out = Path(args.out)
    start = time.perf_counter()

    def progress(i: int, n: int, run: Any) -> None:
        print(f"[{i + 1:2d}/{n}] {run.key} ({run.duration:g} s simulated)", file=sys.stderr,
              flush=True)

    results = run_all(rig, progress)

    def say(text: str) -> None:
        print(f"[engage] {text}", file=sys.stderr, flush=True)

    engagements = run_engagements(rig, say)

    def say_compare(text: str) -> None:
        print(f"[compare] {text}", file=sys.stderr, flush=True)

    comparison = run_comparison_runs(rig, say_compare)
    print(f"simulated in {time.perf_counter() - start:.1f} s; writing the report",
          file=sys.stderr, flush=True)
    files = build_report(rig, results, engagements, comparison)
    # report.html last: its presence means the report is complete.
    for name in sorted(files, key=lambda n: n == "report.html"):
        io.atomic_write_bytes(out / name, files[name])
    print(f"report: {out / 'report.html'} ({time.perf_counter() - start:.1f} s)",
          file=sys.stderr)
    return 0


def cmd_compare(args: argparse.Namespace) -> int:
    """``twostage compare``: every controller on the same scenarios, written to --out."""
    from . import io
    from .report import comparison_report, run_comparison_runs

    rig = load_toml(args.config) if args.config else RigParams()
    out = Path(args.out)
    start = time.perf_counter()

    def say(text: str) -> None:
        print(f"[compare] {text}", file=sys.stderr, flush=True)

    runs = run_comparison_runs(rig, say)
    files = comparison_report(rig, runs)
    for name in sorted(files, key=lambda n: n == "compare.html"):
        io.atomic_write_bytes(out / name, files[name])
    from .experiments.compare import best_at

    best, best_rms, ref_rms = best_at(runs.rows)
    print(f"best at 10 Hz: {best}, {best_rms:.2f} % RMS (paper's MPC: {ref_rms:.2f} %); "
          f"tuner: {runs.tune.summary()}")
    print(f"report: {out / 'compare.html'} ({time.perf_counter() - start:.1f} s)",
          file=sys.stderr)
    return 0


def cmd_tune(args: argparse.Namespace) -> int:
    """``twostage tune``: the lambda and horizon that meet a settling time and overshoot."""
    from . import io
    from .experiments.tuning import step_response, tune_lambda

    rig = _rig_from_args(args)
    horizons = tuple(args.horizons) if args.horizons else (5, 10, 20)
    for h in horizons:
        if h < 1:
            raise ParameterError(f"--horizons: {h} is out of range: accepted integers >= 1")
    if not (args.settling_ms > 0 and args.settling_ms < float("inf")):
        raise ParameterError(f"--settling-ms = {args.settling_ms!r} is out of range: accepted "
                             "(0, inf) ms")
    result = tune_lambda(rig, settling_time=args.settling_ms * 1e-3,
                         overshoot_pct=args.overshoot_pct, horizons=horizons, kind=args.kind)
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

    base = load_toml(args.config) if args.config else RigParams()
    units: dict[str, str] = {}
    for item in args.units or []:
        if "=" not in item:
            raise ParameterError(f"--units {item!r}: expected QUANTITY=UNIT, e.g. force=kN")
        q, u = item.split("=", 1)
        units[q.strip()] = u.strip()
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always", ResampleWarning)
        step = io.read_log(args.step, units)
        sines = [io.read_log(p, units) for p in args.sine or []]
    for w in caught:
        print(f"twostage: warning: {w.message}", file=sys.stderr)
    idn = identify(step, sines, base=base)
    io.atomic_write_text(args.out, "# identified by 'twostage identify' from "
                         + ", ".join([args.step, *(args.sine or [])]) + "\n"
                         + dumps_toml(idn.rig))
    if args.report:
        from .report import identification_report

        out = Path(args.report)
        files = identification_report(idn, args.out)
        for name in sorted(files, key=lambda n: n == "identify.html"):
            io.atomic_write_bytes(out / name, files[name])
    s = idn.summary()
    print(json.dumps({k: v for k, v in s.items() if not k.startswith("hysteresis_")}, indent=2))
    print(f"wrote {args.out}" + (f" and {Path(args.report) / 'identify.html'}" if args.report
                                 else ""), file=sys.stderr)
    return 0


def cmd_export_c(args: argparse.Namespace) -> int:
    """``twostage export-c``: the MPC as a dependency-free C99 module in --out."""
    from . import io
    from .export import export_c
    from .export.c import model_summary

    rig = _rig_from_args(args)
    files = export_c(rig, float32=args.float32, constrained=args.constrained)
    out = Path(args.out)
    for name, text in files.items():
        io.atomic_write_text(out / name, text)
    io.write_json(out / "export.json", {
        "twostage_version": __version__, "horizon": rig.controller.horizon,
        "lam": rig.controller.lam, "float32": args.float32, "constrained": args.constrained,
        "model": model_summary(rig), "rig": to_dict(rig)})
    print(f"wrote {', '.join(str(out / n) for n in files)}")
    return 0


def cmd_sweep(args: argparse.Namespace) -> int:
    """``twostage sweep``: run (or resume) a sweep into --out, then summarise it."""
    from . import io
    from .sweep.spec import load_spec

    try:
        import pyarrow.parquet as pq

        from .sweep.run import run_sweep
        from .sweep.summary import summarise, summary_files
    except ImportError as exc:
        raise ParameterError(f"twostage sweep needs pyarrow ({exc.name} is missing): "
                             "pip install 'twostage[sweep]'") from None
    spec = load_spec(args.spec)
    if args.workers < 1:
        raise ParameterError(f"--workers = {args.workers}: accepted integers >= 1")
    backend = "dask" if args.scheduler or args.dask else "local"
    final = run_sweep(spec, args.out, backend=backend, workers=args.workers,
                      scheduler=args.scheduler)
    table = pq.read_table(final)
    for name, data in summary_files(spec, table).items():
        io.atomic_write_bytes(Path(args.out) / name, data)
    print(json.dumps(summarise(spec, table), indent=2))
    return 0


#: Scenario shape options of ``simulate``: flag, destination, default, help.
_SCENARIO_OPTIONS = (
    ("--initial-kN", "initial_kN", None, "step/ramp start [kN] (default: the preload)"),
    ("--final-kN", "final_kN", 3.5, "step/ramp end [kN] (default 3.5)"),
    ("--t-step", "t_step", 0.05, "step/ramp start time [s] (default 0.05)"),
    ("--ramp-s", "ramp_s", 0.2, "ramp duration [s] (default 0.2)"),
    ("--mean-kN", "mean_kN", 3.0, "sine mean [kN] (default 3)"),
    ("--amplitude-kN", "amplitude_kN", 1.0, "sine amplitude [kN] (default 1)"),
    ("--low-kN", "low_kN", 2.0, "square low level [kN] (default 2)"),
    ("--high-kN", "high_kN", 4.0, "square high level [kN] (default 4)"),
)


def _add_rig_options(p: argparse.ArgumentParser) -> None:
    p.add_argument("--config", metavar="FILE.toml", help="rig parameters (see 'twostage params')")


def build_parser() -> argparse.ArgumentParser:
    """The argument parser of the ``twostage`` command and its subcommands."""
    parser = argparse.ArgumentParser(
        prog="twostage", description="Control of two-stage (DC motor + piezo) actuators.")
    parser.add_argument("--version", action="version", version=f"twostage {__version__}")
    sub = parser.add_subparsers(dest="command", required=True)

    p = sub.add_parser("params", help="print the full parameter set as TOML")
    _add_rig_options(p)
    p.set_defaults(func=cmd_params)

    p = sub.add_parser("simulate", help="simulate one closed-loop (or open-loop) run")
    _add_rig_options(p)
    p.add_argument("--scenario", choices=SCENARIOS, default="step")
    p.add_argument("--freq", type=float, default=1.0, metavar="HZ",
                   help="sine or square frequency [Hz] (default 1)")
    p.add_argument("--lam", type=float, help="MPC weight lambda (default: config)")
    p.add_argument("--horizon", type=int, help="MPC horizon N (default: config)")
    p.add_argument("--hysteresis", choices=("bouc-wen", "prandtl-ishlinskii", "none"))
    p.add_argument("--plant", choices=("hysteretic", "linear"))
    p.add_argument("--controller", choices=("mpc", "open-loop"), default="mpc")
    p.add_argument("--duration", type=float, metavar="S", help="simulated time [s]")
    p.add_argument("--seed", type=int, help="load-cell noise seed (default: config)")
    p.add_argument("--no-amplifier-limit", action="store_true",
                   help="ideal amplifier (no slew-rate limit)")
    p.add_argument("--noise-N", type=float, dest="noise_N", metavar="N",
                   help="load-cell noise standard deviation [N]")
    for flag, dest, default, text in _SCENARIO_OPTIONS:
        p.add_argument(flag, type=float, dest=dest, default=default, help=text)
    g = p.add_argument_group("engage scenario (the whole two-stage engagement)")
    g.add_argument("--target-force-kN", type=float, dest="target_force_kN", metavar="F",
                   help="clamp force to reach [kN]")
    g.add_argument("--gap-mm", type=float, dest="gap_mm", metavar="G",
                   help="the rig's true pad-rotor gap [mm] (the supervisor is not told; "
                        "default: load.gap)")
    g.add_argument("--stiffness-scale", type=float, metavar="X",
                   help="scale the true contact stiffness (k1 and k3) by X (default 1)")
    g.add_argument("--hold-s", type=float, dest="hold_s", default=0.3, metavar="S",
                   help="time to hold the clamp before releasing [s] (default 0.3)")
    g.add_argument("--release", action="store_true",
                   help="release after the hold and back off to the home gap")
    g.add_argument("--inject", choices=tuple(INJECTIONS),
                   help="simulate a fault: " + "; ".join(f"{k}: {v}"
                                                         for k, v in INJECTIONS.items()))
    p.add_argument("--reference", metavar="FILE.csv",
                   help="reference for --scenario csv (columns t_s, reference_kN)")
    p.add_argument("--csv", metavar="OUT.csv", help="write the time series")
    p.add_argument("--json", metavar="OUT.json", help="write metrics and the model")
    p.add_argument("--plot", metavar="OUT.png", help="write a plot of the run")
    p.set_defaults(func=cmd_simulate)

    p = sub.add_parser("compare", help="every controller on the same scenarios: table, plots")
    _add_rig_options(p)
    p.add_argument("--out", default="twostage-compare", metavar="DIR",
                   help="output folder (default ./twostage-compare)")
    p.set_defaults(func=cmd_compare)

    p = sub.add_parser("tune", help="find lambda (and the horizon) for a settling time and "
                                    "overshoot")
    _add_rig_options(p)
    p.add_argument("--settling-ms", type=float, required=True, metavar="MS",
                   help="longest 2 %% settling time of the step preload -> 3.5 kN [ms]")
    p.add_argument("--overshoot-pct", type=float, required=True, metavar="PCT",
                   help="largest overshoot [%%]")
    p.add_argument("--horizons", type=int, nargs="+", metavar="N",
                   help="horizons to try (default 5 10 20)")
    p.add_argument("--kind", choices=("paper", "constrained"), default="paper",
                   help="the paper's MPC (clipped) or the constrained QP MPC")
    p.add_argument("--json", metavar="OUT.json", help="write the answer and every candidate")
    p.set_defaults(func=cmd_tune)

    p = sub.add_parser("sweep", help="run a parameter sweep or Monte Carlo study (resumable)")
    p.add_argument("spec", metavar="SPEC.toml", help="the sweep specification")
    p.add_argument("--out", required=True, metavar="DIR", help="results folder (resumed if "
                                                               "it holds finished parts)")
    p.add_argument("--workers", type=int, default=max(1, os.cpu_count() or 1),
                   help="local processes, or Dask workers (default: the CPU count)")
    p.add_argument("--scheduler", metavar="ADDRESS", help="a Dask scheduler (tcp://host:8786)")
    p.add_argument("--dask", action="store_true", help="a Dask local cluster of --workers")
    p.set_defaults(func=cmd_sweep)

    p = sub.add_parser("export-c", help="write the MPC as a dependency-free C99 module")
    _add_rig_options(p)
    p.add_argument("--lam", type=float, help="MPC weight lambda (default: config)")
    p.add_argument("--horizon", type=int, help="MPC horizon N (default: config)")
    p.add_argument("--out", required=True, metavar="DIR", help="folder for the C files")
    p.add_argument("--float32", action="store_true", help="compute in float instead of double")
    p.add_argument("--constrained", action="store_true",
                   help="the constrained MPC (voltage and slew bounds, an embedded QP)")
    p.set_defaults(func=cmd_export_c)

    p = sub.add_parser("identify", help="fit the model to bench logs and write a rig config")
    p.add_argument("--config", metavar="FILE.toml",
                   help="base parameters for what the logs do not determine")
    p.add_argument("--step", required=True, metavar="STEP.csv",
                   help="step or square-wave test: time, voltage on the stack, load cell "
                        "(optional displacement)")
    p.add_argument("--sine", action="append", metavar="SINE.csv",
                   help="sine test for the hysteresis fit (repeatable)")
    p.add_argument("--out", required=True, metavar="rig.toml", help="the identified config")
    p.add_argument("--report", metavar="DIR", help="write identify.html with the fits")
    p.add_argument("--units", nargs="+", metavar="QUANTITY=UNIT",
                   help="units of columns without one, e.g. t=ms force=kN voltage=V")
    p.set_defaults(func=cmd_identify)

    p = sub.add_parser("reproduce", help="run the paper's experiments and write a report")
    _add_rig_options(p)
    p.add_argument("--out", default="twostage-report", metavar="DIR",
                   help="report folder (default ./twostage-report)")
    p.set_defaults(func=cmd_reproduce)
    return parser


def main(argv: list[str] | None = None) -> int:
    """Entry point of the ``twostage`` console script."""
    parser = build_parser()
    args = parser.parse_args(argv)
    try:
        return int(args.func(args))
    except TwostageError as exc:
        print(f"twostage: error: {exc}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print("twostage: interrupted", file=sys.stderr)
        return 130


if __name__ == "__main__":
    sys.exit(main())
