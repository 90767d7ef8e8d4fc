"""Parameter sweeps and Monte Carlo studies: specification, resumable runs, summary."""

from .spec import Axis, Scenario, SweepSpec, load_spec, parse_spec, scenarios

__all__ = ["Axis", "Scenario", "SweepSpec", "load_spec", "parse_spec", "scenarios"]
