"""Uncertainty sets: which true-rig parameters are uncertain, how they are distributed, and
what is scored on each sample.

A set is a TOML file (``twostage robustness --set SET.toml``; the shipped default is
``default_set.toml`` beside this module, printed by ``twostage robustness --print-set``)::

    [set]
    name = "default"
    samples = 100          # rigs drawn from the distributions
    sampling = "lhs"       # "lhs" (Latin hypercube) or "random"
    seed = 0               # the draw and every sample's noise seed
    controllers = ["mpc", "constrained-mpc", "pid"]      # catalog names
    scenarios = ["step", "sine1", "sine10", "engage"]     # keys of SCENARIOS, or of [scenarios]

    [rig]                  # the nominal rig: these over the defaults (the controllers' model)
    "sensor.noise_std" = 5.0

    [parameters]           # the uncertain true-rig parameters (dotted keys, `twostage params`)
    "piezo.wn" = { dist = "uniform", relative = 0.2 }            # nominal x (1 +- 0.2)
    "load.preload" = { dist = "normal", relative_std = 0.05, relative = 0.1 }  # truncated
    "sensor.bandwidth" = { dist = "log-uniform", low = 150.0, high = 1000.0 }
    "hysteresis.creep.gamma" = { dist = "choice", values = [0.0, 0.015] }

    [scenarios.sine7]      # an extra scenario (kinds as in `twostage sweep`)
    kind = "sine"
    freq = 7.0

    [specs]                # the user's specification, judged per sample (see claims.py)
    settling_time_s = 0.2
    rms_10hz_pct = 5.0
    preload_tolerance_pct = 5.0
    engagement_time_s = 0.5

Distributions: ``uniform`` (``low``/``high``, ``relative`` r: nominal (1 +- r), or
``factor = [a, b]``: nominal a .. nominal b, for a range that is not symmetric),
``normal`` (``mean``/``std``, or ``relative_std`` of the nominal; always truncated, at
``low``/``high`` or at nominal (1 +- ``relative``)), ``log-uniform`` (``low``/``high`` > 0)
and ``choice`` (``values``, optional ``weights``). Every value is checked against the
parameter's accepted range when the set is read, so a set never samples an invalid
parameter; combinations that break a cross-field rule become fault rows.

:func:`draw` maps the unit hypercube (Latin hypercube or uniform random, seeded) through
each distribution's inverse CDF: the same set and seed give the same samples everywhere.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass, field
from importlib import resources
from pathlib import Path
from typing import Any

import numpy as np

from ..errors import ParameterError, Range, check_int
from ..params import RigParams, check_dotted, inert_reason
from ..sim import scenario as scn
from ..textfiles import parse_toml, read_text

DISTRIBUTIONS = ("uniform", "normal", "log-uniform", "choice")
SAMPLINGS = ("lhs", "random")
#: Built-in scenarios and the kinds a set may use: the scenario model's
#: (:mod:`twostage.sim.scenario`).
BUILTIN_SCENARIOS = scn.BUILTIN
SCENARIO_KINDS = scn.TABLE_KINDS
builtin_scenarios = scn.builtin
#: The specification judged per sample, with its default (docs/robustness.md).
SPEC_DEFAULTS = {"settling_time_s": 0.2, "offset_free_kN": 0.01, "rms_10hz_pct": 5.0,
                 "preload_tolerance_pct": 5.0, "engagement_time_s": 0.5}
#: Keys that act on the stroke phase only: a force-phase scenario cannot see them.
STROKE_ONLY = ("load.gap", "thermal.", "motor.", "screw.", "supervisor.", "stroke.",
               "vehicle.", "engine.")
#: The shipped sets, by the name ``--set`` takes instead of a file (``docs/robustness.md``):
#: ``default`` (the clutch class), ``brake`` (the disc brake at its running clearance, a
#: caliper-mounted stack, the pads' friction, an ABS stop).
SHIPPED_SETS = {"default": "default_set.toml", "brake": "brake_set.toml"}


@dataclass(frozen=True, kw_only=True)
class Distribution:
    """One uncertain parameter.

    Attributes
    ----------
    key
        the dotted rig key
    dist
        one of :data:`DISTRIBUTIONS`
    low, high
        the support (uniform, log-uniform; the truncation of a normal)
    mean, std
        a normal's (before truncation)
    values, weights
        a choice's
    integer
        the parameter takes integers (values are rounded)
    """

    key: str
    dist: str
    low: float = 0.0
    high: float = 0.0
    mean: float = 0.0
    std: float = 0.0
    values: tuple[float, ...] = ()
    weights: tuple[float, ...] = ()
    integer: bool = False

    @property
    def bounds(self) -> tuple[float, float]:
        """The smallest and the largest value it takes."""
        if self.dist == "choice":
            return min(self.values), max(self.values)
        return self.low, self.high

    def from_unit(self, q: Any) -> Any:
        """The values at quantiles ``q`` in [0, 1) (the inverse CDF), as an array."""
        q = np.asarray(q, dtype=float)
        if self.dist == "uniform":
            v = self.low + q * (self.high - self.low)
        elif self.dist == "log-uniform":
            v = np.exp(math.log(self.low) + q * (math.log(self.high) - math.log(self.low)))
        elif self.dist == "normal":
            from scipy.stats import truncnorm

            a, b = (self.low - self.mean) / self.std, (self.high - self.mean) / self.std
            v = truncnorm.ppf(q, a, b, loc=self.mean, scale=self.std)
            v = np.clip(v, self.low, self.high)
        else:
            cum = np.cumsum(self.weights) / np.sum(self.weights)
            idx = np.minimum(np.searchsorted(cum, q, side="right"), len(self.values) - 1)
            v = np.asarray(self.values)[idx]
        return np.round(v) if self.integer else v


@dataclass(frozen=True, kw_only=True)
class UncertaintySet:
    """A validated uncertainty set (see the module docstring)."""

    name: str
    samples: int
    sampling: str
    seed: int
    controllers: tuple[str, ...]
    scenarios: dict[str, dict[str, Any]]
    parameters: tuple[Distribution, ...]
    base: dict[str, Any] = field(default_factory=dict)
    specs: dict[str, float] = field(default_factory=lambda: dict(SPEC_DEFAULTS))
    source: str = "<set>"

    @property
    def keys(self) -> tuple[str, ...]:
        """The uncertain parameters' dotted keys, in the file's order."""
        return tuple(p.key for p in self.parameters)

    def nominal(self) -> RigParams:
        """The nominal rig: ``[rig]`` over the defaults (made once)."""
        cached = self.__dict__.get("_nominal")
        if cached is None:
            cached = RigParams().replace_dotted(self.base) if self.base else RigParams()
            object.__setattr__(self, "_nominal", cached)
        return cached

    def scenario_keys(self) -> tuple[str, ...]:
        """The scenarios, in the set's order."""
        return tuple(self.scenarios)

    def notes(self) -> list[str]:
        """What in the set cannot act (printed as warnings, kept in ``summary.json``)."""
        out = []
        nominal = self.nominal()
        if "mpc-delay-compensated" in self.controllers and \
                int(round(nominal.timing.io_delay)) == 0:
            out.append("mpc-delay-compensated predicts over the nominal timing.io_delay = "
                       f"{nominal.timing.io_delay:g} rounded to whole samples, 0: it is the "
                       "paper's MPC itself; set timing.io_delay in [rig]")
        return out

    def with_samples(self, samples: int) -> UncertaintySet:
        """The same set with another number of samples."""
        from dataclasses import replace

        from ..limits import MAX_SCENARIOS

        check_int("samples", samples, 1, MAX_SCENARIOS)
        return replace(self, samples=samples)


def _number(where: str, value: Any) -> float:
    if isinstance(value, bool) or value not in Range(None, None):
        raise ParameterError(f"{where} = {value!r}: expected a finite number")
    return float(value)


def _distribution(key: str, data: Any, nominal: RigParams) -> Distribution:
    where = f"[parameters] {key!r}"
    from ..sweep.spec import getattr_dotted

    current = getattr_dotted(nominal, key)
    why = inert_reason(nominal, key)
    if why is not None and not why[1]:
        raise ParameterError(f"{where}: varying it changes no output: {why[0]}")
    if key == "simulation.seed" or key.startswith("controller."):
        raise ParameterError(f"{where}: the set varies the true rig; the noise seed comes from "
                             "[set] seed, and the controller is designed from the nominal rig")
    if not isinstance(data, dict):
        raise ParameterError(f"{where} = {data!r}: expected a table such as "
                             "{ dist = \"uniform\", low = ..., high = ... }")
    dist = data.get("dist", "uniform")
    if dist not in DISTRIBUTIONS:
        raise ParameterError(f"{where}.dist = {dist!r}: accepted " + ", ".join(DISTRIBUTIONS))
    allowed = {"uniform": {"low", "high", "relative", "factor"},
               "log-uniform": {"low", "high", "relative", "factor"},
               "normal": {"mean", "std", "relative_std", "low", "high", "relative"},
               "choice": {"values", "weights"}}[dist] | {"dist"}
    unknown = set(data) - allowed
    if unknown:
        raise ParameterError(f"{where}: unknown keys {sorted(unknown)} for dist = {dist!r}; "
                             f"accepted {', '.join(sorted(allowed))}")
    nom = float(current)
    integer = isinstance(current, int)
    out: dict[str, Any] = {"key": key, "dist": dist, "integer": integer}
    if dist == "choice":
        values = data.get("values")
        if not isinstance(values, list) or not values:
            raise ParameterError(f"{where}.values: expected a non-empty list of numbers")
        vals = tuple(_number(f"{where}.values", v) for v in values)
        weights = data.get("weights", [1.0] * len(vals))
        if not isinstance(weights, list) or len(weights) != len(vals):
            raise ParameterError(f"{where}.weights: expected {len(vals)} numbers, one per value")
        ws = tuple(_number(f"{where}.weights", w) for w in weights)
        if any(w < 0 for w in ws) or sum(ws) <= 0:
            raise ParameterError(f"{where}.weights = {list(ws)}: expected numbers >= 0, not all 0")
        out.update(values=vals, weights=ws)
        checked = vals
    else:
        if "relative" in data:
            r = _number(f"{where}.relative", data["relative"])
            if not 0 < r < 1:
                raise ParameterError(f"{where}.relative = {r!r} is out of range: accepted (0, 1)")
            if "low" in data or "high" in data:
                raise ParameterError(f"{where}: give relative or low/high, not both")
            low, high = nom * (1 - r), nom * (1 + r)
            if nom == 0:
                raise ParameterError(f"{where}.relative: the nominal {key} is 0; give low/high")
            low, high = min(low, high), max(low, high)
        elif "factor" in data:
            if "low" in data or "high" in data:
                raise ParameterError(f"{where}: give factor or low/high, not both")
            f = data["factor"]
            if not isinstance(f, list) or len(f) != 2:
                raise ParameterError(f"{where}.factor = {f!r}: expected [low, high], the "
                                     "range as multiples of the nominal value")
            f_lo, f_hi = (_number(f"{where}.factor", v) for v in f)
            if nom == 0:
                raise ParameterError(f"{where}.factor: the nominal {key} is 0; give low/high")
            low, high = min(nom * f_lo, nom * f_hi), max(nom * f_lo, nom * f_hi)
        elif "low" in data and "high" in data:
            low, high = _number(f"{where}.low", data["low"]), _number(f"{where}.high",
                                                                      data["high"])
        else:
            raise ParameterError(f"{where}: give low and high, relative, or factor")
        if not low < high:
            raise ParameterError(f"{where}: low = {low!r} must be below high = {high!r}")
        if dist == "log-uniform" and low <= 0:
            raise ParameterError(f"{where}: a log-uniform needs low > 0 (got {low!r})")
        out.update(low=low, high=high)
        if dist == "normal":
            mean = _number(f"{where}.mean", data["mean"]) if "mean" in data else nom
            if "std" in data:
                std = _number(f"{where}.std", data["std"])
            elif "relative_std" in data:
                std = abs(nom) * _number(f"{where}.relative_std", data["relative_std"])
            else:
                raise ParameterError(f"{where}: a normal needs std or relative_std")
            if not std > 0:
                raise ParameterError(f"{where}: std = {std!r} is out of range: accepted (0, inf)")
            if not low <= mean <= high:
                raise ParameterError(f"{where}: mean = {mean!r} outside the truncation "
                                     f"[{low!r}, {high!r}]")
            out.update(mean=mean, std=std)
        checked = (low, high)
    for value in checked:
        try:
            check_dotted(key, int(round(value)) if integer else value)
        except ParameterError as exc:
            raise ParameterError(f"{where}: {exc}") from None
    return Distribution(**out)


def _scenario(key: str, data: Any, nominal: RigParams) -> dict[str, Any]:
    where = f"[scenarios.{key}]"
    from ..vehicle.tyre import ROADS

    table = scn.check_table(data, where, roads=ROADS, default_kind=None)
    scn.check_scenario(table, where, nominal)  # the sweep's checks, in the same words
    return scn.resolve(table, nominal)


def parse_set(data: Mapping[str, Any], source: str = "<set>") -> UncertaintySet:
    """Validate an uncertainty-set table (the TOML layout)."""
    from ..control.catalog import entry

    unknown = set(data) - {"set", "rig", "parameters", "scenarios", "specs"}
    if unknown:
        raise ParameterError(f"{source}: unknown sections {sorted(unknown)}; accepted [set], "
                             "[rig], [parameters], [scenarios], [specs]")
    s = dict(data.get("set", {}))
    bad = set(s) - {"name", "samples", "sampling", "seed", "controllers", "scenarios"}
    if bad:
        raise ParameterError(f"[set]: unknown keys {sorted(bad)}; accepted name, samples, "
                             "sampling, seed, controllers, scenarios")
    sampling = s.get("sampling", "lhs")
    if sampling not in SAMPLINGS:
        raise ParameterError(f"[set] sampling = {sampling!r}: accepted " + ", ".join(SAMPLINGS))
    from ..limits import MAX_SCENARIOS, MAX_SEED

    samples = check_int("[set] samples", s.get("samples", 100), 1, MAX_SCENARIOS)
    seed = check_int("[set] seed", s.get("seed", 0), 0, MAX_SEED)
    from ..presets import expand_preset

    rig_table = data.get("rig", {})
    if not isinstance(rig_table, dict):
        raise ParameterError(f"[rig] must be a table of keys, got {rig_table!r}")
    base = expand_preset(rig_table, "[rig]")
    try:
        nominal = RigParams().replace_dotted(base) if base else RigParams()
    except ParameterError as exc:
        raise ParameterError(f"[rig]: {exc}") from None
    params = data.get("parameters", {})
    if not isinstance(params, dict) or not params:
        raise ParameterError(f"{source}: [parameters] is empty: nothing is uncertain")
    dists = tuple(_distribution(k, v, nominal) for k, v in params.items())
    keys = {d.key for d in dists}
    for d in dists:  # a key that acts only with another one varied or set
        why = inert_reason(nominal, d.key)
        if why is not None and not keys.intersection(why[1]):
            raise ParameterError(f"[parameters] {d.key!r}: varying it changes no output: "
                                 f"{why[0]}; set {' or '.join(why[1])} in [rig] or vary it too")
    custom = data.get("scenarios", {})
    if not isinstance(custom, dict):
        raise ParameterError("[scenarios]: expected tables [scenarios.NAME]")
    known = {**builtin_scenarios(nominal),
             **{k: _scenario(k, v, nominal) for k, v in custom.items()}}
    chosen = s.get("scenarios", ["step", "sine1", "sine10", "engage"])
    if not isinstance(chosen, list) or not chosen or len(set(chosen)) != len(chosen):
        raise ParameterError("[set] scenarios: expected a non-empty list of distinct names")
    for key in chosen:
        if key not in known:
            raise ParameterError(f"[set] scenarios: {key!r}: accepted " + ", ".join(known)
                                 + " (or define [scenarios." + str(key) + "])")
    names = s.get("controllers", ["mpc"])
    if not isinstance(names, list) or not names or len(set(names)) != len(names):
        raise ParameterError("[set] controllers: expected a non-empty list of distinct names")
    for name in names:
        entry(name)
    specs = dict(SPEC_DEFAULTS)
    for key, value in data.get("specs", {}).items():
        if key not in SPEC_DEFAULTS:
            raise ParameterError(f"[specs] {key!r}: accepted " + ", ".join(SPEC_DEFAULTS))
        v = _number(f"[specs] {key}", value)
        if v <= 0:
            raise ParameterError(f"[specs] {key} = {v!r} is out of range: accepted (0, inf)")
        specs[key] = v
    return UncertaintySet(name=str(s.get("name", "robustness")), samples=samples,
                          sampling=sampling, seed=seed, controllers=tuple(names),
                          scenarios={k: known[k] for k in chosen}, parameters=dists,
                          base=base, specs=specs, source=source)


def load_set(path: str | Path | None = None) -> UncertaintySet:
    """Read and validate a set file; None: the shipped default set.

    Parameters
    ----------
    path : str or Path, optional
        The TOML file (None: the shipped default set).
    """
    if path is None or (str(path) in SHIPPED_SETS and not Path(path).exists()):
        name = "default" if path is None else str(path)
        return parse_set(parse_toml(default_set_text(name), f"the {name} set",
                                    ParameterError), source=f"the {name} set")
    p = Path(path)
    data = parse_toml(read_text(p, ParameterError), repr(str(p)), ParameterError)
    return parse_set(data, source=str(p))


def default_set_text(name: str = "default") -> str:
    """A shipped set's TOML (commented: where each range comes from); ``name`` one of
    :data:`SHIPPED_SETS`."""
    if name not in SHIPPED_SETS:
        raise ParameterError(f"--set {name!r}: a shipped set is one of "
                             + ", ".join(SHIPPED_SETS) + " (or give a file)")
    return resources.files("twostage.robust").joinpath(SHIPPED_SETS[name]).read_text("utf-8")


def draw(uset: UncertaintySet) -> list[dict[str, float]]:
    """The set's samples: one dict of dotted key -> value per sample (deterministic)."""
    d = len(uset.parameters)
    if uset.sampling == "lhs":
        from scipy.stats import qmc

        unit = qmc.LatinHypercube(d=d, seed=uset.seed).random(uset.samples)
    else:
        unit = np.random.default_rng(uset.seed).random((uset.samples, d))
    cols = [p.from_unit(unit[:, j]) for j, p in enumerate(uset.parameters)]
    return [{p.key: float(cols[j][i]) for j, p in enumerate(uset.parameters)}
            for i in range(uset.samples)]


def sample_seed(uset: UncertaintySet, sample: int) -> int:
    """The noise seed of a sample: shared by its controllers and scenarios (common random
    numbers: controllers meet the same noise on the same rig)."""
    return uset.seed * 1_000_003 + sample


#: True rigs already made in this process, by (set's [rig], values, seed): a sample's rig
#: serves every controller and scenario of it (cleared when it grows past _CACHE_MAX).
_RIGS: dict[tuple[Any, ...], RigParams | ParameterError] = {}
_CACHE_MAX = 4096


def true_rig(uset: UncertaintySet, values: Mapping[str, float], seed: int) -> RigParams:
    """The true rig of a sample: the nominal rig with the sampled values (integers rounded)
    and the sample's seed; ParameterError for a combination that breaks a cross-field rule."""
    key = (tuple(sorted((k, repr(v)) for k, v in uset.base.items())),
           tuple(sorted(values.items())), seed)
    made = _RIGS.get(key)
    if made is None:
        try:
            made = _make_true_rig(uset, values, seed)
        except ParameterError as exc:
            made = exc
        if len(_RIGS) >= _CACHE_MAX:
            _RIGS.clear()
        _RIGS[key] = made
    if isinstance(made, ParameterError):
        raise made
    return made


def _make_true_rig(uset: UncertaintySet, values: Mapping[str, float], seed: int) -> RigParams:
    nominal = uset.nominal()
    typed = {"simulation.seed": seed}
    ints = {p.key for p in uset.parameters if p.integer}
    for key, v in values.items():
        typed[key] = int(round(v)) if key in ints else float(v)  # type: ignore[assignment]
    return nominal.replace_dotted(typed)


def force_phase_keys(uset: UncertaintySet) -> tuple[str, ...]:
    """The uncertain keys a force-phase scenario can see: not :data:`STROKE_ONLY`, not the
    load cell's zero offset (a force-phase run starts from a tared cell), and not the contact
    law's k1, k3 while the nominal force phase uses the linear pad."""
    skip: tuple[str, ...] = STROKE_ONLY + ("sensor.offset",)
    if uset.nominal().load.force_law == "linear":
        skip += ("load.contact_k1", "load.contact_k3")
    return tuple(k for k in uset.keys if not k.startswith(skip))
