"""The training set: what every tuned default was chosen on -- and nothing that is scored.

The scored scenarios are ``compare``'s (:data:`twostage.experiments.compare.SCENARIOS`:
the 1.25 -> 3.5 kN step, 3 +- 1 kN sines at 1, 10, 25, 50 Hz, a 2 <-> 4 kN square at
5 Hz, seed of the rig) and ``robustness``'s (the same step and sines, the engagement,
rigs drawn from the uncertainty set with seeds ``seed * 1000003 + sample``). The
training set shares none of them:

- scenarios (:data:`TRAINING_SCENARIOS`): a step from the preload to 3.0 kN, and
  2.75 +- 0.75 kN sines at 2 Hz and 7 Hz;
- rigs (:func:`training_rigs`): the nominal rig and two variations of it,
  (wn, zeta) x (0.9, 1.1) and x (1.1, 0.9) -- a designer's own spread of the model, not
  a draw of the uncertainty set -- each with its own noise seed (9001-9003).

:func:`run_training` applies the one rule every tuner uses (PID gains, MPSMC, the constrained
MPC's lambda in ``scripts/tune_baselines.py``; ``twostage tune``'s lambda): on every
training rig the training step must overshoot at most 5 % and settle (2 %) within
0.2 s -- the paper's requirement -- and among the settings that do, the smallest mean
RMS error over the training sines and rigs wins. The paper's MPC keeps the paper's
lambda (5e-4): it is not tuned here.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import numpy as np

from ..params import RigParams
from ..sim import scenario as scn
from ..sim import simulate
from ..sim.references import Reference, Step

#: The requirement every tuned setting must meet on every training rig.
OVERSHOOT_MAX_PCT = 5.0
SETTLING_MAX_S = 0.2
#: Noise seeds of the training rigs (the scored runs use the rig's seed and 0..samples-1).
SEEDS = (9001, 9002, 9003)
#: (wn, zeta) factors of the training rigs.
VARIATIONS = ((1.0, 1.0), (0.9, 1.1), (1.1, 0.9))


@dataclass(frozen=True, kw_only=True)
class TrainingScenario:
    """A training scenario: a table of the scenario model (:mod:`twostage.sim.scenario`)
    at the paper's levels, mapped to each rig's class; a step starts at the rig's preload."""

    key: str
    label: str
    table: dict[str, Any]

    @property
    def duration(self) -> float:
        """Its run length [s]."""
        return scn.duration(self.table)

    def make(self, rig: RigParams) -> Reference:
        """Its reference on ``rig`` [N]."""
        return scn.reference(scn.mapped(self.table, rig), rig)


TRAINING_SCENARIOS: tuple[TrainingScenario, ...] = (
    TrainingScenario(key="train_step", label="step preload -> 3.0 kN",
                     table={"kind": "step", "final_kN": 3.0, "duration": 0.5}),
    TrainingScenario(key="train_sine2", label="sine 2 Hz, 2.75 +- 0.75 kN",
                     table={"kind": "sine", "mean_kN": 2.75, "amplitude_kN": 0.75,
                            "freq": 2.0, "duration": 1.5}),
    TrainingScenario(key="train_sine7", label="sine 7 Hz, 2.75 +- 0.75 kN",
                     table={"kind": "sine", "mean_kN": 2.75, "amplitude_kN": 0.75,
                            "freq": 7.0, "duration": 1.0}),
)


def training_rigs(rig: RigParams) -> list[RigParams]:
    """The training rigs made from ``rig``: it and its (wn, zeta) variations, each with
    its own noise seed."""
    return [rig.replace_dotted({"piezo.wn": rig.piezo.wn * a, "piezo.zeta": rig.piezo.zeta * b,
                                "simulation.seed": seed})
            for (a, b), seed in zip(VARIATIONS, SEEDS)]


def training_step(rig: RigParams) -> Step:
    """The training step of ``rig`` (what ``twostage tune`` tunes on)."""
    return TRAINING_SCENARIOS[0].make(rig)  # type: ignore[return-value]


def training_step_worst(rig: RigParams, make: Callable[[RigParams], Any]
                        ) -> tuple[float | None, float]:
    """(worst settling time [s], worst overshoot [%]) of the training step of ``make``'s
    controller over the training rigs of ``rig`` (each designed on and simulated on its
    rig); settling None when some rig never settles."""
    worst_ts: float | None = 0.0
    worst_os = 0.0
    step = TRAINING_SCENARIOS[0]
    for r in training_rigs(rig):
        m = simulate(r, make(r), step.make(r), duration=step.duration).metrics()
        ts, os_ = m["settling_time_s"], m["overshoot_pct"] or 0.0
        worst_os = max(worst_os, os_)
        worst_ts = None if ts is None or worst_ts is None else max(worst_ts, ts)
    return worst_ts, worst_os


def run_training(rig: RigParams, make: Callable[[RigParams], Any]) -> dict[str, Any]:
    """``make``'s controller (designed on each training rig, which is also simulated) on
    every training scenario and rig: the step's worst settling time and overshoot
    (:func:`training_step_worst`), the mean sine RMS error, and whether the requirement
    holds -- the one rule every tuner applies."""
    worst_ts, worst_os = training_step_worst(rig, make)
    rms = []
    for r in training_rigs(rig):
        for sc in TRAINING_SCENARIOS[1:]:
            m = simulate(r, make(r), sc.make(r), duration=sc.duration).metrics()
            rms.append(float("nan") if m["rms_error_pct"] is None else m["rms_error_pct"])
    meets = worst_ts is not None and worst_ts <= SETTLING_MAX_S and \
        worst_os <= OVERSHOOT_MAX_PCT
    return {"settling_time_s": worst_ts, "overshoot_pct": worst_os,
            "rms_error_pct": float(np.mean(rms)), "meets": meets}
