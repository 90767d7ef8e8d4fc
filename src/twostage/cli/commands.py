"""The other commands: params, reproduce, compare, tune, identify, export-c, sweep."""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

from .. import __version__
from .._version import install_hint
from ..params import RigParams, dumps_toml, to_dict
from .common import (
    OptionError,
    input_paths,
    load_rig,
    load_true_rig,
    print_summary,
    progress,
    write_file,
    write_files,
)


def cmd_params(args: argparse.Namespace) -> int:
    """``twostage params``: print the full parameter set (defaults or --config) as TOML."""
    text = dumps_toml(load_rig(args))
    if args.preset:
        text = f"# preset: {args.preset} (docs/parameters.md)\n" + text
    sys.stdout.write(text)
    return 0


def cmd_reproduce(args: argparse.Namespace) -> int:
    """``twostage reproduce``: every paper experiment, written as a report in --out."""
    from ..errors import check_int

    check_int("--workers", args.workers, 1)
    rig = load_rig(args)
    truth, _ = load_true_rig(args, rig)
    from ..runner.folder import FolderLock

    with FolderLock(args.out):  # a second reproduce into the folder is refused, as a sweep
        return _reproduce(args, rig, truth)


def _reproduce(args: argparse.Namespace, rig: RigParams, truth: RigParams) -> int:
    """The run and the report of ``twostage reproduce``, its folder locked."""
    from ..pipelines.reproduce import reproduce, reproduce_drawn
    from ..report import render_report
    from ..runner import worker_pool

    start = time.perf_counter()
    say = progress(args)
    if args.workers == 1:
        rep = reproduce(rig, say, true_rig=truth)
        say(f"simulated in {time.perf_counter() - start:.1f} s; writing the report")
        files = render_report(rep)
    else:  # every part run and drawn in a pool of --workers (forked: no imports again)
        with worker_pool(args.workers, fork=True) as pool:
            rep, drawn = reproduce_drawn(rig, say, true_rig=truth, executor=pool)
        say(f"simulated and drawn in {time.perf_counter() - start:.1f} s; writing the report")
        files = render_report(rep, drawn=drawn)
    write_files(args.out, files, last="report.html", protect=input_paths(args))
    say(f"report: {Path(args.out) / 'report.html'} ({time.perf_counter() - start:.1f} s)")
    return 0


def cmd_compare(args: argparse.Namespace) -> int:
    """``twostage compare``: the controllers on the same scenarios, written to --out."""
    from ..experiments.compare import COMPARED, SCENARIO_KEYS, run_comparison_runs
    from ..report import render_comparison

    rig = load_rig(args)
    truth, _ = load_true_rig(args, rig)
    start = time.perf_counter()
    runs = run_comparison_runs(rig, progress(args, "[compare] "),
                               names=args.controller or COMPARED,
                               scenarios=args.scenario or SCENARIO_KEYS, tune=not args.no_tune,
                               true_rig=truth)
    applied = None
    if not args.no_application:
        from ..control.catalog import hands_over
        from ..experiments.application import APPLIED, run_applications

        # every chosen controller that can take over from the stroke phase (yours too)
        chosen = [n for n in (args.controller or APPLIED) if hands_over(n)]
        applied = run_applications(progress(args, "[application] "), names=chosen) \
            if chosen else None
    write_files(args.out, render_comparison(runs, applied), last="compare.html",
                protect=input_paths(args))
    line = []
    if runs.verdict is not None:
        v = runs.verdict
        line.append(f"best at 10 Hz: {v.best}, {v.best_rms_pct:.2f} % RMS (paper's MPC: "
                    f"{v.reference_rms_pct:.2f} %)")
    if runs.tune is not None:
        line.append(f"tuner: {runs.tune.result.summary()}")
    print("; ".join(line) or f"{len(runs.rows)} runs")
    progress(args)(f"report: {Path(args.out) / 'compare.html'} "
                   f"({time.perf_counter() - start:.1f} s)")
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
                         kind=kind, progress=progress(args, "twostage tune: "))
    print(result.summary())
    if args.json:
        check = step_response(rig, result.kind, result.lam, result.horizon)
        write_file(args.json, io.json_text({
            "twostage_version": __version__, "feasible": result.feasible, "lam": result.lam,
            "horizon": result.horizon, "kind": result.kind, "spec": result.spec,
            "training": {"settling_time_s": result.settling_time_s,
                         "overshoot_pct": result.overshoot_pct,
                         "set": "the training step preload -> 3.0 kN on the rig and its "
                                "(wn, zeta) variations (twostage.experiments.training)"},
            "held_out": {"settling_time_s": check[0], "overshoot_pct": check[1],
                         "set": "the step preload -> 3.5 kN on the rig"},
            "settling_time_s": check[0], "overshoot_pct": check[1], "table": result.table}),
            protect=input_paths(args))
    return 0 if result.feasible else 1


def _identified_toml(args: argparse.Namespace, base: RigParams, rig: RigParams) -> str:
    """identify's rig.toml. With ``--config`` (and no ``--preset``) it is the user's file
    with the identified keys updated in place -- their comments and layout kept
    (:func:`twostage.config.rig.update_toml`) -- when that file reads back as the identified
    rig; otherwise the whole parameter set, commented."""
    from ..config.rig import update_toml
    from ..params import loads_toml
    from ..presets import flatten
    from ..textfiles import read_text

    sources = ", ".join([args.step, *(args.sine or [])])
    if getattr(args, "config", None) and not getattr(args, "preset", None):
        before, after = flatten(to_dict(base)), flatten(to_dict(rig))
        changed = {k: v for k, v in after.items() if before.get(k) != v}
        user = read_text(Path(args.config), OptionError)
        head = f"# {len(changed)} keys identified by 'twostage identify' from {sources}\n"
        text = head + update_toml(user, changed)
        if loads_toml(text) == rig:
            return text
    return (f"# identified by 'twostage identify' from {sources}\n" + dumps_toml(rig))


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
    say = progress(args, "twostage identify: ")
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always", ResampleWarning)
        step = io.read_log(args.step, units)
        sines = [io.read_log(p, units) for p in args.sine or []]
    for w in caught:
        print(f"twostage: warning: {w.message}", file=sys.stderr)
    idn = identify(step, sines, base=base, progress=say, voltage_timing=args.voltage_timing)
    for text in idn.warnings:
        print(f"twostage: warning: {text}", file=sys.stderr)
    legacy = str(args.out).endswith(".toml")  # the earlier form: --out names the config file
    toml_path = Path(args.out) if legacy else Path(args.out) / "rig.toml"
    report = Path(args.report) if args.report else (None if legacy else Path(args.out))
    text = _identified_toml(args, base, idn.rig)
    write_file(toml_path, text, protect=input_paths(args))
    if report is not None:
        from ..report import render_identification

        say("writing the report")
        write_files(report, render_identification(idn, str(toml_path)), last="identify.html",
                    protect=input_paths(args))
    s = idn.summary()
    print_summary(args, {k: v for k, v in s.items() if not k.startswith("hysteresis_")})
    say(f"wrote {toml_path}" + (f" and {report / 'identify.html'}" if report else ""))
    say(f"next: twostage tune --config {toml_path} (a controller for the identified rig), "
        f"or twostage simulate --config {toml_path}")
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


def cmd_export_fmu(args: argparse.Namespace) -> int:
    """``twostage export-fmu``: the controller or the plant as an FMI 2.0 FMU in --out."""
    from ..export.fmu import build_fmu

    if args.fmi != 2:
        raise OptionError(f"--fmi {args.fmi}: FMI 3.0 is not built yet; accepted: 2")
    if args.what == "plant":
        for dest in ("lam", "horizon"):
            if getattr(args, dest) is not None:
                raise OptionError(f"--{dest} configures the controller: it does not apply to "
                                  f"--what {args.what}")
    if args.what != "controller" and args.constrained:
        raise OptionError(f"--constrained does not apply to --what {args.what} (its force "
                          "phase is the paper's MPC)" if args.what == "actuator" else
                          f"--constrained does not apply to --what {args.what}")
    given = [o for o, d in (("--true-config", "true_config"), ("--true-preset", "true_preset"))
             if getattr(args, d, None)]
    if given and args.what != "actuator":
        raise OptionError(f"{' and '.join(given)} apply to --what actuator only (its plant "
                          f"simulated apart from the rig its supervisor is designed from); "
                          f"--what {args.what} exports --config's rig")
    rig = load_rig(args)
    truth, _ = load_true_rig(args, rig)
    if args.what == "plant" and rig.timing.io_delay and not getattr(args, "quiet", False):
        print(f"twostage: note: timing.io_delay = {rig.timing.io_delay:g} does not act on the "
              "plant FMU: the delay is the master's (when it applies the command)",
              file=sys.stderr)
    name = f"twostage_{args.what}.fmu"
    data = build_fmu(args.what, rig, constrained=args.constrained,
                     plant_rig=None if truth is rig else truth)
    write_files(args.out, {name: data}, protect=input_paths(args))
    print(f"wrote {Path(args.out) / name}")
    return 0


def cmd_sweep(args: argparse.Namespace) -> int:
    """``twostage sweep``: run (or resume) a sweep into --out, then summarise it."""
    from ..sweep.spec import load_spec, with_controller

    try:
        import pyarrow.parquet  # noqa: F401 -- the sweep extra: refused below if missing

        from ..runner.engine import read_table
        from ..sweep.run import run_sweep
        from ..sweep.summary import summarise, summary_files
    except ImportError as exc:
        raise OptionError(f"twostage sweep needs pyarrow ({exc.name} is missing): "
                          + install_hint("sweep")) from None
    spec = load_spec(args.spec)
    if args.controller:
        spec = with_controller(spec, args.controller)
    backend = "dask" if args.scheduler or args.dask else "local"
    final = run_sweep(spec, args.out, backend=backend, workers=args.workers,
                      scheduler=args.scheduler, progress=not args.quiet)
    table = read_table(final)
    write_files(args.out, dict(summary_files(spec, table)), protect=input_paths(args))
    print_summary(args, summarise(spec, table))
    return 0


def cmd_robustness(args: argparse.Namespace) -> int:
    """``twostage robustness``: every controller over an uncertainty set (resumable), its
    percentiles, claims and worst cases; or ``--print-set`` / ``--replay ID``."""
    from dataclasses import replace

    from ..errors import check_int
    from ..robust.uncertainty import default_set_text, load_set

    if args.print_set:
        from ..robust.uncertainty import SHIPPED_SETS

        if args.set and args.set not in SHIPPED_SETS:
            raise OptionError("--print-set prints a shipped set (--set " + " or --set ".join(
                SHIPPED_SETS) + "); drop --set FILE")
        print(default_set_text(args.set or "default"), end="")
        return 0
    try:
        import pyarrow.parquet  # noqa: F401 -- the sweep extra: refused below if missing

        from ..robust.report import run_study
        from ..runner.engine import read_table
    except ImportError as exc:
        raise OptionError(f"twostage robustness needs pyarrow ({exc.name} is missing): "
                          + install_hint("sweep")) from None
    uset = load_set(args.set)
    if args.controller:
        from ..control.catalog import entry

        for name in args.controller:
            entry(name)
        uset = replace(uset, controllers=tuple(dict.fromkeys(args.controller)))
    if args.samples is not None:
        from ..limits import MAX_SCENARIOS

        uset = uset.with_samples(check_int("--samples", args.samples, 1, MAX_SCENARIOS))
    if args.seed is not None:
        uset = replace(uset, seed=check_int("--seed", args.seed, 0))
    if "engage" in uset.scenarios:
        from ..control.catalog import hands_over

        bad = [c for c in uset.controllers if not hands_over(c)]
        if bad:
            raise OptionError(f"controller {bad[0]!r} cannot run the engage scenario (it "
                              "cannot take over from the stroke phase at the latched "
                              "voltage): drop it or the engage scenario")
    for name, value, lo in (("--workers", args.workers, 1), ("--worst-popsize",
                                                            args.worst_popsize, 1),
                            ("--worst-iterations", args.worst_iterations, 1)):
        check_int(name, value, lo)
    for note in uset.notes():
        print(f"twostage: warning: {note}", file=sys.stderr)
    out = Path(args.out)
    if args.replay is not None:
        return _replay(args, uset, out)
    backend = "dask" if args.scheduler or args.dask else "local"
    say = progress(args, "twostage robustness: ")
    t0 = time.perf_counter()
    data = run_study(uset, out, backend=backend, workers=args.workers,
                     scheduler=args.scheduler, worst=not args.no_worst_case,
                     popsize=args.worst_popsize, maxiter=args.worst_iterations, say=say,
                     progress=not args.quiet)
    assert data is not None
    say(f"{data['rows']} rows in {time.perf_counter() - t0:.1f} s; report: "
        f"{out / 'report.html'}")
    table = read_table(out / "robustness.parquet")
    head = {"rows": table.num_rows, "best_controller": data["best_controller"],
            "claims": {c: {k: round(v["fraction"], 4) for k, v in per.items()}
                       for c, per in data["claims"].items()}}
    print_summary(args, head)
    return 0


def _replay(args: argparse.Namespace, uset: object, out: Path) -> int:
    """``--replay ID``: the row's configs and its ``twostage simulate`` command."""
    import shlex

    from ..robust.replay import replay_files
    from ..runner.engine import read_table

    path = out / "robustness.parquet"
    if not path.exists():
        raise OptionError(f"--replay {args.replay}: {str(path)!r} does not exist: run the "
                          "study into --out first")
    rows = read_table(path).to_pylist()
    if not 0 <= args.replay < len(rows):
        raise OptionError(f"--replay {args.replay} is out of range: accepted [0, "
                          f"{len(rows) - 1}] (the rows of {str(path)!r})")
    row = rows[args.replay]
    files, argv = replay_files(uset, row)  # type: ignore[arg-type]
    folder = out / f"replay-{args.replay}"
    argv += ["--config", str(folder / "nominal.toml"), "--true-config",
             str(folder / "true.toml"), "--json", str(folder / "run.json")]
    files["command.txt"] = "twostage " + " ".join(shlex.quote(a) for a in argv) + "\n"
    write_files(folder, files, last="command.txt", protect=input_paths(args))
    print(files["command.txt"], end="")
    return 0


def cmd_size(args: argparse.Namespace) -> int:
    """``twostage size``: the catalogue searched for a clamp force and an apply time."""
    from ..sizing import SizingSpec, size
    from ..sizing.report import render

    base = load_rig(args)
    gaps = (args.gap_mm[0] * 1e-3, args.gap_mm[1] * 1e-3) if args.gap_mm else (2e-3, 3e-3)
    supply = args.supply_V if args.supply_V is not None else base.motor.supply_voltage
    spec = SizingSpec(clamp=args.clamp_kN * 1e3, apply_time=args.apply_time_s, gaps=gaps,
                      supply=supply)
    res = size(spec, base, max_verify=args.max_verify, progress=progress(args))
    files = render(res)
    out = Path(args.out)
    if out.is_dir():  # a design file of an earlier run must not pass for one of this run
        for old in out.glob("design-*.toml"):
            if old.name not in files:
                old.unlink()
    write_files(out, files, last="designs.json", protect=input_paths(args))
    if not res.feasible:
        print("twostage: impossible: " + "; ".join(res.reasons), file=sys.stderr)
        print(f"wrote {out / 'designs.json'} and {out / 'report.html'}")
        return 3
    best = res.designs[0]
    print(f"{len(res.designs)} designs (Pareto set of {res.passes['verified']} verified); "
          f"fastest: {best[0].name}, apply time {best[1]['apply_time_s']:.3f} s; wrote "
          f"{out / 'designs.json'}, {out / 'report.html'} and design-1.toml ... "
          f"design-{len(res.designs)}.toml")
    return 0


def cmd_analyze(args: argparse.Namespace) -> int:
    """``twostage analyze``: the MPC as a linear controller -- margins, peaks, poles."""
    from ..analysis import analyze
    from ..control import ControlLaw
    from ..io import csv_text, json_text
    from ..plotting import loop_bode, loop_nyquist, to_png

    rig = load_rig(args)
    say = progress(args, "twostage analyze: ")
    law = ControlLaw.from_rig(rig, lam=args.lam, horizon=args.horizon)  # bad values: refused
    say(f"the loop of the MPC (lambda = {law.lam:g}, N = {law.horizon}): margins, peaks, poles")
    a = analyze(rig, lam=args.lam, horizon=args.horizon)
    say("Bode and Nyquist plots")
    summary = {"twostage_version": __version__, **a.summary(), "rig": to_dict(rig)}
    files: dict[str, bytes | str] = {
        "analysis.csv": csv_text(a.columns()), "bode.png": to_png(loop_bode(a)),
        "nyquist.png": to_png(loop_nyquist(a)), "analysis.json": json_text(summary)}
    write_files(args.out, files, last="analysis.json", protect=input_paths(args))
    print_summary(args, {"metrics": {k: summary[k] for k in (
        "gain_margin", "gain_margin_dB", "phase_margin_deg", "gain_crossover_rad_s",
        "phase_crossover_rad_s", "sensitivity_peak", "complementary_peak", "stable")}})
    return 0
