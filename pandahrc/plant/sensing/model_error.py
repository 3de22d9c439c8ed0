"""The robot's internal dynamic model, with the errors a real Panda's model has.

The Panda computes gravity compensation (libfranka ``tau_c = tau_d + tau_f + tau_g``) and the
momentum observer's ``M, C, g`` (Paper II Sec. 3.1) from its own model. The plant's truth is the
description (:mod:`pandahrc.model.description`, Gaz et al. 2019's identified parameters); this
module draws the internal model from it with, per link i = 1..6,

    m_i' = m_i (1 + s eps_m,i),   c_i' = c_i + s eps_c,i,   I_i' = I_i (1 + s eps_I,i)

(``eps_m ~ N(0, mass_rel_std^2)``, ``eps_c ~ N(0, com_std^2 I_3)`` [m], ``eps_I ~ N(0,
inertia_rel_std^2)``), and for the last body (link 7 with the hand, whose load the user enters
by hand in Desk) an absolute mass error ``N(0, hand_mass_std^2)`` [kg] and COM error
``N(0, hand_com_std^2 I_3)``. ``s`` is one scale for every error (0: the exact model). The
draws come from the profile's own seed, not the run's: the model error belongs to the robot
and is the same in every run, as a real robot's is.

The observer's residual then contains ``(M - M') ddq + (C - C') dq + (g - g')``: a
configuration-dependent static offset (the free-space ``O_F_ext_hat_K`` of several N that users
of the real robot report on franka_ros's issue tracker) and acceleration-dependent errors.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import pinocchio as pin

from pandahrc.model.dynamics import RobotModel


@dataclass(frozen=True)
class ModelErrorSpec:
    mass_rel_std: float = 0.0
    com_std: float = 0.0  # m
    inertia_rel_std: float = 0.0
    hand_mass_std: float = 0.0  # kg
    hand_com_std: float = 0.0  # m
    scale: float = 1.0
    seed: int = 0

    def __post_init__(self) -> None:
        for name in ("mass_rel_std", "com_std", "inertia_rel_std", "hand_mass_std", "hand_com_std", "scale"):
            value = float(getattr(self, name))
            if value < 0 or not np.isfinite(value):
                raise ValueError(f"model error {name} must be finite and >= 0")

    @property
    def exact(self) -> bool:
        return self.scale == 0.0 or not any(
            (self.mass_rel_std, self.com_std, self.inertia_rel_std, self.hand_mass_std, self.hand_com_std)
        )


def internal_model(spec: ModelErrorSpec) -> RobotModel:
    """A :class:`RobotModel` whose link inertias carry the drawn errors (module doc)."""
    model = RobotModel()
    if spec.exact:
        return model
    rng = np.random.default_rng(spec.seed)
    s = spec.scale
    inertias = model.model.inertias
    last = model.model.njoints - 1
    for j in range(1, last + 1):
        inertia = inertias[j]
        if j < last:
            mass = inertia.mass * (1.0 + s * spec.mass_rel_std * rng.normal())
            com = inertia.lever + s * spec.com_std * rng.normal(size=3)
        else:
            mass = inertia.mass + s * spec.hand_mass_std * rng.normal()
            com = inertia.lever + s * spec.hand_com_std * rng.normal(size=3)
        rotational = inertia.inertia * (1.0 + s * spec.inertia_rel_std * rng.normal())
        if mass <= 0.0:
            raise ValueError(f"model error leaves body {j} with mass {mass:.3f} kg <= 0; lower the errors")
        inertias[j] = pin.Inertia(float(mass), np.asarray(com, dtype=float), np.asarray(rotational))
    return model
