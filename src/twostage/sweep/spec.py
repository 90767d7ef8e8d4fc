"""Sweep specifications: which rig or controller parameters vary, how, over which scenario.

A specification is a TOML file::

    [sweep]
    name = "robustness"
    sampling = "grid"        # "grid", "random" or "lhs" (Latin hypercube)
    samples = 100            # random / lhs only
    repetitions = 2          # each parameter point with this many noise seeds
    seed = 0
    engine = "auto"          # "batch" (vectorised), "single" (one run each) or "auto"

    [parameters]             # any dotted rig key (see `twostage params`), controller.* too
    "piezo.wn" = { values = [900.0, 1113.0, 1300.0] }             # grid: listed values
    "piezo.zeta" = { low = 0.5, high = 1.0, points = 5 }           # grid: a linspace
    "sensor.noise_std" = { low = 1.0, high = 50.0, scale = "log" }  # random / lhs range

    [scenario]
    kind = "sine"            # "step", "sine", "square", "engage", "abs", "clutch-launch"
    freq_Hz = 10.0           # sine / square (also accepted as freq)
    duration_s = 1.0         # (also accepted as duration)
    controller = "mpc"       # any --controller name, yours too (module:ClassOrFactory)

    [criteria]               # optional: what counts as meeting the specification
    rms_error_pct = 5.0      # at most
    settling_time_s = 0.1

:func:`load_spec` validates it -- unknown keys, wrong types, empty ranges and parameters
the rig does not have all raise :class:`~twostage.errors.ParameterError` naming the key --
and :func:`scenarios` expands it into the deterministic list of scenarios.
"""

from __future__ import annotations

import dataclasses
import itertools
import math
from collections.abc import Callable, Iterable, Iterator
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from ..errors import ParameterError, Range
from ..limits import MAX_SCENARIOS, MAX_SEED, SECONDS_PER_SAMPLE
from ..params import RigParams, check_dotted, inert_reason
from ..sim import scenario as scn
from ..textfiles import parse_toml, read_text

SAMPLINGS = ("grid", "random", "lhs")
#: The kinds a sweep may run: the scenario model's.
KINDS = scn.TABLE_KINDS
CRITERIA = ("rms_error_pct", "max_error_kN", "settling_time_s", "overshoot_pct",
            "preload_error_pct", "engagement_time_s")


@dataclass(frozen=True, kw_only=True)
class Axis:
    """One swept parameter: a dotted rig key with listed values or a range."""

    key: str
    values: tuple[float, ...] = ()
    low: float | None = None
    high: float | None = None
    points: int | None = None
    scale: str = "linear"
    integer: bool = False  #: an integer parameter: values are rounded (and recorded so)

    @property
    def count(self) -> int:
        """How many values a grid takes (without making them)."""
        return len(self.values) if self.values else int(self.points or 0)

    def grid(self) -> tuple[float, ...]:
        """The values of a grid sweep."""
        if self.values:
            return self.values
        assert self.low is not None and self.high is not None and self.points is not None
        if self.scale == "log":
            values = np.geomspace(self.low, self.high, self.points)
        else:
            values = np.linspace(self.low, self.high, self.points)
        return tuple(float(round(v)) if self.integer else float(v) for v in values)

    def from_unit(self, q: float) -> float:
        """The value at ``q`` in [0, 1) of the range (random / lhs)."""
        if self.values:
            return self.values[min(int(q * len(self.values)), len(self.values) - 1)]
        assert self.low is not None and self.high is not None
        if self.scale == "log":
            v = math.exp(math.log(self.low) + q * (math.log(self.high) - math.log(self.low)))
        else:
            v = self.low + q * (self.high - self.low)
        return float(round(v)) if self.integer else float(v)

    @property
    def ends(self) -> tuple[float, float]:
        """The smallest and the largest value the axis takes."""
        if self.values:
            return min(self.values), max(self.values)
        assert self.low is not None and self.high is not None
        return (float(round(self.low)), float(round(self.high))) if self.integer \
            else (self.low, self.high)


@dataclass(frozen=True, kw_only=True)
class SweepSpec:
    """A validated sweep (:func:`load_spec` makes one; the module docstring has the file).

    Parameters
    ----------
    name : str
        The ``[sweep]`` name.
    sampling : str
        ``"grid"``, ``"random"`` or ``"lhs"``.
    samples : int
        Points of a random or Latin-hypercube sweep.
    repetitions : int
        Noise seeds per point.
    seed : int
        The sweep's seed.
    axes : tuple of Axis
        The swept parameters.
    scenario : dict
        The ``[scenario]`` table (its ``controller`` too).
    criteria : dict of float
        The ``[criteria]``: metric -> the most it may be.
    base : dict
        Fixed rig overrides (``[rig]``).
    engine : str
        ``"batch"``, ``"single"`` or ``"auto"`` (batch when possible).
    """

    name: str
    sampling: str
    samples: int
    repetitions: int
    seed: int
    axes: tuple[Axis, ...]
    scenario: dict[str, Any]
    criteria: dict[str, float] = field(default_factory=dict)
    base: dict[str, Any] = field(default_factory=dict)  #: Fixed rig overrides.
    engine: str = "auto"  #: "batch", "single" or "auto" (batch when possible).

    @property
    def controller(self) -> str:
        """The controller every scenario runs (``[scenario] controller``, default mpc)."""
        return str(self.scenario.get("controller", "mpc"))

    @property
    def points(self) -> int:
        """Number of parameter points (scenarios without the repetitions)."""
        return math.prod(a.count for a in self.axes) if self.sampling == "grid" \
            else self.samples

    @property
    def size(self) -> int:
        """Number of scenarios (computed, never made: a 1e20-point grid is refused fast)."""
        return self.points * self.repetitions


def check_controller(kind: str, name: Any) -> None:
    """Refuse a controller that does not exist, or cannot run a scenario of ``kind``."""
    from ..control.catalog import entry

    if not isinstance(name, str):
        raise ParameterError(f"[scenario] controller = {name!r}: expected a controller name")
    # a clear error for an unknown one, or one of the user's that fails to load
    if not entry(name).hands_over and kind in scn.ACTUATOR_KINDS:
        raise ParameterError(f"[scenario] controller = {name!r} cannot run kind = {kind!r}: "
                             "it cannot take over from the stroke phase at the latched voltage")


def with_controller(spec: SweepSpec, name: str) -> SweepSpec:
    """``spec`` with every scenario run by controller ``name`` (``twostage sweep
    --controller``); recorded in the spec, so a resumed sweep must name the same one."""
    check_controller(spec.scenario.get("kind", "step"), name)
    return dataclasses.replace(spec, scenario={**spec.scenario, "controller": name})


@dataclass(frozen=True, kw_only=True)
class Scenario:
    """One run of a sweep: its id, parameter values and noise seed."""

    id: int
    values: dict[str, float]
    seed: int


def _number(where: str, value: Any) -> float:
    if isinstance(value, bool) or not isinstance(value, (int, float)) or \
            (value not in Range(None, None)):  # NaN, inf, and integers beyond any float
        raise ParameterError(f"{where} = {value!r}: expected a finite number")
    return float(value)


def _axis(key: str, data: Any, rig: RigParams) -> Axis:
    where = f"[parameters] {key!r}"
    if not isinstance(data, dict):
        raise ParameterError(f"{where} = {data!r}: expected a table such as "
                             "{ values = [...] } or { low = ..., high = ... }")
    unknown = set(data) - {"values", "low", "high", "points", "scale"}
    if unknown:
        raise ParameterError(f"{where}: unknown keys {sorted(unknown)}; accepted values, low, "
                             "high, points, scale")
    scale = data.get("scale", "linear")
    if scale not in ("linear", "log"):
        raise ParameterError(f"{where}.scale = {scale!r}: accepted 'linear', 'log'")
    if "values" in data:
        values = data["values"]
        if not isinstance(values, list) or not values:
            raise ParameterError(f"{where}.values: expected a non-empty list of numbers")
        axis = Axis(key=key, values=tuple(_number(f"{where}.values", v) for v in values),
                    scale=scale)
    else:
        if "low" not in data or "high" not in data:
            raise ParameterError(f"{where}: give values = [...] or both low and high")
        low, high = _number(f"{where}.low", data["low"]), _number(f"{where}.high", data["high"])
        if not low < high:
            raise ParameterError(f"{where}: low = {low!r} must be below high = {high!r}")
        if scale == "log" and low <= 0:
            raise ParameterError(f"{where}: a log scale needs low > 0 (got {low!r})")
        points = data.get("points")
        if points is not None and (isinstance(points, bool) or not isinstance(points, int)
                                   or points < 2):
            raise ParameterError(f"{where}.points = {points!r}: expected an integer >= 2")
        axis = Axis(key=key, low=low, high=high, points=points, scale=scale)
    current = getattr_dotted(rig, key)
    why = inert_reason(rig, key)
    if why is not None and not why[1]:  # nothing can make it act: refuse (see also parse_spec)
        raise ParameterError(f"{where}: sweeping it changes no output: {why[0]}")
    if key == "simulation.seed":
        raise ParameterError(f"{where}: the noise seed is set per scenario, from [sweep] seed and "
                             "the scenario's id; sweep repetitions = K for K seeds instead")
    if isinstance(current, int):
        given = axis.values or (axis.low, axis.high)
        for value in given:
            if value is not None and not float(value).is_integer():
                raise ParameterError(f"{where} = {value!r}: {key} takes integers only")
        axis = dataclasses.replace(axis, integer=True)
    for value in axis.values or (axis.low, axis.high):
        try:  # the key's own type and range; cross-field rules are checked on corners
            check_dotted(key, int(value) if axis.integer else value)  # type: ignore[arg-type]
        except ParameterError as exc:
            raise ParameterError(f"{where}: {exc}") from None
    return axis


def getattr_dotted(rig: RigParams, key: str) -> Any:
    """The rig's value of a dotted key; ParameterError if there is none."""
    node: Any = rig
    for part in key.split("."):
        if not hasattr(node, part):
            raise ParameterError(f"[parameters] {key!r}: the rig has no such parameter "
                                 "(see 'twostage params')")
        node = getattr(node, part)
    if isinstance(node, (bool, str)) or not isinstance(node, (int, float)):
        raise ParameterError(f"[parameters] {key!r}: not a numeric parameter")
    return node


def parse_spec(data: dict[str, Any], rig: RigParams | None = None,
               source: str = "<spec>") -> SweepSpec:
    """Validate a specification table (the TOML layout)."""
    rig = rig or RigParams()
    unknown = set(data) - {"sweep", "parameters", "scenario", "criteria", "rig"}
    if unknown:
        raise ParameterError(f"{source}: unknown sections {sorted(unknown)}; accepted "
                             "[sweep], [parameters], [scenario], [criteria], [rig]")
    sw = data.get("sweep", {})
    bad = set(sw) - {"name", "sampling", "samples", "repetitions", "seed", "engine"}
    if bad:
        raise ParameterError(f"[sweep]: unknown keys {sorted(bad)}; accepted name, sampling, "
                             "samples, repetitions, seed, engine")
    engine = sw.get("engine", "auto")
    if engine not in ("auto", "batch", "single"):
        raise ParameterError(f"[sweep] engine = {engine!r}: accepted 'auto', 'batch', 'single'")
    sampling = sw.get("sampling", "grid")
    if sampling not in SAMPLINGS:
        raise ParameterError(f"[sweep] sampling = {sampling!r}: accepted " + ", ".join(SAMPLINGS))
    from ..errors import check_int

    ints = {key: check_int(f"[sweep] {key}", sw.get(key, default), lo, hi)
            for key, default, lo, hi in (("samples", 100, 1, MAX_SCENARIOS),
                                         ("repetitions", 1, 1, MAX_SCENARIOS),
                                         ("seed", 0, 0, MAX_SEED))}
    from ..presets import expand_preset

    base = data.get("rig", {})
    if not isinstance(base, dict):
        raise ParameterError(f"[rig] must be a table of keys, got {base!r}")
    base = expand_preset(base, "[rig]")
    try:
        rig = rig.replace_dotted(base) if base else rig
    except ParameterError as exc:
        raise ParameterError(f"[rig]: {exc}") from None
    params = data.get("parameters", {})
    if not params:
        raise ParameterError(f"{source}: [parameters] is empty: nothing to sweep")
    axes = tuple(_axis(k, v, rig) for k, v in params.items())
    swept = {a.key for a in axes}
    for a in axes:  # a key that cannot act unless another is swept too (or set in [rig])
        why = inert_reason(rig, a.key)
        if why is not None and not swept.intersection(why[1]):
            raise ParameterError(f"[parameters] {a.key!r}: sweeping it changes no output: "
                                 f"{why[0]}; set {' or '.join(why[1])} in [rig] or sweep it too")
    if sampling == "grid":
        for a in axes:
            if not a.values and a.points is None:
                raise ParameterError(f"[parameters] {a.key!r}: a grid needs values = [...] or "
                                     "points = N")
    from ..vehicle.tyre import ROADS

    sc = scn.check_table(data.get("scenario", {}), "[scenario]", roads=ROADS,
                         extra=("controller",))
    kind = sc["kind"]
    if "controller" in sc:
        check_controller(kind, sc["controller"])
    criteria = {}
    for key, value in data.get("criteria", {}).items():
        if key not in CRITERIA:
            raise ParameterError(f"[criteria] {key!r}: accepted " + ", ".join(CRITERIA))
        criteria[key] = _number(f"[criteria] {key}", value)
    spec = SweepSpec(name=str(sw.get("name", "sweep")), sampling=sampling, axes=axes,
                     scenario=sc, criteria=criteria, base=dict(base), engine=engine, **ints)
    _check_size(spec, rig.controller.dt)
    _check_corners(spec, rig)
    scn.check_scenario(sc, "[scenario]", rig)  # what the base rig's runs could follow
    return spec


#: Corners of the parameter box checked at validation (all of them up to 8 axes).
MAX_CORNERS = 256


def _check_size(spec: SweepSpec, dt: float) -> None:
    """Refuse a sweep too large to run before anything is made (docs/limits.md); ``dt``
    [s], the base rig's sample time, for the estimate."""
    for a in spec.axes:
        if a.count > MAX_SCENARIOS:
            raise ParameterError(f"[parameters] {a.key!r}.points = {a.count}: accepted up to "
                                 f"{MAX_SCENARIOS} (the most scenarios of a sweep)")
    if spec.sampling != "grid" and spec.samples > MAX_SCENARIOS:
        raise ParameterError(f"[sweep] samples = {spec.samples}: accepted up to {MAX_SCENARIOS}")
    if spec.size > MAX_SCENARIOS:
        per_run = spec.scenario.get("duration", 1.0) / dt * SECONDS_PER_SAMPLE
        raise ParameterError(
            f"the sweep has {spec.size:.3g} scenarios ({spec.points:.3g} points x "
            f"{spec.repetitions} repetitions; about {spec.size * per_run / 3600:.3g} core-hours "
            f"at {per_run:.3g} s each): accepted up to {MAX_SCENARIOS:.0e}")


def _check_corners(spec: SweepSpec, rig: RigParams) -> None:
    """The swept values together: each corner of the parameter box is a rig, checked with
    every cross-field rule. A sweep none of whose corners is a valid rig is refused; one
    with some invalid combinations runs, and records each as a fault row."""
    ends = [a.ends for a in spec.axes]
    corners = list(itertools.product(*ends)) if len(ends) <= 8 else [
        tuple(e[(i >> j) & 1] for j, e in enumerate(ends)) for i in range(MAX_CORNERS)]
    first: ParameterError | None = None
    for corner in corners:
        values = {a.key: (int(v) if a.integer else v) for a, v in zip(spec.axes, corner)}
        try:
            rig.replace_dotted(values)
            return
        except ParameterError as exc:
            first = first or exc
    raise ParameterError(f"[parameters]: no combination of the swept values is a valid rig "
                         f"(at the corner {dict(zip([a.key for a in spec.axes], corners[0]))}: "
                         f"{first})")


def load_spec(path: str | Path) -> SweepSpec:
    """Read and validate a specification file.

    Parameters
    ----------
    path : str or Path
        The TOML file.
    """
    path = Path(path)
    data = parse_toml(read_text(path, ParameterError), repr(str(path)), ParameterError)
    return parse_spec(data, source=str(path))


def point_of(spec: SweepSpec) -> Callable[[int], dict[str, float]]:
    """The function from a point's index to its parameter values (nothing made in advance
    for a grid; the unit samples of random / lhs, once)."""
    keys = [a.key for a in spec.axes]
    if spec.sampling == "grid":
        grids = [a.grid() for a in spec.axes]
        counts = [len(g) for g in grids]

        def grid_point(i: int) -> dict[str, float]:
            values = []
            for g, n in zip(reversed(grids), reversed(counts)):  # the last axis fastest
                i, j = divmod(i, n)
                values.append(g[j])
            return dict(zip(keys, reversed(values)))
        return grid_point
    d = len(spec.axes)
    if spec.sampling == "lhs":
        from scipy.stats import qmc

        unit = qmc.LatinHypercube(d=d, seed=spec.seed).random(spec.samples)
    else:
        unit = np.random.default_rng(spec.seed).random((spec.samples, d))
    return lambda i: {a.key: a.from_unit(float(q)) for a, q in zip(spec.axes, unit[i])}


def iter_scenarios(spec: SweepSpec, ids: Iterable[int]) -> Iterator[Scenario]:
    """The scenarios of ``ids``, made one at a time (deterministic: the same as
    :func:`scenarios` gives for them)."""
    point = point_of(spec)
    points = spec.points
    for sid in ids:
        yield Scenario(id=sid, values=point(sid % points), seed=spec.seed * 1_000_003 + sid)


def scenarios(spec: SweepSpec) -> list[Scenario]:
    """Every scenario of the sweep, in id order (deterministic)."""
    return list(iter_scenarios(spec, range(spec.size)))
