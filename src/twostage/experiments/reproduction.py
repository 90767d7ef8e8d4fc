"""What ``twostage reproduce`` hands the report: every experiment's results, computed."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

from ..params import RigParams
from .application import ApplicationRuns
from .classes import ClassRuns
from .compare import ComparisonRuns
from .engage import EngagementRuns
from .paper import PaperRuns

__all__ = ["Reproduction"]


@dataclass(frozen=True, kw_only=True)
class Reproduction:
    """Everything the report shows.

    Attributes
    ----------
    rig
        the rig of every run (and the nominal model of every controller)
    model
        the nominal discrete model, as plain numbers (:meth:`ForceModel.summary`)
    paper
        the paper's figures (Fig. 8-16)
    engagement
        the two-stage experiments, or None when not run
    comparison
        the controller comparison, or None when not run
    classes
        the shipped presets side by side (:mod:`.classes`), or None when not run
    application
        ABS stops and clutch launches per controller (:mod:`.application`)
    """

    rig: RigParams
    model: dict[str, Any]
    paper: PaperRuns
    engagement: EngagementRuns | None
    comparison: ComparisonRuns | None
    classes: ClassRuns | None = None
    application: ApplicationRuns | None = None
