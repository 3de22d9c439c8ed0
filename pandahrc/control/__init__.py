"""Control laws as pure classes: typed inputs, typed outputs, one ``compute`` (no rclpy)."""

from pandahrc.control.base import ControlLaw
from pandahrc.control.cartesian_impedance import (
    CartesianImpedance,
    ImpedanceGains,
    ImpedanceInputs,
    ImpedanceOutputs,
)

__all__ = ["CartesianImpedance", "ControlLaw", "ImpedanceGains", "ImpedanceInputs", "ImpedanceOutputs"]
