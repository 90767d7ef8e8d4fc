"""A robustness study: every controller on every sample of an uncertainty set, per scenario.

Rows (:class:`Item`) are numbered controller-major, then scenario, then sample::

    id = (controller_index * n_scenarios + scenario_index) * n_samples + sample

so that a chunk of consecutive ids is one controller on one scenario over many rigs: the
paper's MPC on a force-phase scenario runs them together on the batch engine
(:func:`twostage.sim.batch.simulate_batch`, the same numbers as the single runs to
rounding); every other row runs :func:`run_row` -- :func:`twostage.simulate`, or
:func:`twostage.simulate_engagement` with the controller as the force-phase controller.
After the grid come ``n_samples`` reference rows (``role = "reference"``): the open loop
(the static inverse of the nominal gain) on the 1 Hz sine of each sample, for the paper's
Fig. 16 claim, which compares the closed loop with the open loop on the same rig.

Every controller is built from the nominal rig (the set's ``[rig]``); the plant, the load
cell, the noise and the delay are the sample's true rig. A sample's noise seed is shared
by its controllers and scenarios (common random numbers). The study runs on the sweep
engine (:func:`twostage.sweep.run.run_job`): the same Parquet parts, locking,
fingerprint, resume and SIGKILL guarantees as ``twostage sweep``.
"""

from __future__ import annotations

import dataclasses
import json
import time
from collections.abc import Iterator, Mapping, Sequence
from dataclasses import dataclass
from typing import Any

from .._version import __version__
from ..errors import TwostageError
from ..rows import batch_rows, batchable
from ..rows import row as score_row
from ..sim import scenario as scn
from .uncertainty import UncertaintySet, draw, sample_seed, true_rig

#: The reference rows' controller and scenario (Fig. 16's open loop).
REFERENCE_CONTROLLER, REFERENCE_SCENARIO = "open-loop", "sine1"


@dataclass(frozen=True, kw_only=True)
class Item:
    """One row to run: a controller on a scenario of one sample."""

    id: int
    controller: str
    scenario: str
    sample: int
    seed: int
    values: dict[str, float]
    role: str = "scored"


def scenario_table(uset: UncertaintySet, key: str) -> dict[str, Any]:
    """The set's scenario ``key``, or the built-in one (the worst-case search's)."""
    return uset.scenarios.get(key) or scn.BUILTIN[key]


def run_row(uset: UncertaintySet, controller: str, scenario: str, values: Mapping[str, float],
            seed: int) -> dict[str, Any]:
    """The row of ``controller`` on ``scenario`` for the true rig of ``values``: the one row
    runner's (:func:`twostage.rows.row`) -- the kind's metrics, ``fault`` ("" when none,
    "error: ..." for a combination of values that is not a valid rig) and ``stable``."""
    return score_row(scenario_table(uset, scenario), controller, uset.nominal(),
                     lambda: true_rig(uset, values, seed), seed)


def _batch_rows(uset: UncertaintySet, items: Sequence[Item]) -> list[dict[str, Any]] | None:
    """The rows of ``items`` (one batchable controller on one force-phase scenario) on the
    batch engine (:func:`twostage.rows.batch_rows`); None when some rig is not vectorised
    or not valid (they then run one by one, and the single path records the fault)."""
    nominal = uset.nominal()
    trues = []
    for it in items:
        try:
            trues.append(true_rig(uset, it.values, it.seed))
        except TwostageError:
            return None
    return batch_rows(scenario_table(uset, items[0].scenario), items[0].controller,
                      [nominal] * len(items), trues, [it.seed for it in items])


def run_items(uset: UncertaintySet, items: Sequence[Item]) -> list[dict[str, Any]]:
    """The rows of ``items``: the paper MPC's force-phase runs of one scenario batched,
    the rest one by one; each row with the time it took (``wall_time_s``, its share of
    the batch)."""
    out: list[dict[str, Any]] = []
    groups: dict[tuple[str, str], list[Item]] = {}
    for it in items:
        groups.setdefault((it.controller, it.scenario), []).append(it)
    for (controller, scenario), group in groups.items():
        t0 = time.perf_counter()
        metrics = None
        if batchable(controller, scenario_table(uset, scenario), uset.nominal()):
            # batched even alone: a row's numbers never depend on how the ids were chunked
            # (the compiled loop is per scenario; the numpy loop agrees to rounding)
            metrics = _batch_rows(uset, group)
        if metrics is not None:
            share = (time.perf_counter() - t0) / len(group)
            for it, m in zip(group, metrics):
                out.append(_row(uset, it, m, share))
            continue
        for it in group:
            t1 = time.perf_counter()
            m = run_row(uset, it.controller, it.scenario, it.values, it.seed)
            out.append(_row(uset, it, m, time.perf_counter() - t1))
    return out


def _row(uset: UncertaintySet, it: Item, m: Mapping[str, Any], wall: float) -> dict[str, Any]:
    row: dict[str, Any] = {"id": it.id, "controller": it.controller, "scenario": it.scenario,
                           "role": it.role, "sample": it.sample, "seed": it.seed, **it.values}
    row.update(m)
    row["wall_time_s"] = wall
    return row


@dataclass(frozen=True)
class StudyJob:
    """A robustness study as a :class:`twostage.sweep.run.Job`."""

    uset: UncertaintySet
    samples: tuple[dict[str, float], ...]

    @classmethod
    def from_set(cls, uset: UncertaintySet) -> StudyJob:
        """The study of ``uset``, its samples drawn."""
        return cls(uset, tuple(draw(uset)))

    @property
    def grid(self) -> int:
        """Rows of the controller x scenario x sample grid."""
        return len(self.uset.controllers) * len(self.uset.scenarios) * len(self.samples)

    @property
    def references(self) -> int:
        """Reference rows: one open-loop 1 Hz run per sample when Fig. 16 is judged."""
        return len(self.samples) if "sine10" in self.uset.scenarios else 0

    @property
    def size(self) -> int:
        """Every row."""
        return self.grid + self.references

    @property
    def chunk_limit(self) -> int:
        """Enough rows per chunk for the batch engine, few enough to resume often."""
        return 200

    def record(self) -> dict[str, Any]:
        """The set (as plain data), the drawn samples and the version."""
        data = json.loads(json.dumps(dataclasses.asdict(self.uset)))
        data.pop("source", None)
        return {"set": data, "samples": [list(s.values()) for s in self.samples],
                "twostage_version": __version__}

    def item(self, i: int) -> Item:
        """Row ``i``."""
        n = len(self.samples)
        keys = self.uset.scenario_keys()
        if i >= self.grid:
            k = i - self.grid
            return Item(id=i, controller=REFERENCE_CONTROLLER, scenario=REFERENCE_SCENARIO,
                        sample=k, seed=sample_seed(self.uset, k), values=self.samples[k],
                        role="reference")
        c, rest = divmod(i, len(keys) * n)
        s, k = divmod(rest, n)
        return Item(id=i, controller=self.uset.controllers[c], scenario=keys[s], sample=k,
                    seed=sample_seed(self.uset, k), values=self.samples[k])

    def items(self, ids: Iterator[int]) -> Iterator[Item]:
        """The items of ``ids``."""
        return (self.item(i) for i in ids)

    def run(self, chunk: Sequence[Any]) -> list[dict[str, Any]]:
        """The chunk's rows."""
        return run_items(self.uset, chunk)

    def columns(self) -> list[str]:
        """The table's columns, in order."""
        return ["id", "controller", "scenario", "role", "sample", "seed", *self.uset.keys,
                *scn.ALL_KEYS,
                "fault", "stable", "wall_time_s"]

    def table(self, rows: list[dict[str, Any]]) -> Any:
        """The rows as a pyarrow Table (missing metrics NaN), sorted by id."""
        import pyarrow as pa

        ints = ("id", "sample", "seed")
        strings = ("controller", "scenario", "role", "fault")
        cols = self.columns()
        data: dict[str, list[Any]] = {c: [] for c in cols}
        for row in sorted(rows, key=lambda r: r["id"]):
            for c in cols:
                v = row.get(c)
                if c not in ints + strings + ("stable",) and v is None:
                    v = float("nan")
                data[c].append(v)
        types = {c: pa.int64() if c in ints else pa.string() if c in strings
                 else pa.bool_() if c == "stable" else pa.float64() for c in cols}
        return pa.table({c: pa.array(data[c], type=types[c]) for c in cols})


def slew_rates(uset: UncertaintySet, samples: Sequence[Mapping[str, float]]) -> list[float]:
    """Each sample's amplifier slew rate [V/s] (NaN for an invalid rig), for the report."""
    out = []
    for k, s in enumerate(samples):
        try:
            out.append(true_rig(uset, s, sample_seed(uset, k)).slew_rate)
        except TwostageError:
            out.append(float("nan"))
    return out
