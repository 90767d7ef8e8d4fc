"""Pipelines above the experiments and the report: ``twostage reproduce`` (its parts, the
pool and the drawing) imports both; neither imports it."""
