"""``twostage simulate``: one run, or a whole engagement; its options and what they apply to."""

from __future__ import annotations

import argparse
import dataclasses
import sys
import time
from collections.abc import Sequence
from typing import Any

from .. import __version__
from ..control.catalog import entry, make_controller
from ..limits import MAX_SAMPLES
from ..params import RigParams, to_dict
from ..rows import run
from ..sim import scenario
from .common import (
    OptionError,
    input_paths,
    load_rig,
    load_true_rig,
    print_summary,
    progress,
    typed,
    write_file,
    write_files,
)

SCENARIOS = ("step", "square", "sine", "ramp", "csv", "engage", "abs", "clutch-launch")
#: The scenarios that run the whole actuator (its supervisor and stroke phase).
ACTUATOR_SCENARIOS = ("engage", "abs", "clutch-launch")

#: Exit status of a run that ended in a fault (bad input exits with 2).
FAULT_EXIT = 3

#: simulate's scenario options: (flags, destination, default, scenarios, help).
SCENARIO_OPTIONS: tuple[tuple[tuple[str, ...], str, Any, tuple[str, ...], str], ...] = (
    (("--freq-hz", "--freq"), "freq", 1.0, ("sine", "square"),
     "sine or square frequency [Hz] (default 1)"),
    (("--initial-kN",), "initial_kN", None, ("step", "ramp"),
     "step/ramp start [kN] (default: the preload)"),
    (("--final-kN",), "final_kN", 3.5, ("step", "ramp"),
     "step/ramp end [kN] (default 3.5 at the paper's rig*)"),
    (("--t-step-s", "--t-step"), "t_step", 0.05, ("step", "ramp"),
     "step/ramp start time [s] (default 0.05)"),
    (("--ramp-s",), "ramp_s", 0.2, ("ramp",), "ramp duration [s] (default 0.2)"),
    (("--mean-kN",), "mean_kN", 3.0, ("sine",), "sine mean [kN] (default 3*)"),
    (("--amplitude-kN",), "amplitude_kN", 1.0, ("sine",), "sine amplitude [kN] (default 1*)"),
    (("--low-kN",), "low_kN", 2.0, ("square",), "square low level [kN] (default 2*)"),
    (("--high-kN",), "high_kN", 4.0, ("square",), "square high level [kN] (default 4*)"),
)
#: simulate's engage options: (flags, destination, default, help); engage only.
ENGAGE_OPTIONS: tuple[tuple[tuple[str, ...], str, Any, str], ...] = (
    (("--target-force-kN",), "target_force_kN", None, "clamp force to reach [kN] (default: "
                                                        "the rig's experiments.engage_target)"),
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
    """The option's value, or its default (recorded in ``args.defaults_used``, so that an
    error about it names the option the user did not give)."""
    value = getattr(args, dest, None)
    if value is None:
        vars(args).setdefault("defaults_used", {})[dest] = default
        return default
    return value


def _refuse_unused(args: argparse.Namespace, argv: Sequence[str]) -> None:
    """Refuse options that do not act on the chosen scenario or controller."""
    scenario = args.scenario
    for flags, dest, _, scenarios, _ in SCENARIO_OPTIONS:
        if _given(args, dest) and scenario not in scenarios:
            raise OptionError(f"{typed(flags, argv) or flags[0]} applies to --scenario "
                              f"{' or '.join(scenarios)} only (got --scenario {scenario})")
    engage_only = [(flags, d) for flags, d, _, _ in ENGAGE_OPTIONS] + [
        (("--release",), "release"), (("--inject",), "inject"), (("--inject-at",), "inject_at")]
    for flags, dest in engage_only:
        given = getattr(args, dest, None) is not None if dest == "release" else \
            _given(args, dest)
        if given and scenario != "engage":
            flag = "--no-release" if dest == "release" and args.release is False else flags[0]
            raise OptionError(f"{flag} applies to --scenario engage only (got --scenario "
                              f"{scenario})")
    for flags, dest in ((("--speed-kmh",), "speed_kmh"), (("--road",), "road"),
                        (("--tyre",), "tyre")):
        if _given(args, dest) and scenario != "abs":
            raise OptionError(f"{flags[0]} applies to --scenario abs only (got --scenario "
                              f"{scenario})")
    if _given(args, "reference") and scenario != "csv":
        raise OptionError(f"--reference applies to --scenario csv only (got --scenario "
                                  f"{scenario})")
    name = args.controller or "mpc"
    e = entry(name)
    if scenario in ACTUATOR_SCENARIOS and not e.hands_over:
        raise OptionError(f"--controller {name} does not apply to --scenario {scenario}: it "
                          "cannot take over from the stroke phase at the latched voltage")
    for dest, acts in (("lam", e.uses_lam), ("horizon", e.uses_horizon)):
        if _given(args, dest) and not acts:
            raise OptionError(f"--{dest} does not apply to --controller {name} "
                                      f"(it has no {'lambda' if dest == 'lam' else 'horizon'})")


def _table(args: argparse.Namespace, rig: RigParams) -> dict[str, Any]:
    """The scenario table of the options (:mod:`twostage.sim.scenario`): the levels given, or
    their defaults -- the paper's, mapped to the rig's class -- recorded in
    ``args.defaults_used``."""
    table: dict[str, Any] = {"kind": args.scenario}
    for _, dest, default, scenarios, _ in SCENARIO_OPTIONS:
        if args.scenario not in scenarios:
            continue
        if default is not None and dest.endswith("_kN"):  # a paper level, at the rig's class
            default = scenario.mapped({dest: default}, rig)[dest]
        value = _option(args, dest, default)
        if value is not None:
            table[dest] = value
    return table


def _reference(args: argparse.Namespace, rig: RigParams) -> tuple[Any, float, dict[str, Any]]:
    """The scenario's reference [N], its duration [s] and its table (None for a csv)."""
    if args.scenario == "csv":
        if args.reference is None:
            raise OptionError("--scenario csv needs --reference FILE.csv "
                                      "(columns t_s, reference_kN)")
        from ..io import read_reference_csv

        ref: Any = read_reference_csv(args.reference)
        default = float(ref.times[-1])
        table: dict[str, Any] = {}
    else:
        table = _table(args, rig)
        ref = scenario.reference(table, rig)
        default = scenario.periods_duration(table)
    longest = MAX_SAMPLES * rig.controller.dt
    if args.duration is None and default > longest:
        raise OptionError(f"--scenario {args.scenario}: its default duration (a few periods) is "
                          f"{default:g} s, beyond the longest run, {longest:g} s: give "
                          "--duration-s")
    duration = args.duration if args.duration is not None else default
    if table:
        table["duration"] = duration
    return ref, duration, table


def _model_block(rig: RigParams, ctl: Any = None, name: str | None = None) -> dict[str, Any]:
    """The JSON ``model`` block: the nominal model and the controller's design; ``horizon``
    and ``lam`` are null for a controller (``name``) that has none (a PID, a user's own)."""
    from ..linear import ForceModel

    law = getattr(ctl, "law", None)
    e = entry(name) if name is not None else None
    return {
        "state": ["x_m", "xdot_m_per_s"],
        **ForceModel.from_rig(rig).summary(),
        "C_units": "kN per state unit (kN/m, kN s/m)",
        "horizon": law.horizon if law is not None else None
        if e is not None and not e.uses_horizon else rig.controller.horizon,
        "lam": law.lam if law is not None else None
        if e is not None and not e.uses_lam else rig.controller.lam,
        "u_min_V": rig.piezo.u_min,
        "u_max_V": rig.piezo.u_max,
        "cost": "J = ||R - Y||^2 + lam ||dU||^2, Y in kN, U in V (eq. 19)",
    }


def _run_files(args: argparse.Namespace, result: Any, payload: dict[str, Any]) -> None:
    """Write ``--csv``, ``--json``, ``--plot``, ``--mat`` and, with ``--out DIR``, the first
    three there (and run.mat with ``--mat``)."""
    from ..io import csv_text, json_text

    files: dict[str, bytes | str] = {"run.csv": csv_text(result.columns()),
                                     "run.json": json_text(payload)}
    if args.plot or args.out:
        from ..plotting import figure_bytes, to_png

        fig = result.plot()
        files["run.png"] = to_png(fig)
        if args.plot:  # in the format its suffix names (checked before the run; -: PNG)
            files["plot"] = files["run.png"] if args.plot == "-" else \
                figure_bytes(fig, str(args.plot))
    if args.mat:
        from ..sim.tables import mat_bytes

        files["run.mat"] = mat_bytes(result.columns())
    protect = input_paths(args)
    for path, name in ((args.csv, "run.csv"), (args.json, "run.json"), (args.plot, "plot"),
                       (args.mat, "run.mat")):
        if path:
            write_file(path, files[name], protect=protect)
    files.pop("plot", None)
    if args.out:
        write_files(args.out, files, last="run.json", protect=protect)


def cmd_engage(args: argparse.Namespace, rig: RigParams) -> int:
    """``twostage simulate --scenario engage``: a whole engagement, RELEASED to RELEASED."""
    from ..sim.engage import PowerLoss, inject, with_contact_stiffness

    # the rig's own engagement target when none is given (the preset's: brake 10 kN,
    # brake-front 25 kN, the clutch 4 kN)
    target = args.target_force_kN if args.target_force_kN is not None \
        else rig.experiments.engage_target / 1e3
    truth, overrides = load_true_rig(args, rig)
    plant_rig = truth.replace_dotted({"load.gap": args.gap_mm * 1e-3}) \
        if args.gap_mm is not None else truth
    if args.stiffness_scale is not None:
        plant_rig = with_contact_stiffness(plant_rig, args.stiffness_scale)
    faults: tuple[Any, ...] = ()
    if args.inject is not None:
        plant_rig, faults = inject(args.inject, plant_rig)
    if args.inject_at is not None and args.inject != "power-loss":
        raise OptionError("--inject-at applies to --inject power-loss only")
    power_loss = PowerLoss.at(args.inject_at or "hold") if args.inject == "power-loss" \
        else None
    hold = _option(args, "hold_s", 0.3)
    name = args.controller or "mpc"
    result = run({"kind": "engage", "target_kN": target, "hold_s": hold}, name, rig,
                 plant_rig, rig.simulation.seed, lam=args.lam, horizon=args.horizon,
                 release=args.release is not False, faults=faults, power_loss=power_loss,
                 max_duration=args.duration).result
    metrics = result.metrics()
    _run_files(args, result, {
        "twostage_version": __version__,
        "scenario": {"name": "engage", "controller": name, "target_force_kN": target,
                     "hold_s": hold,
                     "release": args.release is not False, "inject": args.inject,
                     "inject_at": None if power_loss is None else args.inject_at or "hold",
                     "true_gap_mm": plant_rig.load.gap * 1e3,
                     "stiffness_scale": args.stiffness_scale or 1.0,
                     "seed": rig.simulation.seed},
        "metrics": metrics,
        "transitions": result.transition_log(),
        "model": _model_block(rig, result, name),
        "rig": to_dict(rig),
        "true_rig": to_dict(plant_rig),
        "true_overrides": overrides,
    })
    summary = {k: metrics[k] for k in ("contact_time_s", "detection_delay_s", "preload_kN",
                                       "engagement_time_s", "apply_time_s",
                                       "preload_error_pct", "release_time_s",
                                       "final_phase", "fault")}
    summary.update({k: metrics[k] for k in ("power_loss_time_s", "residual_clamp_kN",
                                            "residual_brake_torque_Nm",
                                            "release_after_power_loss_s") if k in metrics})
    print_summary(args, {"metrics": summary})
    if result.fault is not None:
        print(f"twostage: fault: {result.fault.name}: {result.fault.message}", file=sys.stderr)
        return FAULT_EXIT
    return 0


def cmd_application(args: argparse.Namespace, rig: RigParams) -> int:
    """``--scenario abs`` and ``--scenario clutch-launch``: the actuator in its application."""
    name = args.controller or "mpc"
    truth, overrides = load_true_rig(args, rig)
    say = progress(args, "twostage simulate: ")
    start = time.perf_counter()

    if args.scenario == "abs":
        if args.tyre is not None:
            rig = rig.replace_dotted({"vehicle.tyre": args.tyre})
        speed = _option(args, "speed_kmh", 100.0)
        road = _option(args, "road", "dry")
        say(f"ABS stop from {speed:g} km/h on {road}")
        result: Any = run({"kind": "abs", "road": road, "speed_kmh": speed}, name, rig, truth,
                          rig.simulation.seed, lam=args.lam, horizon=args.horizon,
                          max_duration=args.duration).result
        scenario = {"name": "abs", "controller": name, "speed_kmh": speed, "road": road,
                    "tyre": rig.vehicle.tyre}
        shown: tuple[str, ...] = (
            "stopping_distance_m", "ideal_stopping_distance_m", "locked_wheel_distance_m",
                 "stop_ratio_to_ideal", "mean_deceleration_mps2", "slip_rms",
                 "actuator_cycles", "actuator_limited", "fault")
    else:
        say("clutch launch (engine, clutch, driveline and the actuator)")
        result = run({"kind": "clutch-launch"}, name, rig, truth, rig.simulation.seed,
                     lam=args.lam, horizon=args.horizon, max_duration=args.duration).result
        scenario = {"name": "clutch-launch", "controller": name}
        shown = ("engagement_time_s", "peak_jerk_mps3", "friction_energy_J", "engine_stalled",
                 "fault")
    say(f"simulated {result.engagement.t[-1]:.2f} s in {time.perf_counter() - start:.1f} s")
    metrics = result.metrics()
    _run_files(args, result, {
        "twostage_version": __version__, "scenario": scenario, "metrics": metrics,
        "transitions": result.engagement.transition_log(), "model": _model_block(rig, None, name),
        "rig": to_dict(rig),
        **({"true_rig": to_dict(truth), "true_overrides": overrides} if overrides else {}),
    })
    print_summary(args, {"metrics": {k: metrics[k] for k in shown}})
    for note in metrics.get("actuator_notes", []) if not getattr(args, "quiet", False) else []:
        print(f"twostage: note: {note}", file=sys.stderr)  # -q silences notes, never errors
    fault = result.engagement.fault
    if fault is not None:
        print(f"twostage: fault: {fault.name}: {fault.message}", file=sys.stderr)
        return FAULT_EXIT
    return 0


def cmd_simulate(args: argparse.Namespace) -> int:
    """``twostage simulate``: one run; writes --csv, --json, --plot (or --out DIR)."""
    _refuse_unused(args, args.argv)
    rig = load_rig(args)
    if args.scenario == "engage":
        return cmd_engage(args, rig)
    if args.scenario in ("abs", "clutch-launch"):
        return cmd_application(args, rig)
    ref, duration, table = _reference(args, rig)
    name = args.controller or "mpc"
    truth, overrides = load_true_rig(args, rig)
    seed = rig.simulation.seed
    if table:  # the one row runner (a bench model identified on the truth, as compare does)
        out = run(table, name, rig, truth, seed, lam=args.lam, horizon=args.horizon,
                  name=entry(name).label)
        ctl, result = out.controller, out.result
    else:  # a reference from a file: the same run, on a reference no table describes
        from ..rows import bench_model
        from ..sim import simulate

        ctl = make_controller(name, rig, lam=args.lam, horizon=args.horizon,
                              pi_model=bench_model(name, rig, truth))
        result = simulate(rig, ctl, ref, duration=duration, name=entry(name).label,
                          truth=truth, seed=seed)
    law = getattr(ctl, "law", None)
    if law is not None:
        result = dataclasses.replace(
            result, controller=f"{entry(name).label} (lambda = {law.lam:g}, N = {law.horizon})")
    metrics = result.metrics()
    _run_files(args, result, {
        "twostage_version": __version__,
        "scenario": {"name": args.scenario, "duration_s": duration,
                     "plant": truth.simulation.plant, "controller": name,
                     "seed": rig.simulation.seed, "io_delay": truth.timing.io_delay,
                     # the reference's levels as run (a default mapped to the rig's class)
                     **{k: v for k, v in table.items() if k.endswith("_kN")}},
        "metrics": metrics,
        "model": _model_block(rig, ctl, name),
        "rig": to_dict(rig),
        **({"true_rig": to_dict(truth), "true_overrides": overrides} if overrides else {}),
    })
    print_summary(args, {"metrics": metrics})
    return 0
