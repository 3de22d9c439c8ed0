"""The Panda description shared by the plant (MuJoCo) and the controllers (pinocchio)."""

from pandahrc.model.description import PandaDescription, load_description
from pandahrc.model.dynamics import RobotModel
from pandahrc.model.limits import PANDA_LIMITS, JointLimits

__all__ = ["PANDA_LIMITS", "JointLimits", "PandaDescription", "RobotModel", "load_description"]
