"""The whole rig: :class:`RigParams`, its sections composed, the derived quantities, dotted
get and replace, TOML in and out, and what a key cannot act on."""

from __future__ import annotations

import dataclasses
from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from ..errors import ParameterError, shown
from ..textfiles import parse_toml, read_text
from ..units import accepted_units, parse_quantity
from .application import ExperimentParams, LaunchParams, VehicleParams
from .design import ControllerParams, SupervisorParams
from .hardware import (
    AmplifierParams,
    HysteresisParams,
    LoadParams,
    MotorParams,
    PiezoParams,
    ScrewParams,
    SensorParams,
    ThermalParams,
    TimingParams,
)
from .run import SimulationParams
from .schema import _check_value, _document, _range_text, _Section, _spec  # noqa: F401


@dataclass(frozen=True, kw_only=True)
class RigParams:
    """The whole simulated rig: every section, with the paper's rig as default."""

    piezo: PiezoParams = field(default_factory=PiezoParams)
    load: LoadParams = field(default_factory=LoadParams)
    motor: MotorParams = field(default_factory=MotorParams)
    screw: ScrewParams = field(default_factory=ScrewParams)
    hysteresis: HysteresisParams = field(default_factory=HysteresisParams)
    amplifier: AmplifierParams = field(default_factory=AmplifierParams)
    sensor: SensorParams = field(default_factory=SensorParams)
    controller: ControllerParams = field(default_factory=ControllerParams)
    supervisor: SupervisorParams = field(default_factory=SupervisorParams)
    simulation: SimulationParams = field(default_factory=SimulationParams)
    timing: TimingParams = field(default_factory=TimingParams)
    thermal: ThermalParams = field(default_factory=ThermalParams)
    experiments: ExperimentParams = field(default_factory=ExperimentParams)
    vehicle: VehicleParams = field(default_factory=VehicleParams)
    launch: LaunchParams = field(default_factory=LaunchParams)

    def __post_init__(self) -> None:
        for f in dataclasses.fields(self):
            section = SECTIONS[f.name]
            if not isinstance(getattr(self, f.name), section):
                raise ParameterError(f"RigParams({f.name}={shown(getattr(self, f.name))}): "
                                     f"expected a {section.__name__}")

    # --- derived quantities -------------------------------------------------
    @property
    def free_extension_per_state(self) -> float:
        """Stack free extension per unit of the state x of eq. (8) [m/m]: u_max gives the
        free stroke (at the stack's temperature)."""
        return self.piezo.effective_free_stroke / (self.static_gain * self.piezo.u_max)

    @property
    def static_gain(self) -> float:
        """Static displacement per volt of eq. (8), beta / wn^2 [m/V]."""
        return self.piezo.beta / self.piezo.wn**2

    @property
    def stack_stiffness(self) -> float:
        """Stack stiffness K_p = F_bl / x_max [N/m] (section 'Piezoelectric actuator model').

        Temperature scales F_bl and x_max alike, so K_p does not change with it."""
        return self.piezo.blocked_force / self.piezo.free_stroke

    @property
    def force_per_volt(self) -> float:
        """Static force per volt above the preload [N/V].

        ``series``: eq. (3), F_eq = F_bl(U) K_b / (K_b + K_p) with F_bl(U) = F_bl U / u_max.
        ``blocked``: F_bl / u_max. F_bl at the stack's temperature, K_b with the pad's wear.
        """
        f_bl_per_volt = self.piezo.effective_blocked_force / self.piezo.u_max
        if self.load.output_map == "blocked":
            return f_bl_per_volt
        kb, kp = self.load.effective_pad_stiffness, self.stack_stiffness
        return f_bl_per_volt * kb / (kb + kp)

    @property
    def force_per_displacement(self) -> float:
        """Output map K_F: force = preload + K_F * x, x the state of eq. (8) [N/m]."""
        return self.force_per_volt / self.static_gain

    @property
    def slew_rate(self) -> float:
        """Amplifier output slew-rate limit, current_limit / capacitance [V/s] (the
        capacitance at the stack's temperature)."""
        return self.amplifier.current_limit / self.piezo.effective_capacitance

    # --- variation and I/O --------------------------------------------------
    def replace_dotted(self, values: dict[str, Any]) -> RigParams:
        """A copy with values replaced by dotted key (``"controller.lam"``), validated.

        Plain values rebuild only the sections they change (each section and the rig
        validated as on construction); a value given as text with a unit (``"2.5 mm"``)
        goes through :func:`from_dict`, which parses it.

        Parameters
        ----------
        values : dict
            Dotted key -> value.
        """
        tree: dict[str, Any] = {}
        for dotted, value in values.items():
            if isinstance(value, str):
                return self._replace_dotted_parsed(values)
            node = tree
            *path, last = dotted.split(".")
            for part in path:
                node = node.setdefault(part, {})
                if not isinstance(node, dict):
                    raise ParameterError(f"unknown parameter {dotted!r}")
            if isinstance(node.get(last), dict):
                raise ParameterError(f"unknown parameter {dotted!r}")
            node[last] = value
        return _replaced(self, tree, "")  # type: ignore[no-any-return]

    def _replace_dotted_parsed(self, values: dict[str, Any]) -> RigParams:
        """:meth:`replace_dotted` through :func:`from_dict` (parses text with units)."""
        data = to_dict(self)
        for dotted, value in values.items():
            node = data
            *path, last = dotted.split(".")
            for part in path:
                if not isinstance(node.get(part), dict):
                    raise ParameterError(f"unknown parameter {dotted!r}")
                node = node[part]
            if last not in node or isinstance(node[last], dict):
                raise ParameterError(f"unknown parameter {dotted!r}")
            node[last] = value
        return from_dict(data)


def _replaced(obj: Any, tree: dict[str, Any], where: str) -> Any:
    """``obj`` (a parameter dataclass) with the values of the nested ``tree`` replaced."""
    names = {f.name for f in dataclasses.fields(obj)}
    changes: dict[str, Any] = {}
    for key, value in tree.items():
        dotted = f"{where}.{key}" if where else key
        if key not in names:
            raise ParameterError(f"unknown parameter {dotted!r}")
        current = getattr(obj, key)
        if isinstance(value, dict):
            if not dataclasses.is_dataclass(current):
                raise ParameterError(f"unknown parameter {dotted!r}")
            changes[key] = _replaced(current, value, dotted)
        elif dataclasses.is_dataclass(current):
            raise ParameterError(f"unknown parameter {dotted!r}")
        else:
            changes[key] = value
    return dataclasses.replace(obj, **changes)


#: The sections of a rig by their TOML table name.
SECTIONS: dict[str, type] = {
    "piezo": PiezoParams,
    "load": LoadParams,
    "motor": MotorParams,
    "screw": ScrewParams,
    "hysteresis": HysteresisParams,
    "amplifier": AmplifierParams,
    "sensor": SensorParams,
    "controller": ControllerParams,
    "supervisor": SupervisorParams,
    "simulation": SimulationParams,
    "timing": TimingParams,
    "thermal": ThermalParams,
    "experiments": ExperimentParams,
    "vehicle": VehicleParams,
    "launch": LaunchParams,
}


for _name, _cls in SECTIONS.items():
    _document(_cls, f"{_name}.")
_document(RigParams, "")


def truth_of(nominal: RigParams, truth: RigParams | None, alias: RigParams | None,
             alias_name: str) -> RigParams:
    """The simulated truth of a run: ``truth`` (the one name every runner takes), or the
    runner's older keyword ``alias_name`` (``true_rig``, ``plant_rig``; kept for scripts
    that use them), or -- neither given -- the nominal rig itself."""
    if truth is not None and alias is not None and truth is not alias:
        raise ParameterError(f"truth and {alias_name} name the same rig: give one of them")
    chosen = truth if truth is not None else alias
    return nominal if chosen is None else chosen


def check_dotted(key: str, value: Any) -> None:
    """Check one dotted key's value (``"piezo.wn"``) against its own type and range -- not
    against its section's cross-field rules; :class:`ParameterError` naming it otherwise."""
    *path, name = key.split(".")
    cls: Any = RigParams
    for part in path:
        fields = {f.name: f for f in dataclasses.fields(cls)}
        factory = fields[part].default_factory if part in fields else dataclasses.MISSING
        if factory is dataclasses.MISSING:
            raise ParameterError(f"unknown parameter {key!r}")
        cls = type(factory())
    fields = {f.name: f for f in dataclasses.fields(cls)}
    if name not in fields or not fields[name].metadata:
        raise ParameterError(f"unknown parameter {key!r}")
    _check_value(".".join(path), fields[name], value)


def to_dict(obj: Any) -> dict[str, Any]:
    """Parameters as a nested dict of plain values (SI), the TOML layout."""
    out: dict[str, Any] = {}
    for f in dataclasses.fields(obj):
        value = getattr(obj, f.name)
        out[f.name] = to_dict(value) if dataclasses.is_dataclass(value) else value
    return out


def _build(cls: type, data: dict[str, Any], where: str) -> Any:
    if not isinstance(data, dict):
        raise ParameterError(f"[{where}] must be a table of keys, got {data!r}")
    names = {f.name: f for f in dataclasses.fields(cls)}
    kwargs: dict[str, Any] = {}
    for key, value in data.items():
        dotted = f"{where}.{key}" if where else key
        if key not in names:
            raise ParameterError(
                f"unknown parameter {dotted!r}; accepted keys in [{where or 'top level'}]: "
                + ", ".join(names))
        f = names[key]
        sub = f.default_factory() if f.default_factory is not dataclasses.MISSING else None
        if dataclasses.is_dataclass(sub):
            kwargs[key] = _build(type(sub), value, dotted)
            continue
        meta = f.metadata
        if isinstance(value, str) and meta.get("choices") is None:
            parsed = parse_quantity(value, meta["unit"])
            if parsed is None:
                raise ParameterError(
                    f"{dotted} = {value!r}: not a number with an accepted unit "
                    f"({accepted_units(meta['unit']) if meta['unit'] else 'dimensionless'}); "
                    f"accepted range {_range_text(meta)}")
            value = parsed[0]
            if f.type in ("int", int) and float(value).is_integer():
                value = int(value)
        kwargs[key] = value
    return cls(**kwargs)


def from_dict(data: dict[str, Any]) -> RigParams:
    """Build validated :class:`RigParams` from a nested dict (the TOML layout).

    Missing keys take their defaults; unknown keys raise :class:`ParameterError`.
    """
    if not isinstance(data, dict):
        raise ParameterError(f"rig parameters must be a table, got {data!r}")
    for key in data:
        if key not in SECTIONS:
            raise ParameterError(
                f"unknown section [{key}]; accepted sections: " + ", ".join(SECTIONS))
    return RigParams(**{k: _build(SECTIONS[k], v, k) for k, v in data.items()})


def loads_toml(text: str, source: str = "<string>") -> RigParams:
    """Parse rig parameters from TOML text.

    Parameters
    ----------
    text : str
        The TOML text.
    source : str
        Its name in error messages.
    """
    return from_dict(parse_toml(text, source, ParameterError))


def load_toml(path: str | Path) -> RigParams:
    """Read rig parameters from a TOML file (see ``twostage params``).

    Parameters
    ----------
    path : str or Path
        The file.
    """
    path = Path(path)
    return loads_toml(read_text(path, ParameterError), str(path))


def _toml_value(value: Any) -> str:
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, str):
        return f'"{value}"'
    if isinstance(value, int):
        return str(value)
    return repr(float(value))


def _dump_section(obj: Any, name: str, lines: list[str]) -> None:
    doc = (type(obj).__doc__ or "").strip().splitlines()[0]
    lines += ["", f"[{name}]", f"# {doc}"]
    nested = []
    for f in dataclasses.fields(obj):
        value = getattr(obj, f.name)
        if dataclasses.is_dataclass(value):
            nested.append((f.name, value))
            continue
        meta = f.metadata
        unit = f"[{meta['unit']}] " if meta["unit"] else ""
        lines.append(f"{f.name} = {_toml_value(value)}  # {unit}{meta['doc']}; "
                     f"accepted {_range_text(meta)}")
    for sub_name, sub in nested:
        _dump_section(sub, f"{name}.{sub_name}", lines)


def dumps_toml(rig: RigParams) -> str:
    """The full parameter set as commented TOML; :func:`loads_toml` reads it back.

    Parameters
    ----------
    rig : RigParams
        The parameters.
    """
    lines = [
        "# twostage rig parameters. SI units; a value may also be written with a unit,",
        '# e.g. preload = "1.25 kN". Every key is optional: missing keys take these defaults.',
    ]
    for f in dataclasses.fields(rig):
        _dump_section(getattr(rig, f.name), f.name, lines)
    return "\n".join(lines) + "\n"


def update_toml(text: str, values: Mapping[str, Any]) -> str:
    """A user's TOML ``text`` with the dotted ``values`` set (``"piezo.wn"`` in its
    ``[piezo]`` table, a table added where the file has none), everything else -- their
    comments, order, layout, units written as text and keys not named -- as it was. By
    tomlkit, a round-trip TOML library (the standard library's tomllib only reads).

    Parameters
    ----------
    text : str
        The user's file.
    values : mapping of str to value
        Dotted keys and their new values (SI).

    Returns
    -------
    str
        The updated file.
    """
    import tomlkit

    doc = tomlkit.parse(text)
    for key, value in values.items():
        *tables, name = key.split(".")
        node: Any = doc
        for t in tables:
            if t not in node:
                node[t] = tomlkit.table()
            node = node[t]
        node[name] = value
    out = tomlkit.dumps(doc)
    return out if out.endswith("\n") else out + "\n"


def inert_reason(rig: RigParams, key: str) -> tuple[str, tuple[str, ...]] | None:
    """Why the dotted ``key`` cannot change any output of ``rig``, and the keys that would
    let it act (empty: nothing does); None when it can act.

    ``piezo.beta`` never acts: forces are ``preload + K_F x`` with ``K_F = force_per_volt
    wn^2 / beta`` and ``x`` proportional to beta, so it cancels out of every force.
    """
    if key == "piezo.beta":
        return ("piezo.beta cancels out of every force (F = preload + K_F x, K_F = "
                "force_per_volt wn^2 / beta, x proportional to beta): change "
                "piezo.blocked_force or load.pad_stiffness for the force per volt, piezo.wn "
                "and piezo.zeta for the dynamics", ())
    h = rig.hysteresis
    rules: tuple[tuple[str, bool, str, str], ...] = (
        ("hysteresis.bouc_wen.", h.model != "bouc-wen", "hysteresis.model",
         f"hysteresis.model = {h.model!r}"),
        ("hysteresis.prandtl_ishlinskii.", h.model != "prandtl-ishlinskii", "hysteresis.model",
         f"hysteresis.model = {h.model!r}"),
        ("hysteresis.preisach.", h.model != "preisach", "hysteresis.model",
         f"hysteresis.model = {h.model!r}"),
        ("hysteresis.creep.tau_min", h.creep.gamma == 0.0, "hysteresis.creep.gamma",
         "hysteresis.creep.gamma = 0 (no creep)"),
        ("hysteresis.creep.decades", h.creep.gamma == 0.0, "hysteresis.creep.gamma",
         "hysteresis.creep.gamma = 0 (no creep)"),
        ("sensor.adc_range", rig.sensor.adc_bits == 0, "sensor.adc_bits",
         "sensor.adc_bits = 0 (no ADC)"),
        ("thermal.ambient_temperature", not rig.thermal.model, "thermal.model",
         "thermal.model = false"),
        ("thermal.thermal_resistance", not rig.thermal.model, "thermal.model",
         "thermal.model = false"),
        ("thermal.time_constant", not rig.thermal.model, "thermal.model",
         "thermal.model = false"),
    )
    for prefix, inert, enabler, because in rules:
        if key.startswith(prefix) and inert:
            return f"{key} has no effect while {because}", (enabler,)
    return None


def inert_notes(rig: RigParams, keys: Mapping[str, Any] | tuple[str, ...]) -> list[str]:
    """One note per key of ``keys`` that cannot act on ``rig`` (see :func:`inert_reason`)."""
    notes = []
    for key in keys:
        why = inert_reason(rig, key)
        # piezo.beta at its default, or set with piezo.wn (a model fitted as a whole, as
        # twostage identify writes it: there beta is the displacement per volt the
        # displacement sensor measured), is no knob turned in vain
        if why is not None and not (key == "piezo.beta" and (
                (isinstance(keys, Mapping) and keys[key] == PiezoParams().beta)
                or "piezo.wn" in keys)):
            notes.append(why[0])
    return notes
