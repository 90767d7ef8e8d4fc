"""Named rigs (``--preset``) and what the simulated truth may be apart from the nominal rig.

:data:`RIG_PRESETS` are whole actuator designs, applied before ``--config``:
``clutch`` is the paper's rig (the defaults of :class:`~twostage.params.RigParams`);
``brake`` is a 10 kN disc brake at a 0.2 mm running clearance on a 48 V supply and
``brake-front`` a 25 kN front-axle brake, every value justified in ``docs/parameters.md``
("The brake preset", "The front-axle brake"). :func:`rig_from_preset` builds one.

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


#: The caliper-mounted stack's temperature model, both brakes (docs/parameters.md).
_STACK_HEAT: dict[str, Any] = {
    "piezo.temperature": 25.0,
    "piezo.reference_temperature": 25.0,
    "piezo.gain_tc": 0.002,
    "piezo.capacitance_tc": 0.003,
    "piezo.curie_temperature": 350.0,
}

#: Whole actuator designs: dotted overrides of the defaults (the clutch). Sources and the
#: derivation of each brake value: docs/parameters.md, "The brake preset".
RIG_PRESETS: dict[str, dict[str, Any]] = {
    "clutch": {},
    "brake": {
        # 48 V board net; a maxon RE 40 class 150 W graphite-brush motor, a 36 V-class
        # winding (the frame's motor constant K / sqrt(R) = 0.056 N m / sqrt(W)): the squeeze
        # needs 1.4^2 less voltage than the 48 V winding's, so a hot winding on LV 148's
        # 36 V still drives the envelope's weakest screw (docs/parameters.md)
        "motor.supply_voltage": 48.0,
        "motor.resistance": 0.5925,
        "motor.inductance": 0.168e-3,
        "motor.torque_constant": 0.0431,
        "motor.inertia": 1.6e-5,           # rotor 14.2 g cm^2 + two-stage planetary + screw
        "motor.friction": 5.2e-6,          # no-load torque 4.2 mN m at 794 rad/s
        # a 48 V H-bridge of 20 A continuous, 60 A peak: a relatch up squeezes 12.1 kN
        "motor.driver_current_limit": 60.0,
        "thermal.thermal_resistance": 6.6,   # winding-housing 1.9 + housing-ambient 4.7 K/W
        "thermal.time_constant": 41.6,
        # 14:1 two-stage planetary (the nut as fast as with 10:1 on the 48 V winding), a
        # Tr20x4 trapezoidal screw: lead angle 4.05 deg, the clutch's, self-locking down to
        # mu 0.068 (the envelope's lubricated thread: 0.08)
        "screw.gear_ratio": 14.0,
        "screw.gear_efficiency": 0.81,
        "screw.lead": 4e-3,
        "screw.mean_diameter": 18e-3,
        # the clutch's stack twice over (twice the area): twice the blocked force and the
        # capacitance, the same stroke; twice the amplifier current keeps the slew rate
        "piezo.blocked_force": 25e3,
        "piezo.capacitance": 10e-6,
        "amplifier.current_limit": 0.4,
        # a caliper-mounted stack sees 25-150 degC: the datasheet's values at 25 degC
        # (the nominal design), +0.2 %/K of gain (soft PZT), and the amplifier holding the
        # negative rail at the hot stack's depoling limit (350 degC Curie temperature:
        # -200 V x (1 - 125 / 150) = -33 V at 150 degC)
        **_STACK_HEAT,
        # the caliper and the pads: twice the clutch's stiffness (twice the pad area)
        "load.preload": 6000.0,
        "load.pad_stiffness": 8e7,
        "load.contact_k1": 1e7,
        "load.contact_k3": 1e15,
        "load.pad_thickness": 10e-3,
        # a load cell of twice the range, at the same relative noise
        "sensor.noise_std": 10.0,
        # the release on power loss: a stored-energy reserve on the driver's supply
        # (docs/engagement.md, "Power loss"): 0.1 F at 48 V, 115 J
        "motor.reserve_capacitance": 0.1,
        "motor.reserve_load": 5.0,
        # a disc brake's running clearance (0.1-0.3 mm per side): the release backs off
        # that far from the contact found, the wear adjustment moving the home position
        "load.gap": 0.2e-3,
        "supervisor.home_gap": 0.2e-3,
        # the approach to the learned kiss point: the first engagement (nothing learned)
        # runs the whole clearance slowly -- 0.3 mm at 24 V's 25 mm/s is 12 ms, and a
        # clearance of 0.05-3 mm (a new pad, a service) is found without an impact --,
        # the next ones fast to 0.1 mm before the learned kiss point
        "supervisor.fast_voltage": 48.0,
        "supervisor.release_voltage": 48.0,
        "supervisor.fast_travel": 0.0,
        "supervisor.kiss_margin": 0.1e-3,
        "supervisor.approach_voltage": 24.0,  # a hot winding brakes less: 30 V over-clamped
        # the stop anticipated 100 ms ahead (the pre-fill closes 0.2 mm in 35 ms); the
        # squeeze's ramp, the slip law and its start chosen with the slip loop on the
        # training roads (python scripts/tune_abs.py; docs/application.md)
        "vehicle.prefill_time": 0.1,
        "supervisor.squeeze_ramp": 0.02,
        "vehicle.abs_slip": "adaptive",
        "vehicle.abs_target_slip": 0.06,
        "supervisor.force_rate": 400e3,
        "supervisor.settle_time": 0.01,
        "supervisor.contact_current": 4.0,
        "supervisor.current_range": 60.0,
        "supervisor.force_max": 30e3,
        # twice the force per volt: lambda x 4 is the same closed loop in volts
        "controller.lam": 2e-3,
        "experiments.force_offset": 3500.0,
        "experiments.force_scale": 2.0,
        "experiments.engage_target": 10e3,
    },
}

#: The front-axle brake: ``twostage size --clamp-kN 25 --apply-time-s 0.15 --gap-mm 0.1 0.3``
#: on the brake (design 5 of its Pareto set: the lightest with the brake's stack), its
#: values rounded; docs/parameters.md, "The front-axle brake".
RIG_PRESETS["brake-front"] = {
    **RIG_PRESETS["brake"],
    # an RE 50-class 200 W motor, 48 V winding, and its driver (the class's 79 A peak)
    "motor.resistance": 0.608,
    "motor.inductance": 0.26e-3,
    "motor.torque_constant": 0.0927,
    "motor.inertia": 5.56e-5,          # rotor 54.2 g cm^2 + planetary + screw reflected
    "motor.friction": 1.88e-5,         # no-load 105 mA
    "motor.driver_current_limit": 79.0,
    "thermal.thermal_resistance": 4.0,  # winding-housing 1.2 + housing-ambient 2.8 K/W
    "thermal.time_constant": 71.0,
    # 20:1 two-stage planetary, the brake's Tr20x4
    "screw.gear_ratio": 20.0,
    # 25 kN at 64 % of the brake's stack range above a 20.9 kN preload
    "load.preload": 20900.0,
    "supervisor.approach_voltage": 48.0,   # the 20.9 kN preload takes the full-speed impact
    "supervisor.contact_current": 5.75,
    "supervisor.squeeze_ramp": 0.015,  # the sized design's
    "supervisor.current_range": 158.0,
    "supervisor.force_max": 75e3,
    "experiments.force_offset": 18400.0,
    "experiments.engage_target": 25e3,
}


def rig_from_preset(name: str | None) -> RigParams:
    """The rig of preset ``name`` (None: the defaults, the clutch); ParameterError naming
    the accepted presets for another name.

    Parameters
    ----------
    name : str
        A preset of :data:`RIG_PRESETS` (``clutch``, ``brake``).
    """
    if name is None:
        return RigParams()
    if name not in RIG_PRESETS:
        raise ParameterError(f"preset {name!r}: accepted " + ", ".join(RIG_PRESETS))
    return RigParams().replace_dotted(RIG_PRESETS[name]) if RIG_PRESETS[name] else RigParams()


def expand_preset(base: dict[str, Any], where: str) -> dict[str, Any]:
    """A ``[rig]`` table of dotted overrides with its ``preset = NAME`` key expanded: the
    preset's overrides, then the table's own (a sweep's and a robustness set's ``[rig]``)."""
    if "preset" not in base:
        return dict(base)
    rest = {k: v for k, v in base.items() if k != "preset"}
    name = base["preset"]
    if not isinstance(name, str) or name not in RIG_PRESETS:
        raise ParameterError(f"{where} preset = {name!r}: accepted " + ", ".join(RIG_PRESETS))
    return {**RIG_PRESETS[name], **rest}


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
