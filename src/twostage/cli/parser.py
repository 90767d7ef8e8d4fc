"""The argument parser of ``twostage`` and its subcommands: one scheme of option names."""

from __future__ import annotations

import argparse
import os
from collections.abc import Sequence
from typing import NoReturn

from .. import __version__
from .._version import install_hint
from ..control.catalog import CATALOG, NAMES
from ..sim.engage import INJECTIONS, POWER_LOSS_AT
from .commands import (
    EXPORT_CONTROLLERS,
    TUNE_CONTROLLERS,
    cmd_analyze,
    cmd_compare,
    cmd_export_c,
    cmd_export_fmu,
    cmd_identify,
    cmd_params,
    cmd_reproduce,
    cmd_robustness,
    cmd_size,
    cmd_sweep,
    cmd_tune,
)
from .simulate import ENGAGE_OPTIONS, SCENARIO_OPTIONS, SCENARIOS, cmd_simulate


def _config_option(p: argparse.ArgumentParser, text: str = "rig parameters (see "
                                                          "'twostage params')") -> None:
    from ..presets import RIG_PRESETS

    p.add_argument("--config", metavar="FILE.toml", help=text)
    p.add_argument("--preset", choices=tuple(RIG_PRESETS),
                   help="a whole actuator design, applied before --config: clutch = the "
                        "paper's 4 kN rig (the defaults), brake = a 10 kN disc brake at a "
                        "0.2 mm running clearance on 48 V, brake-front = a 25 kN front-axle "
                        "brake (docs/parameters.md)")


def _true_options(p: argparse.ArgumentParser) -> None:
    from ..presets import TRUE_PRESETS

    p.add_argument("--true-config", metavar="FILE.toml",
                   help="overrides applied to the simulated rig only (any keys of 'twostage "
                        "params'); the controllers are designed from --config")
    p.add_argument("--true-preset", choices=tuple(TRUE_PRESETS),
                   help="a named simulated truth, applied before --true-config: realistic = "
                        "one sample of I/O delay, a 500 Hz load cell, a 16-bit ADC, creep, "
                        "the stiffening pad (docs/parameters.md)")


def _out_option(p: argparse.ArgumentParser, default: str | None, what: str) -> None:
    p.add_argument("--out", default=default, required=default is None, metavar="DIR",
                   help=f"folder for {what}" + (f" (default ./{default})" if default else ""))


def _controller_help(names: Sequence[str]) -> str:
    return "; ".join(f"{n}: {CATALOG[n].summary}" for n in names)


#: How --controller names a controller of the user's.
YOURS = ("; or module:ClassOrFactory (a twostage.Controller of yours, e.g. "
         "examples.my_controller:MyController, imported from the current directory) or an "
         "installed plug-in's name (entry points 'twostage.controllers')")


def controller_name(name: str) -> str:
    """An argparse type: a built-in controller's name, ``module:ClassOrFactory`` or an
    installed plug-in's name, loaded now so that a bad one fails before any work."""
    from ..control.catalog import entry
    from ..errors import ParameterError

    try:
        entry(name)
    except ParameterError as exc:
        raise argparse.ArgumentTypeError(str(exc)) from None
    return name


class Parser(argparse.ArgumentParser):
    """argparse, with its errors on one line (``twostage simulate: error: ...``), exit 2."""

    def error(self, message: str) -> NoReturn:
        self.exit(2, f"{self.prog}: error: {message} (see {self.prog} --help)\n")


def build_parser() -> argparse.ArgumentParser:
    """The argument parser of the ``twostage`` command and its subcommands."""
    parser = Parser(
        prog="twostage", description="Control of two-stage (DC motor + piezo) actuators.")
    parser.add_argument("--version", action="version", version=f"twostage {__version__}")
    sub = parser.add_subparsers(dest="command", required=True)

    p = sub.add_parser("params", help="print the full parameter set as TOML")
    _config_option(p)
    p.set_defaults(func=cmd_params)

    p = sub.add_parser("simulate", help="simulate one closed-loop (or open-loop) run")
    _config_option(p)
    p.add_argument("--scenario", choices=SCENARIOS, default="step")
    p.add_argument("--controller", type=controller_name, metavar="NAME",
                   help="the controller (default mpc): " + _controller_help(NAMES) + YOURS)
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
    p.add_argument("--io-delay", type=float, dest="io_delay", metavar="SAMPLES",
                   help="I/O and computation delay [samples, 0-2]: the voltage computed at "
                        "sample k acts from (k + SAMPLES) T (sets timing.io_delay)")
    _true_options(p)
    p.add_argument("--noise-N", type=float, dest="noise_N", metavar="N",
                   help="load-cell noise standard deviation [N]")
    p.epilog = ("* a force level's default is the paper's (clutch) level, mapped to the rig's "
                "class by its [experiments] table: under --preset brake 3.5 kN becomes "
                "10.5 kN (3.5 kN + 2 F); --json's scenario block records the levels run.")
    for flags, dest, _, scenarios, text in SCENARIO_OPTIONS:
        p.add_argument(*flags, type=float, dest=dest, help=f"{text}; --scenario "
                                                           f"{'/'.join(scenarios)}")
    p.add_argument("--reference", metavar="FILE.csv",
                   help="reference for --scenario csv (columns t_s, reference_kN)")
    g = p.add_argument_group("engage scenario (the whole two-stage engagement)")
    for flags, dest, _, text in ENGAGE_OPTIONS:
        g.add_argument(*flags, type=float, dest=dest, metavar="X", help=text)
    rel = g.add_mutually_exclusive_group()
    rel.add_argument("--release", action="store_const", const=True, default=None,
                     help="release after the hold and back off to the home gap (the "
                          "default)")
    rel.add_argument("--no-release", dest="release", action="store_const", const=False,
                     help="end the run clamped, at the end of the hold")
    g.add_argument("--inject", choices=tuple(INJECTIONS),
                   help="simulate a fault: " + "; ".join(
                       f"{k}: {v}" for k, v in INJECTIONS.items()).replace("%", "%%"))
    g.add_argument("--inject-at", choices=tuple(POWER_LOSS_AT),
                   help="--inject power-loss: when the board net is lost (default hold)")
    from ..vehicle.tyre import ROADS

    g = p.add_argument_group("abs and clutch-launch scenarios (the actuator in its "
                             "application, docs/application.md)")
    g.add_argument("--speed-kmh", dest="speed_kmh", type=float, metavar="V",
                   help="abs: initial speed [km/h] (default 100)")
    g.add_argument("--road", choices=ROADS,
                   help="abs: the road (default dry; mu-jump: dry, then ice from "
                        "vehicle.mu_jump_time; mu-split-free: the braked side on ice, the "
                        "other at the dry peak)")
    g.add_argument("--tyre", choices=("burckhardt", "pacejka"),
                   help="abs: the tyre model (default: vehicle.tyre, burckhardt)")
    p.add_argument("--csv", metavar="OUT.csv", help="write the time series")
    p.add_argument("--json", metavar="OUT.json", help="write metrics and the model")
    p.add_argument("--plot", metavar="OUT.png", help="write a plot of the run, in the format "
                   "its suffix names: .png, .pdf or .svg")
    p.add_argument("--mat", metavar="OUT.mat",
                   help="write the time series as a MATLAB file (one variable per CSV column, "
                        "the same names)")
    p.add_argument("--out", metavar="DIR", help="write run.csv, run.json and run.png there")
    p.set_defaults(func=cmd_simulate)

    p = sub.add_parser("compare", help="the controllers on the same scenarios: table, plots")
    _config_option(p)
    _out_option(p, "twostage-compare", "compare.html, compare.csv, compare.json, figures")
    p.add_argument("--controller", nargs="+", type=controller_name, metavar="NAME",
                   help="the controllers to compare (default: all of " + ", ".join(NAMES)
                        + ")" + YOURS)
    from ..experiments.compare import SCENARIO_KEYS

    p.add_argument("--scenario", nargs="+", choices=SCENARIO_KEYS, metavar="KEY",
                   help="the scenarios (default: all of " + ", ".join(SCENARIO_KEYS) + ")")
    p.add_argument("--no-tune", action="store_true", help="skip the tuner example")
    p.add_argument("--no-application", action="store_true",
                   help="skip the ABS stops and clutch launches (docs/application.md)")
    _true_options(p)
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
    p.add_argument("--controller", type=controller_name, metavar="NAME",
                   help="the controller every scenario runs (default: the spec's [scenario] "
                        "controller, else mpc): " + ", ".join(NAMES) + YOURS)
    p.set_defaults(func=cmd_sweep)

    p = sub.add_parser("robustness", help="every controller over an uncertainty set: "
                                          "percentiles, claims, worst cases (resumable)")
    p.add_argument("--set", metavar="SET.toml",
                   help="the uncertainty set: a file, or a shipped set's name (default: "
                        "the clutch-class 'default'; 'brake': the disc brake, its hot stack, "
                        "the pads' friction and an ABS stop; --print-set shows them)")
    _out_option(p, "twostage-robustness", "robustness.parquet, summary.json, report.html")
    p.add_argument("--controller", nargs="+", type=controller_name, metavar="NAME",
                   help="controllers to score (default: the set's): "
                        + ", ".join(NAMES) + YOURS)
    p.add_argument("--samples", type=int, metavar="K", help="rigs drawn (default: the set's)")
    p.add_argument("--seed", type=int, metavar="S", help="the draw's and the noise's seed "
                                                        "(default: the set's)")
    p.add_argument("--workers", type=int, default=max(1, os.cpu_count() or 1),
                   help="local processes, or Dask workers (default: the CPU count)")
    g = p.add_mutually_exclusive_group()
    g.add_argument("--scheduler", metavar="ADDRESS", help="a Dask scheduler (tcp://host:8786)")
    g.add_argument("--dask", action="store_true", help="a Dask local cluster of --workers")
    p.add_argument("--no-worst-case", action="store_true",
                   help="skip the differential-evolution worst-case search")
    p.add_argument("--worst-popsize", type=int, default=4, metavar="P",
                   help="population per searched parameter of the search (default 4)")
    p.add_argument("--worst-iterations", type=int, default=5, metavar="G",
                   help="generations of the search (default 5)")
    p.add_argument("--print-set", action="store_true",
                   help="print a shipped set (the default, or --set brake) and exit")
    p.add_argument("--replay", type=int, metavar="ID",
                   help="write --out/replay-ID/ (nominal.toml, true.toml) and print the "
                        "'twostage simulate' command that runs row ID again")
    p.set_defaults(func=cmd_robustness)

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

    p = sub.add_parser("export-fmu", help="the controller, the plant or the whole actuator as "
                                          "an FMI 2.0 co-simulation FMU (docs/fmi.md)")
    _config_option(p)
    p.add_argument("--what", required=True, choices=("controller", "plant", "actuator"),
                   help="controller: the exported MPC (force and preview in, U out); plant: "
                        "the force-phase plant (U in, force out); actuator: the whole "
                        "actuator with its supervisor (reference, engage, release in; "
                        "force, phase, current, fault out)")
    _out_option(p, None, "twostage_<what>.fmu")
    p.add_argument("--fmi", type=int, choices=(2, 3), default=2,
                   help="the FMI version (2; 3 is not built yet)")
    p.add_argument("--lam", type=float, help="lambda of eq. (19) [kN^2/V^2] (controller, "
                                             "actuator; default: config)")
    p.add_argument("--horizon", type=int, help="horizon N (controller, actuator; default: "
                                               "config)")
    p.add_argument("--constrained", action="store_true",
                   help="the constrained MPC (voltage and slew bounds; controller)")
    _true_options(p)
    p.set_defaults(func=cmd_export_fmu)

    p = sub.add_parser("identify", help="fit the model to bench logs and write a rig config")
    _config_option(p, "base parameters for what the logs do not determine")
    p.add_argument("--step", required=True, metavar="STEP.csv",
                   help="step or square-wave test: time, voltage on the stack, load cell "
                        "(optional displacement); CSV, MATLAB .mat or MDF4 .mf4 (asammdf: "
                        + install_hint("mdf") + ")")
    p.add_argument("--sine", action="append", metavar="SINE.csv",
                   help="sine test for the hysteresis fit (repeatable; CSV, .mat or .mf4)")
    p.add_argument("--out", required=True, metavar="DIR",
                   help="folder for rig.toml and the report (identify.html, identify.json, "
                        "figures); a path ending in .toml is the earlier form: the config "
                        "file alone")
    p.add_argument("--report", metavar="DIR", help="write the report into DIR instead")
    p.add_argument("--units", nargs="+", metavar="QUANTITY=UNIT",
                   help="units of columns without one, e.g. t=ms force=kN voltage=V")
    p.add_argument("--voltage-timing", choices=("auto", "applied", "command"), default="auto",
                   help="the voltage column's timing against the force: applied = row k "
                        "holds the voltage applied over the sample that ended at t_k (a "
                        "driver's report, the simulator's voltage_applied_V); command = row k "
                        "holds the voltage commanded from t_k on (a DAQ logging its DAC "
                        "output); auto (default) = fitted from a voltage that jumps, applied "
                        "for one that ramps (docs/identification.md)")
    p.set_defaults(func=cmd_identify)

    p = sub.add_parser("analyze", help="the MPC as a linear controller: loop transfer "
                                       "function, margins, sensitivity peaks, poles, Bode "
                                       "and Nyquist plots")
    _config_option(p)
    p.add_argument("--lam", type=float, help="lambda of eq. (19) [kN^2/V^2] (default: config)")
    p.add_argument("--horizon", type=int, help="horizon N (default: config)")
    _out_option(p, None, "analysis.json, analysis.csv, bode.png and nyquist.png")
    p.set_defaults(func=cmd_analyze)

    p = sub.add_parser("size", help="search motor, gear, screw, stack and amplifier for a "
                                    "clamp force and an apply time; verified designs")
    p.add_argument("--clamp-kN", dest="clamp_kN", type=float, required=True, metavar="F",
                   help="clamp force to reach [kN]")
    p.add_argument("--apply-time-s", dest="apply_time_s", type=float, required=True,
                   metavar="T", help="longest time from the engage command to the clamp "
                                     "+-2 %% [s]")
    p.add_argument("--gap-mm", dest="gap_mm", type=float, nargs=2, metavar=("LO", "HI"),
                   help="smallest and largest pad-rotor gap to close [mm] (default 2 3)")
    p.add_argument("--supply-V", dest="supply_V", type=float, metavar="V",
                   help="motor supply voltage [V] (default: the base rig's)")
    p.add_argument("--max-verify", type=int, default=24, metavar="K",
                   help="designs verified by simulated engagements (default 24)")
    _config_option(p, "the application (pad, caliper, sensors) the parts are sized for; "
                      "default --preset brake")
    _out_option(p, None, "designs.json, design-<k>.toml and report.html")
    p.set_defaults(func=cmd_size, preset="brake")

    p = sub.add_parser("reproduce", help="run the paper's experiments and write a report")
    _config_option(p)
    _true_options(p)
    _out_option(p, "twostage-report", "the report")
    p.add_argument("--workers", type=int, default=max(1, os.cpu_count() or 1),
                   help="processes: the application's runs and the figures go to a pool of "
                        "this many beside this one (default: the CPU count; 1: all here). "
                        "The report is the same")
    p.set_defaults(func=cmd_reproduce)
    for command in sub.choices.values():  # one meaning in every command
        command.add_argument("-q", "--quiet", action="store_true",
                             help="no progress and no notes on standard error (warnings "
                                  "and errors are still printed)")
    return parser
