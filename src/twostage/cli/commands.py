"""The other commands: params, reproduce, compare, tune, identify, export-c, sweep."""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

from .. import __version__
from ..params import dumps_toml, to_dict
from .common import (
    OptionError,
    input_paths,
    load_rig,
    load_true_rig,
    print_summary,
    say_to_stderr,
    write_file,
    write_files,
)


def cmd_params(args: argparse.Namespace) -> int:
    """``twostage params``: print the full parameter set (defaults or --config) as TOML."""
    sys.stdout.write(dumps_toml(load_rig(args)))
    return 0


def cmd_reproduce(args: argparse.Namespace) -> int:
    """``twostage reproduce``: every paper experiment, written as a report in --out."""
    from ..experiments.reproduce import reproduce
    from ..report import render_report

    rig = load_rig(args)
    truth, _ = load_true_rig(args, rig)
    start = time.perf_counter()
    rep = reproduce(rig, say_to_stderr(), true_rig=truth)
    print(f"simulated in {time.perf_counter() - start:.1f} s; writing the report",
          file=sys.stderr, flush=True)
    write_files(args.out, render_report(rep), last="report.html",
                protect=input_paths(args))
    print(f"report: {Path(args.out) / 'report.html'} ({time.perf_counter() - start:.1f} s)",
          file=sys.stderr)
    return 0


def cmd_compare(args: argparse.Namespace) -> int:
    """``twostage compare``: the controllers on the same scenarios, written to --out."""
    from ..experiments.compare import COMPARED, SCENARIO_KEYS, run_comparison_runs
    from ..report import render_comparison

    rig = load_rig(args)
    truth, _ = load_true_rig(args, rig)
    start = time.perf_counter()
    runs = run_comparison_runs(rig, say_to_stderr("[compare] "), names=args.controller or COMPARED,
                               scenarios=args.scenario or SCENARIO_KEYS, tune=not args.no_tune,
                               true_rig=truth)
    write_files(args.out, render_comparison(runs), last="compare.html",
                protect=input_paths(args))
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
    from .. import io
    from ..experiments.tuning import step_response, tune_lambda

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
        write_file(args.json, io.json_text({
            "twostage_version": __version__, "feasible": result.feasible, "lam": result.lam,
            "horizon": result.horizon, "kind": result.kind, "spec": result.spec,
            "settling_time_s": check[0], "overshoot_pct": check[1], "table": result.table}),
            protect=input_paths(args))
    return 0 if result.feasible else 1


def cmd_identify(args: argparse.Namespace) -> int:
    """``twostage identify``: fit the rig's model to bench logs, write a rig config."""
    import warnings

    from .. import io
    from ..ident import ResampleWarning, identify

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
    for text in idn.warnings:
        print(f"twostage: warning: {text}", file=sys.stderr)
    legacy = str(args.out).endswith(".toml")  # the earlier form: --out names the config file
    toml_path = Path(args.out) if legacy else Path(args.out) / "rig.toml"
    report = Path(args.report) if args.report else (None if legacy else Path(args.out))
    text = ("# identified by 'twostage identify' from " + ", ".join([args.step, *(args.sine or [])])
            + "\n" + dumps_toml(idn.rig))
    write_file(toml_path, text, protect=input_paths(args))
    if report is not None:
        from ..report import render_identification

        write_files(report, render_identification(idn, str(toml_path)), last="identify.html",
                    protect=input_paths(args))
    s = idn.summary()
    print_summary(args, {k: v for k, v in s.items() if not k.startswith("hysteresis_")})
    print(f"wrote {toml_path}" + (f" and {report / 'identify.html'}" if report else ""),
          file=sys.stderr)
    return 0


#: export-c's controllers: name -> constrained.
EXPORT_CONTROLLERS = {"mpc": False, "constrained-mpc": True}


def cmd_export_c(args: argparse.Namespace) -> int:
    """``twostage export-c``: the MPC as a dependency-free C99 module in --out."""
    from ..export import export_c
    from ..export.c import model_summary

    constrained = EXPORT_CONTROLLERS[args.controller] if args.controller else args.constrained
    if args.controller and args.constrained and not constrained:
        raise OptionError("--controller mpc and --constrained disagree: give one")
    rig = load_rig(args)
    files: dict[str, bytes | str] = dict(export_c(rig, float32=args.float32,
                                                  constrained=constrained))
    from ..control.law import ControlLaw
    from ..export.c import ASSUMED_MADDS_PER_S, worst_case_madds, worst_case_warning
    from ..io import json_text

    worst: dict[str, float] = {}
    if constrained:
        law = ControlLaw.from_rig(rig, slew=True)
        worst = {"worst_case_multiply_adds": worst_case_madds(law.horizon),
                 "worst_case_s_at_assumed_rate": worst_case_madds(law.horizon)
                 / ASSUMED_MADDS_PER_S, "assumed_multiply_adds_per_s": ASSUMED_MADDS_PER_S}
        warning = worst_case_warning(law)
        if warning:
            print(f"twostage: warning: {warning}", file=sys.stderr)
    files["export.json"] = json_text({
        "twostage_version": __version__, "horizon": rig.controller.horizon,
        "lam": rig.controller.lam, "float32": args.float32, "constrained": constrained,
        **worst, "model": model_summary(rig), "rig": to_dict(rig)})
    write_files(args.out, files, last="export.json", protect=input_paths(args))
    print(f"wrote {', '.join(str(Path(args.out) / n) for n in files)}")
    return 0


def cmd_sweep(args: argparse.Namespace) -> int:
    """``twostage sweep``: run (or resume) a sweep into --out, then summarise it."""
    from ..sweep.spec import load_spec

    try:
        import pyarrow.parquet as pq

        from ..sweep.run import run_sweep
        from ..sweep.summary import summarise, summary_files
    except ImportError as exc:
        raise OptionError(f"twostage sweep needs pyarrow ({exc.name} is missing): "
                                  "pip install 'twostage[sweep]'") from None
    spec = load_spec(args.spec)
    backend = "dask" if args.scheduler or args.dask else "local"
    final = run_sweep(spec, args.out, backend=backend, workers=args.workers,
                      scheduler=args.scheduler)
    table = pq.read_table(final)
    write_files(args.out, dict(summary_files(spec, table)), protect=input_paths(args))
    print_summary(args, summarise(spec, table))
    return 0
