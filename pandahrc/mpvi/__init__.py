"""Model predictive variable impedance (Paper VI): LPV impedance model, condensed prediction,
linearized barrier, human-force prediction, the QP on proxsuite, and the 1-step baseline (Paper IV)."""

from pandahrc.mpvi.controller import MpviController, MpviInputs, MpviOutputs, OneStepController
from pandahrc.mpvi.force_prediction import ForcePredictor
from pandahrc.mpvi.parameters import MpviParameters
from pandahrc.mpvi.problem import MpviProblem, MpviSolution, QpStatus
from pandahrc.mpvi.reference import PathReference

__all__ = [
    "ForcePredictor",
    "MpviController",
    "MpviInputs",
    "MpviOutputs",
    "MpviParameters",
    "MpviProblem",
    "MpviSolution",
    "OneStepController",
    "PathReference",
    "QpStatus",
]
