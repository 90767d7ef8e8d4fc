"""Running a sweep: one row per scenario, on the job engine (:mod:`twostage.runner`).

Each scenario is simulated with the ordinary single-run engine (:func:`twostage.simulate`
or :func:`twostage.simulate_engagement`): the controller designed for the nominal rig,
the plant with the scenario's values (:func:`rigs`). Its metrics become one row: ``id``,
``seed``, every swept parameter, the metrics, ``stable``
(every force finite and within 10x the range of the reference) and ``meets_spec`` (the
``[criteria]``).

The job engine runs the scenarios in chunks written as Parquet parts under ``DIR/parts/``,
resumable and locked (:func:`twostage.runner.run_job`), locally or on Dask. Every
scenario is deterministic in its seed, so all backends give identical rows.
"""

from __future__ import annotations

import math
from collections.abc import Iterator, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from .. import rows
from ..errors import ScenarioError, TwostageError
from ..params import RigParams
from ..runner.engine import (  # noqa: F401  (the engine's names, as sweep.run had them)
    SCHEDULER_TIMEOUT,
    Job,
    Progress,
    exit_with_parent,
    finished_ids,
    one_blas_thread,
    run_job,
    worker_pool,
    write_parquet,
)
from ..sim import scenario as scn
from .folder import spec_record
from .spec import Scenario, SweepSpec, iter_scenarios

#: The row metrics and kinds: the scenario model's (:mod:`twostage.sim.scenario`).
keys_of = scn.keys_of
#: The reference of a scenario table: the scenario model's.
scenario_reference = scn.reference


def rigs(spec: SweepSpec, sc: Scenario) -> tuple[RigParams, RigParams]:
    """(nominal, true) rigs of a scenario.

    The swept values change the simulated rig -- the truth the controller meets. The
    controller (and the supervisor) are designed for the nominal rig, the ``[rig]``
    section over the defaults, except for swept ``controller.*`` keys, which configure
    the controller itself. The seed is the scenario's.
    """
    base = RigParams().replace_dotted(spec.base) if spec.base else RigParams()
    values: dict[str, Any] = {"simulation.seed": sc.seed}
    for key, v in sc.values.items():
        node: Any = base
        for part in key.split("."):
            node = getattr(node, part)
        values[key] = int(round(v)) if isinstance(node, int) and not isinstance(node, bool) \
            else float(v)
    true = base.replace_dotted(values)
    nominal = base.replace_dotted({k: v for k, v in values.items()
                                   if k.startswith("controller.") or k == "simulation.seed"})
    return nominal, true


def run_scenario(spec: SweepSpec, sc: Scenario) -> dict[str, Any]:
    """Simulate one scenario; its row (plain Python values): the one row runner's
    (:func:`twostage.rows.row`), the controller from the nominal rig, the plant, sensors
    and bench from the true one (:func:`rigs`)."""
    row: dict[str, Any] = {"id": sc.id, "seed": sc.seed, **sc.values}
    try:  # an invalid combination of swept values is a fault row, never a failed sweep
        nominal, true = rigs(spec, sc)
    except TwostageError as exc:
        return _fault_row(spec, row, exc)
    row.update(rows.row(spec.scenario, spec.controller, nominal, true, sc.seed))
    return _criteria(spec, row)


def _fault_row(spec: SweepSpec, row: dict[str, Any], exc: TwostageError) -> dict[str, Any]:
    """The row of a scenario that could not run: its values, the error, not stable."""
    row["fault"] = f"error: {exc}"
    row["stable"] = False
    return _criteria(spec, row)


def batchable(spec: SweepSpec) -> bool:
    """Whether the sweep's scenarios can run on the batch engine (force phase, hysteretic
    plant, the 'difference' state estimate, one horizon, nothing
    :func:`~twostage.sim.batch.not_vectorised` names)."""
    base = RigParams().replace_dotted(spec.base) if spec.base else RigParams()
    if not rows.batchable(spec.controller, spec.scenario, base):  # controller, kind, plant
        return False
    keys = {a.key for a in spec.axes}
    if keys & {"controller.horizon", "controller.dt", "simulation.substeps"}:
        return False
    from ..sim.batch import NOT_VECTORISED_KEYS, not_vectorised

    return not_vectorised(base) is None \
        and not any(k.startswith(("simulation.plant", "sensor.state_estimate",
                                  *NOT_VECTORISED_KEYS)) for k in keys)


def run_chunk_batch(spec: SweepSpec, chunk: Sequence[Scenario]) -> list[dict[str, Any]]:
    """Rows of a chunk, all simulated together on the batch engine
    (:func:`twostage.rows.batch_rows`); the same rows as :func:`run_scenario` gives."""
    out = []
    valid, pairs = [], []
    for sc in chunk:
        try:
            pairs.append(rigs(spec, sc))
            valid.append(sc)
        except TwostageError as exc:  # an invalid combination: a fault row
            out.append(_fault_row(spec, {"id": sc.id, "seed": sc.seed, **sc.values}, exc))
    if not valid:
        return out
    batch = rows.batch_rows(spec.scenario, spec.controller, [n for n, _ in pairs],
                            [t for _, t in pairs], [sc.seed for sc in valid])
    if batch is None:  # a rig the batch engine does not vectorise: one by one
        return out + [run_scenario(spec, sc) for sc in valid]
    for sc, r in zip(valid, batch):
        out.append(_criteria(spec, {"id": sc.id, "seed": sc.seed, **sc.values, **r}))
    return out


def _criteria(spec: SweepSpec, row: dict[str, Any]) -> dict[str, Any]:
    meets = row["stable"] and not row.get("fault")
    for key, limit in spec.criteria.items():
        value = row.get(key)
        meets = meets and value is not None and not (isinstance(value, float)
                                                     and math.isnan(value)) \
            and abs(value) <= limit
    row["meets_spec"] = bool(meets)
    return row


def run_chunk(spec: SweepSpec, chunk: Sequence[Scenario],
              engine: str = "single") -> list[dict[str, Any]]:
    """Rows of a chunk of scenarios (what a worker runs), one by one or batched."""
    if engine == "batch":
        return run_chunk_batch(spec, chunk)
    return [run_scenario(spec, sc) for sc in chunk]


def _columns(spec: SweepSpec) -> list[str]:
    keys = keys_of(scn.kind_of(spec.scenario))
    return ["id", "seed", *[a.key for a in spec.axes], *keys, "fault", "stable", "meets_spec"]


def _table(spec: SweepSpec, rows: list[dict[str, Any]]) -> Any:
    import pyarrow as pa

    cols = _columns(spec)
    data: dict[str, list[Any]] = {c: [] for c in cols}
    for row in sorted(rows, key=lambda r: r["id"]):
        for c in cols:
            v = row.get(c)
            if c not in ("id", "seed", "fault", "stable", "meets_spec") and v is None:
                v = float("nan")
            data[c].append(v)
    types = {c: (pa.int64() if c in ("id", "seed") else pa.string() if c == "fault"
                 else pa.bool_() if c in ("stable", "meets_spec") else pa.float64())
             for c in cols}
    return pa.table({c: pa.array(data[c], type=types[c]) for c in cols})


@dataclass(frozen=True)
class SweepJob:
    """A sweep as a :class:`Job`."""

    spec: SweepSpec
    engine: str

    @property
    def size(self) -> int:
        """The sweep's scenarios."""
        return self.spec.size

    @property
    def chunk_limit(self) -> int:
        """Batches want many scenarios per chunk."""
        return 1000 if self.engine == "batch" else 50

    def record(self) -> dict[str, Any]:
        """The specification, the engine and the version."""
        return spec_record(self.spec, self.engine)

    def items(self, ids: Iterator[int]) -> Iterator[Scenario]:
        """The scenarios of ``ids``."""
        return iter_scenarios(self.spec, ids)

    def run(self, chunk: Sequence[Any]) -> list[dict[str, Any]]:
        """The chunk's rows."""
        return run_chunk(self.spec, chunk, self.engine)

    def table(self, rows: list[dict[str, Any]]) -> Any:
        """The rows as a Table."""
        return _table(self.spec, rows)


def run_sweep(spec: SweepSpec, out: str | Path, *, backend: str = "local", workers: int = 1,
              scheduler: str | None = None, chunk: int | None = None,
              progress: bool = True, stop_after: int | None = None,
              engine: str | None = None) -> Path:
    """Run (or resume) the sweep into ``out``; returns ``out/results.parquet``.

    ``engine``: ``"batch"`` (scenarios of a chunk advanced together), ``"single"`` (one
    :func:`twostage.simulate` each) or ``"auto"`` (batch when :func:`batchable`); default
    the specification's.
    ``stop_after`` (for tests) stops after that many chunks, like an interruption.

    Parameters
    ----------
    spec : SweepSpec
        The specification (:func:`twostage.sweep.load_spec`).
    out : str or Path
        The folder of the results (resumed if it holds finished parts).
    backend : str
        ``"local"`` or ``"dask"``.
    workers : int
        Processes (local) or Dask workers.
    scheduler : str, optional
        A Dask scheduler's address.
    chunk : int, optional
        Scenarios per part (default: 1000 batched, 50 single).
    progress : bool
        A progress line on stderr.
    stop_after : int, optional
        Stop after that many chunks.
    engine : str, optional
        ``"batch"``, ``"single"`` or ``"auto"``.
    """
    engine = engine or spec.engine
    if engine not in ("auto", "batch", "single"):
        raise ScenarioError(f"engine = {engine!r}: accepted 'auto', 'batch', 'single'")
    if engine == "auto":
        engine = "batch" if batchable(spec) else "single"
    if engine == "batch" and not batchable(spec):
        raise ScenarioError("engine = 'batch': this sweep (engagement, a swept horizon, plant "
                            "or estimator, Preisach, rate-dependent hysteresis or the "
                            "contact force law) needs engine = 'single'")
    return run_job(SweepJob(spec, engine), out, backend=backend, workers=workers,
                   scheduler=scheduler, chunk=chunk, progress=progress, stop_after=stop_after)

