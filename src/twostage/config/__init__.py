"""The rig's parameters, split by role (one TOML file for users, unchanged):

- :mod:`.schema` -- the field machinery (unit, range, doc) every section is built with;
- :mod:`.hardware` -- piezo, load, motor, screw, hysteresis, amplifier, sensor, timing,
  thermal: what the simulated truth is made of;
- :mod:`.design` -- the controller's and the supervisor's settings: what the nominal side
  designs;
- :mod:`.run` -- the simulation's settings (plant kind, substeps, seed);
- :mod:`.application` -- the vehicle, the clutch launch and the experiment plan;
- :mod:`.rig` -- :class:`RigParams`: composition, derived quantities, dotted get/replace,
  TOML.

:mod:`twostage.params` re-exports every name, as it had them.
"""

from .application import (
    ExperimentParams,
    LaunchParams,
    VehicleParams,
)
from .design import (
    ControllerParams,
    SupervisorParams,
)
from .hardware import (
    AmplifierParams,
    BoucWenParams,
    CreepParams,
    HysteresisParams,
    LoadParams,
    MotorParams,
    PiezoParams,
    PrandtlIshlinskiiParams,
    PreisachParams,
    ScrewParams,
    SensorParams,
    ThermalParams,
    TimingParams,
)
from .rig import (
    RigParams,
    check_dotted,
    dumps_toml,
    from_dict,
    inert_notes,
    inert_reason,
    load_toml,
    loads_toml,
    to_dict,
    truth_of,
)
from .run import (
    SimulationParams,
)

__all__ = [
    "AmplifierParams",
    "BoucWenParams",
    "ControllerParams",
    "CreepParams",
    "ExperimentParams",
    "HysteresisParams",
    "LaunchParams",
    "LoadParams",
    "MotorParams",
    "PiezoParams",
    "PrandtlIshlinskiiParams",
    "PreisachParams",
    "RigParams",
    "ScrewParams",
    "SensorParams",
    "SimulationParams",
    "SupervisorParams",
    "ThermalParams",
    "TimingParams",
    "VehicleParams",
    "check_dotted",
    "dumps_toml",
    "from_dict",
    "inert_notes",
    "inert_reason",
    "load_toml",
    "loads_toml",
    "to_dict",
    "truth_of",
]
