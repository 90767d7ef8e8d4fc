"""A catalog entry: how to build a controller, and what it can do (its capabilities).

Every decision a command takes about a controller -- may it take over from the stroke
phase, does the batch engine run it, must a model be identified on the bench first, does
it honour the voltage and slew bounds -- reads these fields, never the controller's name
or label.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

from ..params import RigParams
from .protocols import AnyController

#: build(nominal rig, lam, horizon, bench model) -> a controller.
Builder = Callable[[RigParams, "float | None", "int | None", Any], AnyController]


@dataclass(frozen=True, kw_only=True)
class Entry:
    """One controller of the catalog.

    Parameters
    ----------
    name
        the command-line name
    label
        the name in tables and figures
    summary
        one line for ``--help``
    lam
        its default lambda; None: the configuration's ``controller.lam``
    uses_lam, uses_horizon
        whether ``--lam`` and ``--horizon`` act on it
    build
        ``build(rig, lam, horizon, bench_model)``: a fresh controller for the nominal rig
    hands_over
        it can take over the force phase from the stroke phase at the latched voltage
        (``reset(u_prev=...)``): engagement, ABS and clutch-launch scenarios accept it
    batchable
        the batch engine (:mod:`twostage.sim.batch`) runs it: the paper's MPC only
    bench_model
        it needs a model identified on the bench (the simulated true rig) before it is
        built: :func:`twostage.experiments.compare.pi_model_from_bench`, passed as
        ``build``'s fourth argument
    constrained
        it enforces the voltage and slew bounds itself (a QP): ``compare`` counts its
        constraint violations
    """

    name: str
    label: str
    summary: str
    lam: float | None
    uses_lam: bool
    uses_horizon: bool
    build: Builder
    hands_over: bool = True
    batchable: bool = False
    bench_model: bool = False
    constrained: bool = False
