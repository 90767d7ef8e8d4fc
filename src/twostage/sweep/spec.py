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
    kind = "sine"            # "step", "sine", "square" or "engage"
    freq = 10.0              # sine / square [Hz]
    duration = 1.0           # [s]

    [criteria]               # optional: what counts as meeting the specification
    rms_error_pct = 5.0      # at most
    settling_time_s = 0.1

:func:`load_spec` validates it -- unknown keys, wrong types, empty ranges and parameters
the rig does not have all raise :class:`~twostage.errors.ParameterError` naming the key --
and :func:`scenarios` expands it into the deterministic list of scenarios.
"""

from __future__ import annotations

import itertools
import math
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from ..errors import ParameterError, Range
from ..params import RigParams
from ..textfiles import parse_toml, read_text

SAMPLINGS = ("grid", "random", "lhs")
KINDS = ("step", "sine", "square", "engage")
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

    def grid(self) -> tuple[float, ...]:
        """The values of a grid sweep."""
        if self.values:
            return self.values
        assert self.low is not None and self.high is not None and self.points is not None
        if self.scale == "log":
            return tuple(float(v) for v in np.geomspace(self.low, self.high, self.points))
        return tuple(float(v) for v in np.linspace(self.low, self.high, self.points))

    def from_unit(self, q: float) -> float:
        """The value at ``q`` in [0, 1) of the range (random / lhs)."""
        if self.values:
            return self.values[min(int(q * len(self.values)), len(self.values) - 1)]
        assert self.low is not None and self.high is not None
        if self.scale == "log":
            return float(math.exp(math.log(self.low) + q * (math.log(self.high)
                                                             - math.log(self.low))))
        return float(self.low + q * (self.high - self.low))


@dataclass(frozen=True, kw_only=True)
class SweepSpec:
    """A validated sweep."""

    name: str
    sampling: str
    samples: int
    repetitions: int
    seed: int
    axes: tuple[Axis, ...]
    scenario: dict[str, Any]
    criteria: dict[str, float] = field(default_factory=dict)
    base: dict[str, Any] = field(default_factory=dict)  #: fixed rig overrides
    engine: str = "auto"  #: "batch", "single" or "auto" (batch when possible)

    @property
    def size(self) -> int:
        """Number of scenarios."""
        points = math.prod(len(a.grid()) for a in self.axes) if self.sampling == "grid" \
            else self.samples
        return points * self.repetitions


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
    ends = axis.values or (float(axis.low or 0.0), float(axis.high or 0.0))
    for value in ends:
        try:
            rig.replace_dotted({key: int(value) if isinstance(current, int) else value})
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
    ints = {}
    for key, default, lo in (("samples", 100, 1), ("repetitions", 1, 1), ("seed", 0, 0)):
        v = sw.get(key, default)
        if isinstance(v, bool) or not isinstance(v, int) or v < lo:
            raise ParameterError(f"[sweep] {key} = {v!r}: expected an integer >= {lo}")
        ints[key] = v
    base = data.get("rig", {})
    try:
        rig = rig.replace_dotted(base) if base else rig
    except ParameterError as exc:
        raise ParameterError(f"[rig]: {exc}") from None
    params = data.get("parameters", {})
    if not params:
        raise ParameterError(f"{source}: [parameters] is empty: nothing to sweep")
    axes = tuple(_axis(k, v, rig) for k, v in params.items())
    if sampling == "grid":
        for a in axes:
            if not a.values and a.points is None:
                raise ParameterError(f"[parameters] {a.key!r}: a grid needs values = [...] or "
                                     "points = N")
    sc = dict(data.get("scenario", {}))
    kind = sc.get("kind", "step")
    if kind not in KINDS:
        raise ParameterError(f"[scenario] kind = {kind!r}: accepted " + ", ".join(KINDS))
    allowed = {"kind", "duration", "freq", "final_kN", "target_kN", "mean_kN", "amplitude_kN",
               "low_kN", "high_kN"}
    extra = set(sc) - allowed
    if extra:
        raise ParameterError(f"[scenario]: unknown keys {sorted(extra)}; accepted "
                             + ", ".join(sorted(allowed)))
    for key, value in sc.items():
        if key != "kind":
            v = _number(f"[scenario] {key}", value)
            if v <= 0 and key in ("duration", "freq", "target_kN"):
                raise ParameterError(f"[scenario] {key} = {v!r} is out of range: accepted (0, inf)")
    criteria = {}
    for key, value in data.get("criteria", {}).items():
        if key not in CRITERIA:
            raise ParameterError(f"[criteria] {key!r}: accepted " + ", ".join(CRITERIA))
        criteria[key] = _number(f"[criteria] {key}", value)
    return SweepSpec(name=str(sw.get("name", "sweep")), sampling=sampling, axes=axes,
                     scenario=sc, criteria=criteria, base=dict(base), engine=engine, **ints)


def load_spec(path: str | Path) -> SweepSpec:
    """Read and validate a specification file."""
    path = Path(path)
    data = parse_toml(read_text(path, ParameterError), repr(str(path)), ParameterError)
    return parse_spec(data, source=str(path))


def scenarios(spec: SweepSpec) -> list[Scenario]:
    """Every scenario of the sweep, in id order (deterministic)."""
    if spec.sampling == "grid":
        points = [dict(zip([a.key for a in spec.axes], combo))
                  for combo in itertools.product(*(a.grid() for a in spec.axes))]
    else:
        d = len(spec.axes)
        if spec.sampling == "lhs":
            from scipy.stats import qmc

            unit = qmc.LatinHypercube(d=d, seed=spec.seed).random(spec.samples)
        else:
            unit = np.random.default_rng(spec.seed).random((spec.samples, d))
        points = [{a.key: a.from_unit(float(q)) for a, q in zip(spec.axes, row)}
                  for row in unit]
    out = []
    for rep in range(spec.repetitions):
        for i, values in enumerate(points):
            sid = rep * len(points) + i
            out.append(Scenario(id=sid, values=values, seed=spec.seed * 1_000_003 + sid))
    return out
