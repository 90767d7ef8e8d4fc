"""One scenario model: the kinds, their references, their metric keys and their defaults.

A scenario is a plain table (a dict, as in a sweep's ``[scenario]``, a robustness set's
``[scenarios.NAME]`` or built from ``twostage simulate``'s options)::

    {"kind": "sine", "mean_kN": 3.0, "amplitude_kN": 1.0, "freq": 10.0, "duration": 1.0}

Every command reads it through this module -- the CLI, ``compare``, sweeps, robustness
studies, the training set and the paper's runs -- so adding a kind touches this file.

Kinds (:data:`KINDS`):

=================  ===========================================  ===================
kind               what runs                                    row metrics
=================  ===========================================  ===================
``step``           the force phase, a step (eq. (9)-(23))       :data:`METRIC_KEYS`
``sine``           the force phase, a sine                      :data:`METRIC_KEYS`
``square``         the force phase, a square wave               :data:`METRIC_KEYS`
``ramp``           the force phase, a ramp (``simulate`` only)  :data:`METRIC_KEYS`
``engage``         a whole engagement, RELEASED to RELEASED     :data:`ENGAGE_KEYS`
``abs``            an ABS stop on the quarter car               :data:`ABS_KEYS`
``clutch-launch``  a clutch launch on the driveline             :data:`LAUNCH_KEYS`
=================  ===========================================  ===================

Levels are in kN in the table (the file-format edge) and in N from :func:`reference` on.
A level not given is the paper's clutch level (:data:`PAPER_LEVELS`) mapped to the nominal
rig's class by its ``[experiments]`` (:meth:`~twostage.params.ExperimentParams.force`,
``span`` for an amplitude); a step or ramp starts by default at the nominal preload.
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

from ..params import RigParams
from .references import Ramp, Reference, Sine, Square, Step

#: Kinds that run the force phase alone (:func:`twostage.simulate`).
FORCE_KINDS = ("step", "sine", "square", "ramp")
#: The kind that runs a whole engagement (:func:`twostage.simulate_engagement`).
ENGAGE_KIND = "engage"
#: Kinds that run the whole actuator in its application (:mod:`twostage.vehicle`).
APPLICATION_KINDS = ("abs", "clutch-launch")
#: Kinds that take over from the stroke phase (the controller must hand over).
ACTUATOR_KINDS = (ENGAGE_KIND, *APPLICATION_KINDS)
#: Every kind a scenario table may name (``ramp`` is ``simulate``'s; sweeps and
#: robustness sets take :data:`TABLE_KINDS`).
KINDS = (*FORCE_KINDS, *ACTUATOR_KINDS)
TABLE_KINDS = ("step", "sine", "square", *ACTUATOR_KINDS)

#: The row metrics of a force-phase run (:meth:`twostage.SimResult.metrics`).
METRIC_KEYS = ("rms_error_pct", "rms_error_kN", "max_error_kN", "settling_time_s",
               "overshoot_pct", "rise_time_s", "steady_state_error_kN", "hysteresis_width_pct")
#: The row metrics of an engagement (:meth:`twostage.EngagementResult.metrics`).
ENGAGE_KEYS = ("contact_time_s", "detection_delay_s", "preload_kN", "preload_error_pct",
               "engagement_time_s", "release_time_s")
#: The row metrics of an ABS stop (:mod:`twostage.vehicle.abs`).
ABS_KEYS = ("stopping_distance_m", "ideal_stopping_distance_m", "stop_ratio_to_ideal",
            "braking_distance_m", "slip_rms", "wheel_locked_s", "actuator_cycles")
#: The row metrics of a clutch launch (:mod:`twostage.vehicle.launch`).
LAUNCH_KEYS = ("engagement_time_s", "peak_jerk_mps3", "friction_energy_J",
               "min_engine_speed_rad_s")
#: The two metrics a summary shows first, per kind: the headline (a sweep's heatmap) and
#: the second histogram.
HEADLINES = {"force": ("rms_error_pct", "settling_time_s"),
             ENGAGE_KIND: ("preload_kN", "engagement_time_s"),
             "abs": ("stop_ratio_to_ideal", "stopping_distance_m"),
             "clutch-launch": ("engagement_time_s", "peak_jerk_mps3")}
#: Every row metric, each once, in this order.
ALL_KEYS = tuple(dict.fromkeys((*METRIC_KEYS, *ENGAGE_KEYS, *ABS_KEYS, *LAUNCH_KEYS)))

#: The paper's (clutch) level of each key [kN], mapped to the rig's class when not given.
PAPER_LEVELS = {"final_kN": 3.5, "mean_kN": 3.0, "amplitude_kN": 1.0, "low_kN": 2.0,
                "high_kN": 4.0}
#: The keys a table may give, per kind (besides ``kind`` and ``duration``).
OPTIONS: dict[str, tuple[str, ...]] = {
    "step": ("initial_kN", "final_kN", "t_step"),
    "sine": ("mean_kN", "amplitude_kN", "freq"),
    "square": ("low_kN", "high_kN", "freq"),
    "ramp": ("initial_kN", "final_kN", "t_step", "ramp_s"),
    "engage": ("target_kN", "hold_s"),
    "abs": ("road", "speed_kmh"),
    "clutch-launch": (),
}
#: Defaults of a table: run length [s], frequency [Hz], step time [s], ramp length [s],
#: engagement hold [s], ABS road and speed [km/h].
DEFAULTS: dict[str, Any] = {"duration": 1.0, "freq": 1.0, "t_step": 0.05, "ramp_s": 0.2,
                            "hold_s": 0.1, "road": "dry", "speed_kmh": 100.0}

#: The named scenarios (``compare``'s held-out set, a robustness set's built-ins) at the
#: paper's clutch levels; :func:`builtin` maps them to a rig's class.
BUILTIN: dict[str, dict[str, Any]] = {
    "step": {"kind": "step", "initial_kN": 1.25, "final_kN": 3.5, "duration": 0.5},
    "sine1": {"kind": "sine", "mean_kN": 3.0, "amplitude_kN": 1.0, "freq": 1.0,
              "duration": 2.0},
    "sine10": {"kind": "sine", "mean_kN": 3.0, "amplitude_kN": 1.0, "freq": 10.0,
               "duration": 1.0},
    "sine25": {"kind": "sine", "mean_kN": 3.0, "amplitude_kN": 1.0, "freq": 25.0,
               "duration": 0.5},
    "sine50": {"kind": "sine", "mean_kN": 3.0, "amplitude_kN": 1.0, "freq": 50.0,
               "duration": 0.5},
    "square5": {"kind": "square", "low_kN": 2.0, "high_kN": 4.0, "freq": 5.0, "duration": 1.0},
    "engage": {"kind": "engage", "target_kN": 4.0, "hold_s": 0.1},
}
_LEVELS = ("initial_kN", "final_kN", "mean_kN", "low_kN", "high_kN")


def kind_of(s: Mapping[str, Any]) -> str:
    """The table's kind (``step`` when not given)."""
    return str(s.get("kind", "step"))


def keys_of(kind: str) -> tuple[str, ...]:
    """The row metrics of a scenario ``kind``.

    Parameters
    ----------
    kind : str
        One of :data:`KINDS`.
    """
    return {"engage": ENGAGE_KEYS, "abs": ABS_KEYS, "clutch-launch": LAUNCH_KEYS}.get(
        kind, METRIC_KEYS)


def headlines(kind: str) -> tuple[str, str]:
    """The headline metric and the second one of ``kind``'s summaries (:data:`HEADLINES`).

    Parameters
    ----------
    kind : str
        A scenario kind (:data:`KINDS`).
    """
    return HEADLINES["force" if kind in FORCE_KINDS else kind]


def option(s: Mapping[str, Any], key: str) -> Any:
    """The table's ``key``, or its default (:data:`DEFAULTS`)."""
    return s[key] if key in s else DEFAULTS[key]


def duration(s: Mapping[str, Any]) -> float:
    """A force-phase table's run length [s] (``duration``, default 1 s)."""
    return float(option(s, "duration"))


def periods_duration(s: Mapping[str, Any]) -> float:
    """``twostage simulate``'s default run length [s] of a force-phase table: a few periods
    of a sine (3) or a square (2), at least 1 s; 0.5 s of a step; a ramp and 0.2 s."""
    kind, freq = kind_of(s), float(option(s, "freq"))
    if kind == "sine":
        return max(1.0, 3.0 / freq)
    if kind == "square":
        return max(1.0, 2.0 / freq)
    if kind == "ramp":
        return float(option(s, "t_step")) + float(option(s, "ramp_s")) + 0.2
    return 0.5


def level(s: Mapping[str, Any], key: str, nominal: RigParams) -> float:
    """A level of the table [N]: given in kN, or the paper's mapped to ``nominal``'s class
    (an ``initial_kN`` not given: the nominal preload)."""
    if key in s:
        return float(s[key]) * 1e3
    if key == "initial_kN":
        return nominal.load.preload
    ex = nominal.experiments
    paper = PAPER_LEVELS[key] * 1e3
    return ex.span(paper) if key == "amplitude_kN" else ex.force(paper)


def reference(s: Mapping[str, Any], nominal: RigParams) -> Reference:
    """The reference [N] of a force-phase table (kind step, sine, square or ramp).

    Parameters
    ----------
    s : mapping
        The scenario table (levels in kN).
    nominal : RigParams
        The nominal rig: its preload and its class's levels for what the table leaves out.
    """
    kind = kind_of(s)
    if kind == "step":
        return Step(initial=level(s, "initial_kN", nominal), final=level(s, "final_kN", nominal),
                    t_step=float(option(s, "t_step")))
    if kind == "sine":
        return Sine(mean=level(s, "mean_kN", nominal),
                    amplitude=level(s, "amplitude_kN", nominal), freq=float(option(s, "freq")))
    if kind == "square":
        return Square(low=level(s, "low_kN", nominal), high=level(s, "high_kN", nominal),
                      freq=float(option(s, "freq")))
    if kind == "ramp":
        t0 = float(option(s, "t_step"))
        return Ramp(start=level(s, "initial_kN", nominal), end=level(s, "final_kN", nominal),
                    t0=t0, t1=t0 + float(option(s, "ramp_s")))
    raise ValueError(f"kind = {kind!r} has no force reference (accepted: "
                     + ", ".join(FORCE_KINDS) + ")")


def engage_target(s: Mapping[str, Any], nominal: RigParams) -> float:
    """An engagement table's clamp force [N] (``target_kN``, default the nominal rig's
    ``experiments.engage_target``)."""
    return float(s["target_kN"]) * 1e3 if "target_kN" in s else \
        nominal.experiments.engage_target


def mapped(s: Mapping[str, Any], nominal: RigParams) -> dict[str, Any]:
    """A table written at the paper's (clutch) levels, at ``nominal``'s: every level it
    gives mapped by the rig's ``[experiments]`` (an amplitude by its ``span``, an
    engagement's target to its ``engage_target``); the clutch's map is the identity, the
    brake's 3.5 kN + 2 F.

    Parameters
    ----------
    s : mapping
        The scenario table at the paper's levels [kN].
    nominal : RigParams
        The rig whose class the levels are mapped to.
    """
    ex = nominal.experiments
    out = dict(s)
    for name in _LEVELS:
        if name in out:
            out[name] = ex.force(out[name] * 1e3) / 1e3
    if "amplitude_kN" in out:
        out["amplitude_kN"] = ex.span(out["amplitude_kN"] * 1e3) / 1e3
    if "target_kN" in out:
        out["target_kN"] = ex.engage_target / 1e3
    return out


def builtin(nominal: RigParams) -> dict[str, dict[str, Any]]:
    """:data:`BUILTIN` at ``nominal``'s levels (:func:`mapped`).

    Parameters
    ----------
    nominal : RigParams
        The rig whose class the levels are mapped to.
    """
    return {key: mapped(sc, nominal) for key, sc in BUILTIN.items()}


def label(key: str, s: Mapping[str, Any]) -> str:
    """A scenario's name in tables: ``step 1.25 -> 3.5 kN``, ``sine 10 Hz``, ``square 5 Hz``."""
    kind = kind_of(s)
    if kind == "step":
        return f"step {s.get('initial_kN', 0.0):g} -> {s.get('final_kN', 0.0):g} kN"
    if kind in ("sine", "square"):
        return f"{kind} {float(option(s, 'freq')):g} Hz"
    return key


#: The keys a sweep's or a set's table may hold (any kind's, ``kind`` and ``duration``).
TABLE_KEYS = frozenset({"kind", "duration", *(k for kind in TABLE_KINDS for k in OPTIONS[kind])})
#: The keys with their unit in the name (docs/units.md): each the same as the key it names,
#: which is kept as the table's own name inside (and still accepted as written before).
UNIT_KEYS = {"duration_s": "duration", "freq_Hz": "freq", "t_step_s": "t_step"}
#: Keys that must be > 0.
POSITIVE = ("duration", "freq", "target_kN", "hold_s", "speed_kmh", "ramp_s")
#: ``twostage simulate``'s option of each table key.
FLAGS = {"duration": "--duration-s", "freq": "--freq-hz", "initial_kN": "--initial-kN",
         "final_kN": "--final-kN", "t_step": "--t-step-s", "ramp_s": "--ramp-s",
         "mean_kN": "--mean-kN", "amplitude_kN": "--amplitude-kN", "low_kN": "--low-kN",
         "high_kN": "--high-kN", "target_kN": "--target-force-kN", "hold_s": "--hold-s",
         "road": "--road", "speed_kmh": "--speed-kmh"}


def check_table(data: Any, where: str, *, roads: tuple[str, ...], extra: tuple[str, ...] = (),
                default_kind: str | None = "step") -> dict[str, Any]:
    """A scenario table validated: a known kind (:data:`TABLE_KINDS`; ``default_kind``
    when not given, or required when None), known keys (:data:`TABLE_KEYS` and
    ``extra``, left as they are), ``road`` one of ``roads`` and ``road``/``speed_kmh`` on
    ``abs`` only, every other value a finite number (> 0 for :data:`POSITIVE`); a
    :class:`~twostage.errors.ParameterError` naming ``where``, the key and the accepted
    values otherwise. The sweep's ``[scenario]`` and a set's ``[scenarios.*]`` both.

    Parameters
    ----------
    data : mapping
        The table as read from the file.
    where : str
        Its place in the file, for the messages (``[scenario]``).
    roads : tuple of str
        The accepted roads (:data:`twostage.vehicle.tyre.ROADS`).
    extra : tuple of str
        Further keys the caller accepts (kept as given).
    default_kind : str or None
        The kind of a table that names none; None: ``kind`` is required.
    """
    import math

    from ..errors import ParameterError

    if not isinstance(data, Mapping):
        raise ParameterError(f"{where}: expected a table with kind = ...")
    allowed = TABLE_KEYS | set(extra) | set(UNIT_KEYS)
    unknown = set(data) - allowed
    if unknown:
        raise ParameterError(f"{where}: unknown keys {sorted(unknown)}; accepted "
                             + ", ".join(sorted(allowed)))
    both = [k for k, old in UNIT_KEYS.items() if k in data and old in data]
    if both:
        raise ParameterError(f"{where}: {both[0]} and {UNIT_KEYS[both[0]]} are one key (the "
                             "first with its unit in the name): give one")
    data = {UNIT_KEYS.get(k, k): v for k, v in data.items()}
    kind = data.get("kind", default_kind)
    if kind not in TABLE_KINDS:
        raise ParameterError(f"{where} kind = {kind!r}: accepted " + ", ".join(TABLE_KINDS))
    if kind != "abs" and ("road" in data or "speed_kmh" in data):
        raise ParameterError(f"{where}: road and speed_kmh apply to kind = 'abs' only")
    out: dict[str, Any] = {"kind": kind}
    for key, value in data.items():
        if key == "kind":
            continue
        if key in extra:
            out[key] = value
        elif key == "road":
            if value not in roads:
                raise ParameterError(f"{where} road = {value!r}: accepted " + ", ".join(roads))
            out[key] = value
        else:
            if isinstance(value, bool) or not isinstance(value, (int, float)) or \
                    not math.isfinite(value):
                raise ParameterError(f"{where} {key} = {value!r}: expected a finite number")
            if key in POSITIVE and value <= 0:
                raise ParameterError(f"{where} {key} = {value!r} is out of range: accepted "
                                     "(0, inf)")
            out[key] = float(value)
    return out


def check_scenario(s: Mapping[str, Any], where: str, nominal: RigParams) -> None:
    """Refuse a checked table (:func:`check_table`) that the runs could not follow, before
    any of them: the limits of ``docs/limits.md`` on the nominal rig's sample time, in the
    same words for a sweep's ``[scenario]`` and a set's ``[scenarios.*]``.

    A force-phase run's length (``duration``: at least two samples, at most
    :data:`~twostage.limits.MAX_SAMPLES`), checked before its reference is sampled; then
    the reference (:func:`~twostage.sim.loop.check_reference`: a frequency below Nyquist,
    a step inside the run, every level in [0, :data:`~twostage.limits.MAX_FORCE`] N); an
    engagement's target (at most ``MAX_FORCE``) and hold (at most the longest run); an ABS
    stop's speed (at most :data:`~twostage.limits.MAX_SPEED_KMH`). A
    :class:`~twostage.errors.ParameterError` naming ``where`` and the key otherwise.

    Parameters
    ----------
    s : mapping
        The table, as :func:`check_table` returned it.
    where : str
        Its place in the file, for the messages (``[scenario]``).
    nominal : RigParams
        The rig whose sample time and levels the table is run at.
    """
    from ..errors import ParameterError, Range, TwostageError, check_range
    from ..limits import MAX_FORCE, MAX_SAMPLES, MAX_SPEED_KMH, check_duration

    kind, dt = kind_of(s), nominal.controller.dt
    if kind in FORCE_KINDS:
        length = check_duration(f"{where} duration", duration(s), dt, ParameterError)
        from .loop import check_reference

        try:
            check_reference(reference(s, nominal), length * dt, dt)
        except TwostageError as exc:
            raise ParameterError(f"{where}: {exc}") from None
    elif kind == ENGAGE_KIND:
        check_range(f"{where} target_kN", engage_target(s, nominal) / 1e3,
                    Range(0.0, MAX_FORCE / 1e3, lo_open=True, unit="kN"), ParameterError)
        check_range(f"{where} hold_s", float(option(s, "hold_s")),
                    Range(0.0, MAX_SAMPLES * dt, lo_open=True, unit="s"), ParameterError)
    elif kind == "abs":
        check_range(f"{where} speed_kmh", float(option(s, "speed_kmh")),
                    Range(0.0, MAX_SPEED_KMH, lo_open=True, unit="km/h"), ParameterError)


def resolve(s: Mapping[str, Any], nominal: RigParams) -> dict[str, Any]:
    """The table with every default made explicit at ``nominal``'s levels [kN] (what a
    report shows and a replay passes to ``twostage simulate``); it runs the same.

    Parameters
    ----------
    s : mapping
        The scenario table.
    nominal : RigParams
        The nominal rig the defaults are taken at.
    """
    kind = kind_of(s)
    out: dict[str, Any] = {"kind": kind}
    if kind in FORCE_KINDS:
        out["duration"] = duration(s)
        for key in OPTIONS[kind]:
            out[key] = level(s, key, nominal) / 1e3 if key.endswith("_kN") \
                else float(option(s, key))
    elif kind == ENGAGE_KIND:
        out.update(target_kN=engage_target(s, nominal) / 1e3, hold_s=float(option(s, "hold_s")))
    elif kind == "abs":
        out.update(road=str(option(s, "road")), speed_kmh=float(option(s, "speed_kmh")))
    return {**out, **{k: v for k, v in s.items() if k not in out}}


def simulate_args(s: Mapping[str, Any]) -> list[str]:
    """The ``twostage simulate`` options that run table ``s`` (its keys as given).

    Parameters
    ----------
    s : mapping
        The scenario table.
    """
    kind = kind_of(s)
    args = ["--scenario", kind]
    keys = (("duration",) if kind in FORCE_KINDS else ()) + OPTIONS[kind]
    for key in keys:
        if key in s:
            value = s[key]
            args += [FLAGS[key], value if isinstance(value, str) else repr(value)]
    return args
