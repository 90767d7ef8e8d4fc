"""A sweep's fingerprint record; the folder itself is the job engine's
(:class:`twostage.runner.JobFolder`: fingerprint, lock, resume)."""

from __future__ import annotations

import dataclasses
import json
from typing import Any

from .._version import __version__
from ..runner.folder import JobFolder
from .spec import SweepSpec

#: The folder of a sweep: the job engine's.
SweepFolder = JobFolder

__all__ = ["SweepFolder", "spec_record"]


def spec_record(spec: SweepSpec, engine: str) -> dict[str, Any]:
    """The specification, the engine and the version as plain, JSON-able data."""
    return {"spec": json.loads(json.dumps(dataclasses.asdict(spec))), "engine": engine,
            "twostage_version": __version__}
