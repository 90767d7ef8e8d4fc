"""FMI 2.0 co-simulation FMUs of the controller and the force-phase plant (``twostage
export-fmu``).

An FMU is a zip file: ``modelDescription.xml`` (every variable with its unit and
description), ``sources/`` (the C of a source FMU: the FMI glue, the model, the FMI 2.0
standard headers) and ``binaries/<platform>/twostage_<what>.so`` built from those sources
with the system's C compiler (``$CC``, else cc, gcc or clang). The C is shipped with the package
(``twostage/export/csrc/fmu/``); only the data headers are generated, every number with 17
significant digits, so the same options give the same sources (and the same archive: sorted
entries, fixed dates). The GUID is a hash of the sources and the variables.

- ``controller``: :func:`twostage.export.export_c`'s MPC behind the FMI interface, with the
  simulator's state estimate (the force in, kN): :func:`controller_variables`.
- ``plant``: :class:`twostage.plant.HystereticPlant` in C -- amplifier rails and slew
  limit, Bouc-Wen, Prandtl-Ishlinskii or no hysteresis, eq. (8) with its exact
  first-order-hold integration, the linear output map: :func:`plant_variables`. Its
  one-substep map (``Phi_h``, ``g0``, ``g1``) comes from the same matrix exponential as
  the Python plant's.
- ``actuator``: :class:`twostage.control.Supervisor` (with the paper's MPC, handed the
  measured preload) driving :class:`twostage.plant.actuator.TwoStagePlant` in C (DC motor,
  stick-slip screw, return spring, stack and pad), ideal sensors:
  :data:`ACTUATOR_VARIABLES`.

``docs/fmi.md`` shows how to import them and a complete FMPy closed loop.
"""

from __future__ import annotations

import hashlib
import io
import platform
import subprocess
import sys
import tempfile
import uuid
import zipfile
from importlib import resources
from pathlib import Path
from typing import Any
from xml.sax.saxutils import escape

from .._version import __version__
from ..control.law import ControlLaw
from ..errors import ParameterError, TwostageError
from ..params import RigParams
from .c import export_c

#: What ``--what`` builds.
KINDS = ("controller", "plant", "actuator")
#: FMI 2.0 standard headers shipped in ``csrc/fmi2`` (2-clause BSD, Modelica Association).
FMI2_HEADERS = ("fmi2Functions.h", "fmi2FunctionTypes.h", "fmi2TypesPlatform.h")
#: Units of the variables, as FMI base units (kg, m, s, A exponents and a factor).
UNITS: dict[str, dict[str, float]] = {
    "V": {"kg": 1, "m": 2, "s": -3, "A": -1},
    "kN": {"kg": 1, "m": 1, "s": -2, "factor": 1000.0},
    "m": {"m": 1},
    "m/s": {"m": 1, "s": -1},
    "A": {"A": 1},
    "1": {},
}


class FMUBuildError(TwostageError):
    """The system's C compiler could not build the FMU's binary (its output attached)."""


def _real(name: str, vr: int, causality: str, unit: str, description: str,
          start: float | None = None, variability: str = "continuous",
          initial: str | None = None) -> dict[str, object]:
    return {"name": name, "vr": vr, "causality": causality, "unit": unit, "type": "Real",
            "description": description, "start": start, "variability": variability,
            "initial": initial}


def controller_variables(horizon: int) -> list[dict[str, object]]:
    """The controller FMU's variables (value references as ``fmu_controller.c`` has them).

    Parameters
    ----------
    horizon : int
        N, the preview's length.
    """
    out = [_real("force_measured_kN", 0, "input", "kN",
                 "the load cell's reading at the step's start t_k (the total force)",
                 start=0.0)]
    out += [_real(f"r_{i}_kN", 1 + i, "input", "kN",
                  f"the reference force for sample k+{i + 1} (the preview; total force)",
                  start=0.0) for i in range(horizon)]
    out.append(_real("u_V", 1000, "output", "V",
                     "U_k, the stack voltage to hold over [t_k, t_k + T]; apply it over the "
                     "same step", variability="discrete", initial="exact", start=0.0))
    out.append({"name": "status", "vr": 1001, "causality": "output", "type": "Integer",
                "unit": None, "variability": "discrete", "initial": "exact", "start": 0,
                "description": "0 ok; 1 a non-finite input (U_k held); 2 the QP did not "
                               "converge (a clipped, feasible move)"})
    return out


def plant_variables(rig: RigParams) -> list[dict[str, object]]:
    """The plant FMU's variables (value references as ``fmu_plant.c`` has them).

    Parameters
    ----------
    rig : RigParams
        The simulated rig (the force output's start value is its preload).
    """
    return [
    _real("u_V", 0, "input", "V", "the voltage command, held over the step (clipped to the "
          "rails, slew-limited by the amplifier)", start=0.0),
    _real("force_kN", 1, "output", "kN", "the clamp force F = preload + K_F x",
          initial="exact", start=rig.load.preload / 1e3),
    _real("x_m", 2, "output", "m", "the state x of eq. (8) (stack displacement-equivalent)",
          initial="exact", start=0.0),
    _real("xdot_m_per_s", 3, "output", "m/s", "its rate x'", initial="exact", start=0.0),
    _real("voltage_applied_V", 4, "output", "V",
          "the amplifier's output, the voltage on the stack", initial="exact", start=0.0),
    ]


def _integer(name: str, vr: int, description: str) -> dict[str, object]:
    return {"name": name, "vr": vr, "causality": "output", "type": "Integer", "unit": None,
            "variability": "discrete", "initial": "exact", "start": 0,
            "description": description}


def _boolean(name: str, vr: int, description: str) -> dict[str, object]:
    return {"name": name, "vr": vr, "causality": "input", "type": "Boolean", "unit": None,
            "variability": "discrete", "initial": None, "start": "false",
            "description": description}


#: The actuator FMU's tunable parameters: (name, value reference, unit, the supervisor's
#: field, description). Each starts at the exported rig's value and accepts the field's own
#: range (:func:`tunable_range`: the modelDescription's min/max, the C's check); set between
#: communication steps, it acts from the next step.
ACTUATOR_TUNABLES = (
    ("fast_travel_m", 300, "m", "fast_travel", "the first engagement's fast travel at full "
     "voltage (before a kiss point is learned)"),
    ("kiss_margin_m", 301, "m", "kiss_margin", "the slow point's distance before the learned "
     "kiss point"),
    ("approach_voltage_V", 302, "V", "approach_voltage", "the motor's approach voltage"),
    ("release_voltage_V", 303, "V", "release_voltage", "the motor's back-off voltage"),
    ("preload_tolerance", 304, "1", "preload_tolerance", "the latched preload's relative "
     "tolerance"),
)


def tunable_range(field: str, rig: RigParams) -> tuple[float, float]:
    """The closed range ``supervisor.<field>`` accepts on ``rig`` -- its parameter spec, and
    the one cross-field rule on a tunable (``fast_travel`` below ``max_travel``, so at most
    the float just below it) -- which the FMU's tunable of that field accepts too.

    Parameters
    ----------
    field : str
        The supervisor's field.
    rig : RigParams
        The exported rig (its ``max_travel``).

    Returns
    -------
    tuple of float
        (lowest, highest).
    """
    import dataclasses
    import math

    from ..config.design import SupervisorParams

    accepted = next(f for f in dataclasses.fields(SupervisorParams)
                    if f.name == field).metadata["range"]
    if accepted.lo is None or accepted.hi is None or accepted.lo_open or accepted.hi_open:
        raise ParameterError(f"supervisor.{field}: an FMU tunable needs a closed range")
    hi = float(accepted.hi)
    if field == "fast_travel":  # SupervisorParams' rule: fast_travel < max_travel
        hi = min(hi, math.nextafter(rig.supervisor.max_travel, 0.0))
    return float(accepted.lo), hi


def actuator_variables(rig: RigParams) -> list[dict[str, object]]:
    """The actuator FMU's variables (value references as ``fmu_actuator.c`` has them): the
    reference and the discrete Boolean commands in, the tunable parameters at ``rig``'s
    supervisor values, the outputs.

    Parameters
    ----------
    rig : RigParams
        The exported rig (the parameters' start values).

    Returns
    -------
    list of dict
        One entry per variable, as :func:`model_description` writes them.
    """
    sp = rig.supervisor
    head = [
        _real("force_reference_kN", 0, "input", "kN", "the clamp force to engage to; while "
              "engaged, a new value moves the target (clipped to the stack's force range)",
              start=0.0),
        _boolean("engage", 1, "a rise (false to true) commands the engagement (to "
                 "force_reference_kN)"),
        _boolean("release", 2, "a rise (false to true) commands the release"),
    ]
    tunables = []
    for name, vr, unit, field, description in ACTUATOR_TUNABLES:
        lo, hi = tunable_range(field, rig)
        tunables.append({**_real(name, vr, "parameter", unit, f"{description}, in "
                                 f"[{lo:g}, {hi:g}]", start=float(getattr(sp, field)),
                                 variability="tunable", initial="exact"), "min": lo, "max": hi})
    return head + tunables + ACTUATOR_OUTPUTS


#: The actuator FMU's outputs.
ACTUATOR_OUTPUTS = [
    _real("force_kN", 100, "output", "kN", "the clamp force at the step's end",
          initial="exact", start=0.0),
    _real("motor_current_A", 101, "output", "A", "the motor current at the step's end",
          initial="exact", start=0.0),
    _real("motor_voltage_V", 102, "output", "V", "the motor voltage applied over the step "
          "(in the force squeeze's current mode, the current loop's mean voltage)",
          variability="discrete", initial="exact", start=0.0),
    _real("voltage_V", 103, "output", "V", "the stack voltage command applied over the step",
          variability="discrete", initial="exact", start=0.0),
    _real("position_m", 104, "output", "m", "the nut's position from home at the step's end",
          initial="exact", start=0.0),
    _real("preload_kN", 105, "output", "kN", "the preload the supervisor measured (0 before "
          "the hand-over to the force phase)", variability="discrete", initial="exact",
          start=0.0),
    _integer("phase", 200, "0 RELEASED, 1 STROKE, 2 FORCE, 3 HOLD, 4 RELEASE, 5 FAULT"),
    _integer("step", 201, "the step in STROKE or RELEASE: 0 none, 1 fast, 2 approach, "
             "3 brake, 4 squeeze, 5 settle, 6 unload, 7 back_off"),
    _integer("fault", 202, "0 none, 1 no_contact, 2 stall, 3 current_sensor, "
             "4 force_sensor, 5 unreachable_reference, 6 open_winding, 7 overtemperature, "
             "8 supply"),
]



#: The actuator FMU's variables at the default rig (:func:`actuator_variables`).
ACTUATOR_VARIABLES = actuator_variables(RigParams())


def _num(v: float) -> str:
    return repr(float(v))


def _source(name: str) -> str:
    return resources.files("twostage.export").joinpath("csrc", name).read_text(encoding="utf-8")


def plant_support(rig: RigParams, *, output_map: bool = True) -> None:
    """Refuse what the plant FMU does not model, naming the key and what it accepts
    (``output_map``: the plant FMU's linear output map; the actuator has the contact law)."""
    h = rig.hysteresis
    if h.model not in ("bouc-wen", "prandtl-ishlinskii", "none"):
        raise ParameterError(f"hysteresis.model = {h.model!r}: the plant FMU models "
                             "'bouc-wen', 'prandtl-ishlinskii' or 'none'")
    if h.model == "prandtl-ishlinskii" and h.prandtl_ishlinskii.rate_coefficient != 0.0:
        raise ParameterError("hysteresis.prandtl_ishlinskii.rate_coefficient = "
                             f"{h.prandtl_ishlinskii.rate_coefficient!r}: the plant FMU models "
                             "the rate-independent operator only (accepted: 0)")
    if h.creep.gamma != 0.0:
        raise ParameterError(f"hysteresis.creep.gamma = {h.creep.gamma!r}: the plant FMU has "
                             "no creep (accepted: 0)")
    if output_map and rig.load.force_law != "linear":
        raise ParameterError(f"load.force_law = {rig.load.force_law!r}: the plant FMU has the "
                             "linear output map only (accepted: 'linear')")


def stack_lines(rig: RigParams, *, output_map: bool = True) -> list[str]:
    """The ``STACK_*`` constants of ``piezo_stack.h``: the rig's force-phase stack (its
    amplifier, hysteresis and the one-substep first-order-hold map of eq. (8))."""
    from ..hysteresis import make_hysteresis
    from ..linear import continuous_matrices
    from ..plant.piezo import foh_substep

    plant_support(rig, output_map=output_map)
    p = rig.piezo
    dt, n = rig.controller.dt, rig.simulation.substeps
    h = dt / n
    phi, g0, g1 = foh_substep(*continuous_matrices(p.wn, p.zeta, p.beta), h)
    ideal = not rig.amplifier.enabled
    op = make_hysteresis(rig)
    kind = {"none": 0, "bouc-wen": 1, "prandtl-ishlinskii": 2}[rig.hysteresis.model]
    lines = [
        f"#define STACK_SAMPLE_TIME_S {_num(dt)}  /* T [s] */",
        f"#define STACK_SUBSTEPS {n}  /* integration substeps per sample */",
        f"#define STACK_SUBSTEP_S {_num(h)}  /* T / substeps [s] */",
        f"#define STACK_IDEAL_AMPLIFIER {int(ideal)}",
        f"#define STACK_SLEW_V_PER_S {_num(0.0 if ideal else rig.slew_rate)}",
        # the lower rail: u_min, or a hot stack's depoling limit above it
        f"#define STACK_U_MIN_V {_num(max(p.u_min, p.depoling_voltage))}",
        f"#define STACK_U_MAX_V {_num(p.u_max)}",
        f"#define STACK_HYSTERESIS {kind}  /* 0 none, 1 Bouc-Wen, 2 Prandtl-Ishlinskii */",
        "/* one substep of eq. (8) with a first-order-hold input: "
        "x+ = PHI x + G0 u_j + G1 u_(j+1) */",
        "static const double STACK_PHI[2][2] = {{" + f"{_num(phi[0, 0])}, {_num(phi[0, 1])}"
        + "}, {" + f"{_num(phi[1, 0])}, {_num(phi[1, 1])}" + "}};",
        f"static const double STACK_G0[2] = {{{_num(g0[0])}, {_num(g0[1])}}};",
        f"static const double STACK_G1[2] = {{{_num(g1[0])}, {_num(g1[1])}}};",
    ]
    if kind == 1:
        bw = rig.hysteresis.bouc_wen
        gain = op.gain  # type: ignore[attr-defined]
        lines += [f"#define BW_ALPHA {_num(bw.alpha)}", f"#define BW_B {_num(bw.b)}",
                  f"#define BW_G {_num(bw.g)}", f"#define BW_GAIN {_num(gain)}"]
    if kind == 2:
        r, w, gain = op.thresholds, op.weights, op.gain  # type: ignore[attr-defined]
        lines += [f"#define STACK_PI_PLAYS {len(r)}", f"#define PI_GAIN {_num(gain)}",
                  "static const double PI_R[] = {" + ", ".join(_num(v) for v in r) + "};",
                  "static const double PI_W[] = {" + ", ".join(_num(v) for v in w) + "};"]
    else:
        lines.append("#define STACK_PI_PLAYS 0")
    return lines


def plant_data(rig: RigParams, guid: str) -> str:
    """``fmu_plant_data.h``: the plant's numbers."""
    lines = [
        "/* fmu_plant_data.h -- generated by twostage " + __version__ + " (export-fmu --what "
        "plant): the rig's force-phase plant. Do not edit; export again. */",
        "#ifndef FMU_PLANT_DATA_H", "#define FMU_PLANT_DATA_H", "",
        f'#define MODEL_GUID "{guid}"',
        f"#define PLANT_PRELOAD_N {_num(rig.load.preload)}",
        f"#define PLANT_KF {_num(rig.force_per_displacement)}  /* K_F [N/m] */",
        *stack_lines(rig), "", "#endif", ""]
    return "\n".join(lines)


def actuator_support(rig: RigParams) -> None:
    """Refuse what the actuator FMU does not model, naming the key."""
    plant_support(rig, output_map=False)
    for key, value, ok in (("motor.sag_voltage", rig.motor.sag_voltage, 0.0),
                           ("sensor.offset", rig.sensor.offset, 0.0)):
        if value != ok:
            raise ParameterError(f"{key} = {value!r}: the actuator FMU does not model it "
                                 f"(accepted: {ok:g})")
    if rig.screw.seized:
        raise ParameterError("screw.seized = true: the actuator FMU does not model a seized "
                             "screw (accepted: false)")
    if rig.thermal.model:
        raise ParameterError("thermal.model = true: the actuator FMU has no thermal model "
                             "(accepted: false)")
    if rig.timing.io_delay:
        raise ParameterError(f"timing.io_delay = {rig.timing.io_delay!r}: the actuator FMU "
                             "applies its voltages over the sample they are computed for "
                             "(accepted: 0)")
    if rig.sensor.state_estimate != "difference":
        raise ParameterError(f"sensor.state_estimate = {rig.sensor.state_estimate!r}: the "
                             "actuator FMU estimates the state from the force (accepted: "
                             "'difference')")


def actuator_data(rig: RigParams, guid: str, plant_rig: RigParams | None = None) -> str:
    """``fmu_actuator_data.h``: the plant's (ACT_*, STACK_*) numbers from ``plant_rig``
    (default ``rig``) and the supervisor's (SUP_*) from the nominal ``rig``."""
    import math

    from ..control.supervisor import PLAUSIBLE_MARGIN, Supervisor
    from ..plant.actuator import motor_maps
    from ..plant.stroke import ContactLoad, MotorModel, ScrewModel
    from ..sim.timing import check_sample_time

    truth = rig if plant_rig is None else plant_rig
    actuator_support(rig)
    if truth is not rig:
        actuator_support(truth)
        check_sample_time(rig, truth)
    sup = Supervisor(rig)  # its checks (supply, squeeze voltage) and its derived values
    motor = MotorModel.from_rig(truth)
    screw, load = ScrewModel.from_rig(truth), ContactLoad.from_rig(truth)
    dt, n = rig.controller.dt, truth.simulation.motor_substeps
    phi, gam, stuck_a = motor_maps(motor, dt / n)  # as TwoStagePlant's
    sp = rig.supervisor

    def row(a: Any) -> str:
        return "{" + ", ".join(_num(v) for v in a) + "}"

    act = {
        "R": motor.R, "K": motor.K, "STUCK_A": stuck_a,
        "CURRENT_LIMIT": truth.motor.driver_current_limit,
        "SUPPLY": truth.motor.supply_voltage,
        "TRAVEL_PER_RAD": screw.travel_per_rad, "X_TO_FREE": truth.free_extension_per_state,
        "GAP": load.gap, "K1": load.k1, "K3": load.k3, "KP": load.stack_stiffness,
        "SPRING_FORCE": load.spring_force, "SPRING_RATE": load.spring_rate,
        "MEAN_DIAMETER": screw.mean_diameter,
        "TAN_FWD": math.tan(screw.lead_angle + screw.friction_angle),
        "TAN_BWD": math.tan(screw.lead_angle - screw.friction_angle),
        "GEAR_RATIO": screw.gear_ratio, "GEAR_EFFICIENCY": screw.gear_efficiency,
    }
    nominal = sup.motor
    values = {
        "DT": dt, "R": nominal.R, "L": nominal.L, "K": nominal.K,
        "TRAVEL_PER_RAD": sup.screw.travel_per_rad, "TAU_M": nominal.mechanical_time_constant,
        "FILTER_ALPHA": sup.filter.alpha, "RUNNING_CURRENT": sup.running_current,
        "CONTACT_CURRENT": sp.contact_current, "CONTACT_RISE": sp.contact_rise,
        "BASELINE_FREEZE": sp.baseline_freeze,
        "BASELINE_RATE": 1.0 - math.exp(-dt / sp.baseline_time),
        "TRIP_CURRENT": sup.trip_current, "SQUEEZE_VOLTAGE": sup.squeeze_voltage,
        "STALL_LEVEL": sup.stall.level, "STALL_TIME": sp.stall_time, "BLANKING": sp.blanking,
        "MAX_TRAVEL": sp.max_travel, "STROKE_TIMEOUT": sp.stroke_timeout,
        "FAST_TRAVEL": sp.fast_travel, "FAST_VOLTAGE": sp.fast_voltage,
        "KISS_MARGIN": sp.kiss_margin,
        "KISS_GAIN": sp.kiss_gain, "APPROACH_SPEED": sup.approach_speed,
        "APPROACH_VOLTAGE": sp.approach_voltage, "RELEASE_VOLTAGE": sp.release_voltage,
        "BRAKE_TIME": sp.brake_time, "SQUEEZE_TIME": sp.squeeze_time,
        "FALSE_CONTACT_RAMPS": sp.false_contact_ramps, "SETTLE_TIME": sp.settle_time,
        "FORCE_MIN": sp.force_min, "FORCE_MAX": sp.force_max,
        "CURRENT_RANGE": sp.current_range, "FORCE_RATE": sp.force_rate,
        "ENGAGED_BAND": sp.engaged_band, "PIEZO_REST_V": sp.piezo_rest_voltage,
        "UNLOAD_MARGIN": sp.unload_margin, "SLEW_RATE": rig.slew_rate,
        "HOME_GAP": sp.home_gap, "FORCE_PER_VOLT": rig.force_per_volt,
        "U_MIN": rig.piezo.u_min, "U_MAX": rig.piezo.u_max,
        "PLANNED_PRELOAD": rig.load.preload,
        # the force squeeze (supervisor.squeeze = "force") and the blanking's settling
        "TARE_LIMIT": sp.tare_limit, "BLANKING_RATE": sp.blanking_rate,
        "BLANKING_STEP": sup.blanking.step_limit, "OPEN_FRACTION": sp.open_fraction,
        "SUPPLY": rig.motor.supply_voltage, "DRIVER_LIMIT": rig.motor.driver_current_limit,
        "NOMINAL_FORCE_PER_AMP": sup.nominal_force_per_amp,
        "SPRING_AT_GAP": ContactLoad.from_rig(rig).spring(rig.load.gap),
        "STALL_FRACTION": sp.stall_fraction,
        "BACKSTOP": sp.backstop, "LEARN_BOUNDS": sp.learn_bounds,
        "CONTACT_FORCE": sup.contact_force, "FORCE_LATENCY": sup.force_latency,
        "SQUEEZE_AIM": sp.squeeze_aim, "SQUEEZE_RAMP": sp.squeeze_ramp,
        "SQUEEZE_DAMPING": sp.squeeze_damping, "PRELOAD_TOLERANCE": sp.preload_tolerance,
        "SUPPLY_TIMEOUT": sp.supply_timeout, "RELATCH_BACK_OFF": sp.relatch_back_off,
        "RELATCH_VOLTAGE": sp.relatch_voltage, "WINDING_LIMIT": sp.winding_limit,
        "PLAUSIBLE_MARGIN": PLAUSIBLE_MARGIN,
        "NOISE_STD": rig.sensor.noise_std, "CURRENT_NOISE_STD": rig.sensor.current_noise_std,
        "R_REF": rig.motor.resistance, "T_REF": rig.thermal.reference_temperature,
        "R_TC": rig.thermal.resistance_tc,
    }
    lines = [
        "/* fmu_actuator_data.h -- generated by twostage " + __version__ + " (export-fmu "
        "--what actuator): the actuator's plant and supervisor. Do not edit; export again. */",
        "#ifndef FMU_ACTUATOR_DATA_H", "#define FMU_ACTUATOR_DATA_H", "",
        f'#define MODEL_GUID "{guid}"',
        f"#define ACT_MOTOR_SUBSTEPS {n}",
        *[f"#define ACT_{k} {_num(v)}" for k, v in act.items()],
        f"static const double ACT_PHI[3][3] = {{{', '.join(row(r) for r in phi)}}};",
        f"static const double ACT_GAM[3][2] = {{{', '.join(row(r) for r in gam)}}};",
        *stack_lines(truth, output_map=False),
        f"#define SUP_TRIP_SAMPLES {sp.trip_samples}",
        f"#define SUP_PRELOAD_SAMPLES {sp.preload_samples}",
        f"#define SUP_ENGAGED_SAMPLES {sp.engaged_samples}",
        f"#define SUP_RESISTANCE_SAMPLES {sp.resistance_samples}",
        f"#define SUP_RESQUEEZES {sp.resqueezes}",
        f"#define SUP_FORCE_SQUEEZE {1 if sp.squeeze == 'force' else 0}",
        f"#define SUP_TARE {1 if sp.tare else 0}",
        f"#define SUP_LEARNED {1 if sp.approach == 'learned' else 0}",
        *[f"#define SUP_{k} {_num(v)}" for k, v in values.items()],
        "/* the tunables' accepted ranges (value references 300 ..), as their parameters' */",
        "static const double TUNABLE_RANGE[][2] = {" + ", ".join(
            "{" + ", ".join(_num(x) for x in tunable_range(t[3], rig)) + "}"
            for t in ACTUATOR_TUNABLES) + "};",
        "", "#endif", ""]
    return "\n".join(lines)


def _xml_variables(variables: list[dict[str, object]]) -> tuple[str, list[int]]:
    rows, outputs = [], []
    for i, v in enumerate(variables, start=1):
        attrs = (f'name="{v["name"]}" valueReference="{v["vr"]}" causality="{v["causality"]}"'
                 f' variability="{v["variability"]}"')
        if v["initial"]:
            attrs += f' initial="{v["initial"]}"'
        attrs += f' description="{escape(str(v["description"]), {chr(34): "&quot;"})}"'
        inner = f'<{v["type"]}'
        if v["unit"]:
            inner += f' unit="{v["unit"]}"'
        for bound in ("min", "max"):
            if v.get(bound) is not None:
                inner += f' {bound}="{v[bound]!r}"'
        if isinstance(v["start"], str):  # a Boolean's "false"
            inner += f' start="{v["start"]}"'
        elif v["start"] is not None:
            inner += f' start="{v["start"]!r}"'
        rows.append(f"    <ScalarVariable {attrs}>\n      {inner}/>\n    </ScalarVariable>")
        if v["causality"] == "output":
            outputs.append(i)
    return "\n".join(rows), outputs


def model_description(what: str, variables: list[dict[str, object]], guid: str, dt: float,
                      sources: list[str], description: str) -> str:
    """``modelDescription.xml`` (FMI 2.0, co-simulation)."""
    body, outputs = _xml_variables(variables)
    units = []
    for name in sorted({str(v["unit"]) for v in variables if v["unit"]}):
        base = " ".join(f'{k}="{val}"' for k, val in UNITS[name].items())
        units.append(f'    <Unit name="{name}">\n      <BaseUnit {base}/>\n    </Unit>')
    files = "\n".join(f'        <File name="{s}"/>' for s in sources if s.endswith(".c"))
    outs = "\n".join(f'      <Unknown index="{i}"/>' for i in outputs)
    variable_step = "true" if what == "plant" else "false"
    return f"""<?xml version="1.0" encoding="UTF-8"?>
<fmiModelDescription
  fmiVersion="2.0"
  modelName="twostage_{what}"
  guid="{guid}"
  description="{escape(description)}"
  generationTool="twostage {__version__}"
  variableNamingConvention="flat"
  numberOfEventIndicators="0">
  <CoSimulation
    modelIdentifier="twostage_{what}"
    canHandleVariableCommunicationStepSize="{variable_step}"
    canBeInstantiatedOnlyOncePerProcess="false"
    canNotUseMemoryManagementFunctions="true"
    canGetAndSetFMUstate="false"
    canSerializeFMUstate="false"
    providesDirectionalDerivative="false">
    <SourceFiles>
{files}
    </SourceFiles>
  </CoSimulation>
  <UnitDefinitions>
{chr(10).join(units)}
  </UnitDefinitions>
  <LogCategories>
    <Category name="logStatusError" description="a refused call or step, with the reason"/>
  </LogCategories>
  <DefaultExperiment startTime="0.0" stopTime="1.0" stepSize="{dt!r}"/>
  <ModelVariables>
{body}
  </ModelVariables>
  <ModelStructure>
    <Outputs>
{outs}
    </Outputs>
  </ModelStructure>
</fmiModelDescription>
"""


#: Where the data headers take the GUID before it is known.
_GUID_SLOT = "@GUID@"


def controller_data(rig: RigParams, guid: str) -> str:
    """``fmu_controller_data.h``: the GUID (the design's numbers are in
    ``twostage_mpc_data.h``)."""
    return ("/* fmu_controller_data.h -- generated by twostage export-fmu: the GUID. */\n"
            "#ifndef FMU_CONTROLLER_DATA_H\n#define FMU_CONTROLLER_DATA_H\n"
            f'#define MODEL_GUID "{guid}"\n#endif\n')


def _guid(parts: list[str]) -> str:
    digest = hashlib.sha256("\x00".join(parts).encode("utf-8")).hexdigest()
    return "{" + str(uuid.UUID(digest[:32])) + "}"


def fmu_files(what: str, rig: RigParams, *, lam: float | None = None,
              horizon: int | None = None, constrained: bool = False,
              plant_rig: RigParams | None = None) -> dict[str, str]:
    """The FMU's text files, ``{path in the archive: text}``: ``modelDescription.xml`` and
    ``sources/*``. Deterministic: the same arguments give the same text.

    Parameters
    ----------
    what : str
        ``"controller"``, ``"plant"`` or ``"actuator"``.
    rig : RigParams
        The nominal rig (controller), the simulated one (plant), or both (actuator: its
        supervisor and MPC are designed from the rig it simulates, unless ``plant_rig``).
    lam : float, optional
        Lambda of eq. (19) [kN^2/V^2] (controller, actuator); default
        ``rig.controller.lam``.
    horizon : int, optional
        N (controller, actuator); default ``rig.controller.horizon``.
    constrained : bool
        The constrained MPC (controller).
    plant_rig : RigParams, optional
        The actuator's simulated plant (motor, screw, pad, stack), the supervisor and its
        MPC still designed from ``rig`` (``twostage.simulate_engagement``'s ``plant_rig``);
        actuator only.
    """
    if what not in KINDS:
        raise ParameterError(f"what = {what!r}: accepted " + ", ".join(KINDS))
    if plant_rig is not None and what != "actuator":
        raise ParameterError(f"plant_rig: only the actuator FMU simulates a rig other than the "
                             f"one it is designed from (what = {what!r}; accepted: "
                             "'actuator')")
    sources: dict[str, str] = {f"sources/{h}": _source(f"fmi2/{h}") for h in FMI2_HEADERS}
    sources["sources/fmi2_glue.h"] = _source("fmu/fmi2_glue.h")
    if what == "controller":
        if rig.sensor.state_estimate != "difference":
            raise ParameterError(f"sensor.state_estimate = {rig.sensor.state_estimate!r}: the "
                                 "controller FMU estimates the state from the force "
                                 "(accepted: 'difference')")
        for name, text in export_c(rig, lam=lam, horizon=horizon,
                                   constrained=constrained).items():
            if name != "main.c":
                sources[f"sources/{name}"] = text
        sources["sources/fmu_controller.c"] = _source("fmu/fmu_controller.c")
        law = ControlLaw.from_rig(rig, lam=lam, horizon=horizon, slew=constrained)
        variables = controller_variables(law.horizon)
        dt = law.model.dt
        kind = "the constrained MPC" if constrained else "the paper's MPC"
        description = (f"{kind} of a two-stage actuator (lambda = {law.lam:g} kN^2/V^2, N = "
                       f"{law.horizon}, T = {dt:g} s), exported by twostage")
        data_name = "sources/fmu_controller_data.h"
    elif what == "actuator":
        if constrained:
            raise ParameterError("constrained: the actuator FMU's force phase is the paper's "
                                 "MPC (accepted: false)")
        for name, text in export_c(rig, lam=lam, horizon=horizon).items():
            if name != "main.c":
                sources[f"sources/{name}"] = text
        for name in ("fmu_actuator.c", "actuator_plant.h", "actuator_supervisor.h",
                     "piezo_stack.h"):
            sources[f"sources/{name}"] = _source(f"fmu/{name}")
        variables = actuator_variables(rig)
        dt = rig.controller.dt
        description = (f"the two-stage actuator (DC motor, self-locking screw, stack, pad) "
                       f"with its supervisor and the paper's MPC, {rig.load.preload / 1e3:g} "
                       f"kN planned preload, exported by twostage")
        data_name = "sources/fmu_actuator_data.h"
    else:
        if lam is not None or horizon is not None or constrained:
            raise ParameterError("--lam, --horizon and --constrained configure the controller: "
                                 "they do not apply to --what plant")
        sources["sources/fmu_plant.c"] = _source("fmu/fmu_plant.c")
        sources["sources/piezo_stack.h"] = _source("fmu/piezo_stack.h")
        variables = plant_variables(rig)
        dt = rig.controller.dt
        description = (f"the force-phase plant of a two-stage actuator (hysteresis "
                       f"{rig.hysteresis.model}, amplifier slew "
                       f"{'ideal' if not rig.amplifier.enabled else f'{rig.slew_rate:g} V/s'}"
                       f", {rig.simulation.substeps} substeps per {dt:g} s), exported by "
                       "twostage")
        data_name = "sources/fmu_plant_data.h"
    # The data header once, with a placeholder for the GUID: a hash of everything but itself.
    data = actuator_data(rig, _GUID_SLOT, plant_rig) if what == "actuator" else \
        {"plant": plant_data, "controller": controller_data}[what](rig, _GUID_SLOT)
    names = sorted([*sources, data_name])
    guid = _guid([what, data, *[sources[k] for k in sorted(sources)],
                  repr(variables), repr(dt)])
    sources[data_name] = data.replace(_GUID_SLOT, guid)
    files = {"modelDescription.xml": model_description(
        what, variables, guid, dt, [n.removeprefix("sources/") for n in names], description)}
    files.update({k: sources[k] for k in sorted(sources)})
    return files


def platform_folder() -> str:
    """The FMI 2.0 binaries folder of this platform (``linux64``, ``darwin64``, ``win64``)."""
    bits = "64" if sys.maxsize > 2**32 else "32"
    system = platform.system()
    if system == "Linux":
        return "linux" + bits
    if system == "Darwin":
        return "darwin" + bits
    if system == "Windows":
        return "win" + bits
    raise FMUBuildError(f"no FMI 2.0 platform name for {system!r}")


def library_suffix() -> str:
    """The shared library's suffix on this platform."""
    return {"Windows": ".dll", "Darwin": ".dylib"}.get(platform.system(), ".so")


def compile_binary(what: str, files: dict[str, str]) -> bytes:
    """The shared library of the FMU, built from its sources by ``$CC`` (default ``cc``)."""
    from .harness import find_compiler

    cc = find_compiler()
    if cc is None:
        raise FMUBuildError("no C compiler: none of $CC, cc, gcc, clang is on PATH (the FMU's "
                            "binary is built from its sources on this machine)")
    suffix = library_suffix()
    with tempfile.TemporaryDirectory() as tmp:
        src = Path(tmp)
        for name, text in files.items():
            if name.startswith("sources/"):
                (src / name.removeprefix("sources/")).write_text(text, encoding="utf-8")
        c_files = sorted(str(src / n.removeprefix("sources/")) for n in files
                         if n.endswith(".c"))
        out = src / f"twostage_{what}{suffix}"
        cmd = [cc, "-std=c99", "-O2", "-shared", "-fPIC", "-fvisibility=default", "-I", str(src),
               "-o", str(out), *c_files, "-lm"]
        proc = subprocess.run(cmd, capture_output=True, text=True)
        if proc.returncode != 0:
            raise FMUBuildError(f"{cc} failed to build twostage_{what}{suffix}: "
                                + (proc.stderr.strip() or proc.stdout.strip())[-2000:])
        if not out.is_file() or out.stat().st_size == 0:
            raise FMUBuildError(f"{cc} exited 0 but wrote no twostage_{what}{suffix} (is $CC "
                                "a C compiler?)")
        return out.read_bytes()


def fmu_archive(files: dict[str, str], binary: bytes, what: str) -> bytes:
    """The FMU's zip: sorted entries, fixed dates and modes (the same inputs give the same
    bytes)."""
    entries = {**{k: v.encode("utf-8") for k, v in files.items()},
               f"binaries/{platform_folder()}/twostage_{what}{library_suffix()}": binary}
    buf = io.BytesIO()
    with zipfile.ZipFile(buf, "w", zipfile.ZIP_DEFLATED) as z:
        for name in sorted(entries):
            info = zipfile.ZipInfo(name, date_time=(1980, 1, 1, 0, 0, 0))
            info.external_attr = 0o644 << 16
            info.compress_type = zipfile.ZIP_DEFLATED
            z.writestr(info, entries[name])
    return buf.getvalue()


def build_fmu(what: str, rig: RigParams, *, lam: float | None = None,
              horizon: int | None = None, constrained: bool = False,
              plant_rig: RigParams | None = None) -> bytes:
    """The FMU ``twostage_<what>.fmu`` as bytes: its files, compiled for this platform.

    Parameters
    ----------
    what : str
        ``"controller"``, ``"plant"`` or ``"actuator"``.
    rig : RigParams
        The rig (see :func:`fmu_files`).
    lam : float, optional
        Lambda [kN^2/V^2] (controller).
    horizon : int, optional
        N (controller).
    constrained : bool
        The constrained MPC (controller).
    plant_rig : RigParams, optional
        The actuator's simulated plant (see :func:`fmu_files`).
    """
    files = fmu_files(what, rig, lam=lam, horizon=horizon, constrained=constrained,
                      plant_rig=plant_rig)
    return fmu_archive(files, compile_binary(what, files), what)
