"""Identification from test-bench logs: import, fits of eq. (8) and hysteresis, a rig config."""

from .data import ResampleWarning, TestLog, prepare_log
from .fit import HysteresisFit, LinearFit, fit_hysteresis, fit_linear
from .identify import Identification, identify

__all__ = ["HysteresisFit", "Identification", "LinearFit", "ResampleWarning", "TestLog",
           "fit_hysteresis", "fit_linear", "identify", "prepare_log"]
