"""The actuator in its application, controller by controller: ABS stops and a clutch launch.

:func:`run_applications` runs every force-phase controller of the comparison that can take
over from the stroke phase (:data:`APPLIED`) in

- an ABS stop from 100 km/h (:func:`twostage.vehicle.abs.simulate_abs`) on the brake
  preset, on the roads of :data:`ROADS` -- and, for the paper's MPC alone, the long stops
  of :data:`LONG_ROADS` (snow and mu-jump take 20-30 s of simulated braking each);
- a clutch launch (:func:`twostage.vehicle.launch.simulate_launch`) on the clutch preset.

The presets are the shipped ones whatever rig the report was run with: the ABS needs a
brake (the clutch cannot clamp what dry asphalt needs: its check says so) and the launch a
clutch. Nothing here writes files; :mod:`twostage.report.application` renders it.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import Any

from ..control.catalog import entry, hands_over
from ..rows import run
from .compare import COMPARED, paper_lam

#: The roads every controller stops on, and those only the reference row (the paper's MPC,
#: :data:`LONG_ROAD_CONTROLLERS`) does: snow and mu-jump take 20-30 s of braking each.
ROADS = ("dry", "wet", "mu-split-free")
LONG_ROADS = ("snow", "mu-jump")
LONG_ROAD_CONTROLLERS = ("mpc",)
#: The compared controllers that can take over from the stroke phase.
APPLIED = tuple(n for n in COMPARED if hands_over(n))
#: The report tables' columns: the scenario model's row metrics
#: (:data:`twostage.sim.scenario.ABS_KEYS`, ``LAUNCH_KEYS``) and what the tables add.
ABS_COLUMNS = ("stopping_distance_m", "ideal_stopping_distance_m", "locked_wheel_distance_m",
               "stop_ratio_to_ideal", "braking_distance_m", "mean_deceleration_mps2",
               "slip_rms", "wheel_locked_s", "actuator_cycles", "actuator_limited", "fault")
LAUNCH_COLUMNS = ("engagement_time_s", "peak_jerk_mps3", "friction_energy_J",
                  "engine_stalled", "min_engine_speed_rad_s", "energy_balance_J", "fault")


@dataclass(frozen=True, kw_only=True)
class ApplicationRuns:
    """The rows of both tables and the runs the figures draw.

    Attributes
    ----------
    abs_rows, launch_rows
        one row per controller (and road)
    abs_kept
        controller label -> its dry-road stop
    launch_kept
        controller label -> its launch
    notes
        the actuator checks' notes, by road
    """

    abs_rows: list[dict[str, Any]]
    launch_rows: list[dict[str, Any]]
    abs_kept: dict[str, Any]
    launch_kept: dict[str, Any]
    notes: dict[str, list[str]]

    def summary(self) -> dict[str, Any]:
        """The ``application`` block of the JSON."""
        return {"abs": self.abs_rows, "launch": self.launch_rows, "notes": self.notes}

    @classmethod
    def merge(cls, parts: Sequence[ApplicationRuns]) -> ApplicationRuns:
        """The runs of several :func:`run_applications` calls (each on some controllers), in
        the order given: the same as one call on all their controllers in that order."""
        abs_rows: list[dict[str, Any]] = []
        launch_rows: list[dict[str, Any]] = []
        abs_kept: dict[str, Any] = {}
        launch_kept: dict[str, Any] = {}
        notes: dict[str, list[str]] = {}
        for p in parts:
            abs_rows += p.abs_rows
            launch_rows += p.launch_rows
            abs_kept.update(p.abs_kept)
            launch_kept.update(p.launch_kept)
            notes.update(p.notes)
        return cls(abs_rows=abs_rows, launch_rows=launch_rows, abs_kept=abs_kept,
                   launch_kept=launch_kept, notes=notes)


def run_applications(progress: Callable[[str], None] | None = None, *,
                     names: Sequence[str] = APPLIED,
                     roads: Sequence[str] | None = None,
                     speed_kmh: float | None = None) -> ApplicationRuns:
    """Every controller of ``names`` in the ABS stops and the launch (module docstring),
    each run the one row runner's (:func:`twostage.rows.run`) at compare's lambda, the
    shipped preset both the nominal rig and the truth, its own seed; ``roads``: only
    these (default :data:`ROADS`, and :data:`LONG_ROADS` for
    :data:`LONG_ROAD_CONTROLLERS`); ``speed_kmh``: the stops' initial speed (default the
    scenario model's, 100 km/h)."""
    from ..presets import rig_from_preset

    say = progress or (lambda text: None)
    brake, clutch = rig_from_preset("brake"), rig_from_preset("clutch")
    abs_rows, launch_rows, abs_kept, launch_kept = [], [], {}, {}
    notes: dict[str, list[str]] = {}
    for name in names:
        label = entry(name).label
        say(label)
        chosen = roads if roads is not None else \
            ROADS + (LONG_ROADS if name in LONG_ROAD_CONTROLLERS else ())
        for road in chosen:
            table = {"kind": "abs", "road": road,
                     **({} if speed_kmh is None else {"speed_kmh": speed_kmh})}
            res = run(table, name, brake, brake,
                      brake.simulation.seed, lam=paper_lam(name, brake)).result
            m = res.metrics()
            abs_rows.append({"controller": label, "road": road,
                             **{k: m[k] for k in ABS_COLUMNS}})
            notes[road] = m["actuator_notes"]
            if road == "dry":
                abs_kept[label] = res
        res_l = run({"kind": "clutch-launch"}, name, clutch, clutch, clutch.simulation.seed,
                    lam=paper_lam(name, clutch)).result
        ml = res_l.metrics()
        launch_rows.append({"controller": label, **{k: ml[k] for k in LAUNCH_COLUMNS}})
        launch_kept[label] = res_l
    return ApplicationRuns(abs_rows=abs_rows, launch_rows=launch_rows, abs_kept=abs_kept,
                           launch_kept=launch_kept, notes=notes)
