"""Rig parameters: typed, immutable, validated, and round-tripped through TOML.

The defaults are the paper's Table 1 and its test rig, completed where the
paper is silent; ``docs/parameters.md`` derives every value that is not in
the paper. All values are SI. Vary a rig with :func:`dataclasses.replace` or
:meth:`RigParams.replace_dotted`; every constructor validates its values and
raises :class:`~twostage.errors.ParameterError` naming the key, the value and
the accepted range.

The code lives in :mod:`twostage.config`, split by role; this module keeps every name
where scripts import it from.
"""

from .config.application import ExperimentParams as ExperimentParams
from .config.application import LaunchParams as LaunchParams
from .config.application import VehicleParams as VehicleParams
from .config.design import ControllerParams as ControllerParams
from .config.design import SupervisorParams as SupervisorParams
from .config.hardware import AmplifierParams as AmplifierParams
from .config.hardware import BoucWenParams as BoucWenParams
from .config.hardware import CreepParams as CreepParams
from .config.hardware import HysteresisParams as HysteresisParams
from .config.hardware import LoadParams as LoadParams
from .config.hardware import MotorParams as MotorParams
from .config.hardware import PiezoParams as PiezoParams
from .config.hardware import PrandtlIshlinskiiParams as PrandtlIshlinskiiParams
from .config.hardware import PreisachParams as PreisachParams
from .config.hardware import ScrewParams as ScrewParams
from .config.hardware import SensorParams as SensorParams
from .config.hardware import ThermalParams as ThermalParams
from .config.hardware import TimingParams as TimingParams
from .config.rig import SECTIONS as SECTIONS
from .config.rig import RigParams as RigParams
from .config.rig import check_dotted as check_dotted
from .config.rig import dumps_toml as dumps_toml
from .config.rig import from_dict as from_dict
from .config.rig import inert_notes as inert_notes
from .config.rig import inert_reason as inert_reason
from .config.rig import load_toml as load_toml
from .config.rig import loads_toml as loads_toml
from .config.rig import to_dict as to_dict
from .config.rig import truth_of as truth_of
from .config.run import (
    SimulationParams as SimulationParams,
)
