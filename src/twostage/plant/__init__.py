"""Plants: the force phase, the stroke phase (motor, screw, contact), the amplifier, sensors."""

from .actuator import TwoStagePlant
from .amplifier import Amplifier
from .piezo import HystereticPlant, LinearPlant, foh_kernel
from .sensor import LoadCell, StateSensor
from .stroke import ContactLoad, MotorModel, ScrewModel

__all__ = ["Amplifier", "ContactLoad", "HystereticPlant", "LinearPlant", "LoadCell", "MotorModel",
           "ScrewModel", "StateSensor", "TwoStagePlant", "foh_kernel"]
