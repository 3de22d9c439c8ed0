"""Parameters of the safety filters, each with ``validate()`` returning the reasons it is invalid.

Every dataclass has ``validate() -> list[str]`` (empty when valid) and ``check()``, which raises
:class:`ValueError` listing all reasons. Defaults are the values of Paper IV Sec. 4.2
(gamma = 1, Z = 3, D_s = 0.05 m, a_br = 10 m/s^2, K = 250 N/m / 10 N/rad, D = 2 sqrt(K)).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field, fields
from typing import TYPE_CHECKING

import numpy as np

from pandahrc.safety.qp_solver import QP_SOLVERS, TWO_VARIABLE_QP_SOLVERS

if TYPE_CHECKING:
    from pandahrc.safety.protected import ProtectedGeometry


def _finite(x: float) -> bool:
    return isinstance(x, (int, float, np.floating, np.integer)) and math.isfinite(float(x))


class _Checked:
    def validate(self) -> list[str]:  # pragma: no cover - overridden
        return []

    def check(self) -> None:
        """Raise ``ValueError`` with every reason when invalid."""
        reasons = self.validate()
        if reasons:
            raise ValueError(f"invalid {type(self).__name__}: " + "; ".join(reasons))


def solver_reasons(solver: object, solvers: tuple[str, ...] = QP_SOLVERS) -> list[str]:
    """Why ``solver`` is refused as a QP solver name (empty: one of ``solvers``)."""
    if solver in solvers:
        return []
    if solver in TWO_VARIABLE_QP_SOLVERS:
        return [
            f"solver {solver} solves QPs in two variables only (the null-space filter's); "
            f"use one of {list(solvers)}"
        ]
    return [f"solver must be one of {list(solvers)}, got {solver!r}"]


@dataclass(frozen=True)
class BarrierParameters(_Checked):
    """SCBF with braking distance (Paper IV Eqs. 25-31, 41; Paper V Eqs. 31-33).

    ``safety_distance`` is ``D_s = r_rb + r_o`` for a point obstacle; an obstacle with a
    radius ``r`` (sphere, capsule) adds it: ``D_s,eff = D_s + r`` (the clearance to its surface).
    """

    gamma: float = 1.0  # gain of kappa(h) = gamma h^Z, > 0 [1/s (m/s)^(1-Z)]
    exponent: int = 3  # Z, positive odd integer (Wang et al. 2017)
    safety_distance: float = 0.05  # D_s [m], > 0
    braking_acceleration: float = 10.0  # a_br [m/s^2], > 0

    def validate(self) -> list[str]:
        reasons = []
        if not _finite(self.gamma) or self.gamma <= 0:
            reasons.append(f"gamma must be a finite number > 0, got {self.gamma}")
        if isinstance(self.exponent, bool) or not float(self.exponent).is_integer():
            reasons.append(f"exponent Z must be an integer, got {self.exponent}")
        elif int(self.exponent) < 1 or int(self.exponent) % 2 == 0:
            reasons.append(f"exponent Z must be a positive odd integer, got {self.exponent}")
        if not _finite(self.safety_distance) or self.safety_distance <= 0:
            reasons.append(f"safety distance D_s must be > 0 m, got {self.safety_distance}")
        if not _finite(self.braking_acceleration) or self.braking_acceleration <= 0:
            reasons.append(f"braking acceleration a_br must be > 0 m/s^2, got {self.braking_acceleration}")
        return reasons


@dataclass(frozen=True)
class TankParameters(_Checked):
    """Energy tank (Paper IV Sec. 2.2, Eqs. 8-10, 64-67; Paper V Eqs. 38-43)."""

    initial_energy: float = 2.0  # T(0) [J], >= floor
    floor: float = 0.1  # delta [J], minimum stored energy, > 0
    ceiling: float = 4.0  # T_bar [J]: storage disabled (phi = 0) at or above it
    alpha_fraction: float = 0.5  # alpha = fraction x the bound of Eq. 53 (Eq. 19), in (0, 1)
    coriolis_bound: float = 1.0  # k_C of Eq. 54 (Eq. 20) [kg m / rad], >= 0

    def validate(self) -> list[str]:
        reasons = []
        if not _finite(self.floor) or self.floor <= 0:
            reasons.append(f"tank floor delta must be > 0 J, got {self.floor}")
        if not _finite(self.initial_energy) or (_finite(self.floor) and self.initial_energy < self.floor):
            reasons.append(
                f"initial tank energy must be >= floor ({self.floor} J), got {self.initial_energy}"
            )
        if not _finite(self.ceiling) or (_finite(self.initial_energy) and self.ceiling < self.initial_energy):
            reasons.append(f"tank ceiling must be >= initial energy, got {self.ceiling}")
        if not _finite(self.alpha_fraction) or not 0.0 < self.alpha_fraction < 1.0:
            reasons.append(
                f"alpha_fraction must be in (0, 1) (strict bound of Eq. 53), got {self.alpha_fraction}"
            )
        if not _finite(self.coriolis_bound) or self.coriolis_bound < 0:
            reasons.append(f"coriolis bound k_C must be >= 0, got {self.coriolis_bound}")
        return reasons


def _paper4_stiffness() -> np.ndarray:
    return np.array([250.0, 250.0, 250.0, 10.0, 10.0, 10.0])


@dataclass(frozen=True)
class CartesianFilterParameters(_Checked):
    """Paper IV filter: QP of Eq. 47 and the compliance variation of Eqs. 48-51.

    ``dof = 6``: joint 7 locked as in the paper (6-column Jacobian, square ``J``);
    ``dof = 7``: the full robot, the nominal's null-space torque is left as it is.
    ``stiffness``/``damping`` are the nominal impedance (must equal the nominal controller's):
    they only enter the interpretation of the correction (Eqs. 49-51) and the tank.
    """

    barrier: BarrierParameters = field(default_factory=BarrierParameters)
    tank: TankParameters = field(default_factory=TankParameters)
    dof: int = 6
    stiffness: np.ndarray = field(default_factory=_paper4_stiffness)  # K diag [N/m x3, Nm/rad x3]
    damping: np.ndarray | None = None  # D diag; None -> 2 sqrt(K)
    min_stiffness_fraction: float = 0.05  # K' >= fraction K (K' in S++, Eq. 49)
    min_damping_fraction: float = 0.05  # D' >= fraction D (D' in S++, Eq. 50)
    representable_threshold: float = 1e-4  # |dxi_j| or |dxi_dot_j| below this cannot carry force
    constraint_tolerance: float = 1e-6  # accepted violation of A du <= b by a QP solution
    max_obstacles: int = 8  # QP rows allocated once (times the protected primitives)
    # robot geometry kept away from the obstacles (pandahrc.safety.protected); None: the papers'
    # TCP point with D_s,eff = barrier.safety_distance + r_o. Given: one row per primitive i and
    # obstacle, D_s,i = r_i + r_o + clearance (barrier.safety_distance is then not used)
    protected: ProtectedGeometry | None = None
    solver: str = "proxsuite"  # QP solver of Eq. 47 (pandahrc.safety.qp_solver.QP_SOLVERS)

    @property
    def rows_per_obstacle(self) -> int:
        """Barrier rows per obstacle: one per protected primitive (1 for the TCP point)."""
        return 1 if self.protected is None else len(self.protected.primitives)

    def damping_vector(self) -> np.ndarray:
        K = np.asarray(self.stiffness, dtype=float)
        return 2.0 * np.sqrt(K) if self.damping is None else np.asarray(self.damping, dtype=float)

    def validate(self) -> list[str]:
        reasons = self.barrier.validate() + self.tank.validate()
        if self.dof not in (6, 7):
            reasons.append(f"dof must be 6 (joint 7 locked) or 7, got {self.dof}")
        K = np.asarray(self.stiffness, dtype=float)
        if K.shape != (6,) or not np.all(np.isfinite(K)) or np.any(K <= 0):
            reasons.append(f"stiffness needs 6 finite values > 0 (K in S++), got {K.tolist()}")
        else:
            D = self.damping_vector()
            if D.shape != (6,) or not np.all(np.isfinite(D)) or np.any(D <= 0):
                reasons.append(f"damping needs 6 finite values > 0 (D in S++), got {D.tolist()}")
        for name in ("min_stiffness_fraction", "min_damping_fraction"):
            v = getattr(self, name)
            if not _finite(v) or not 0.0 < v < 1.0:
                reasons.append(f"{name} must be in (0, 1), got {v}")
        if not _finite(self.representable_threshold) or self.representable_threshold <= 0:
            reasons.append(f"representable_threshold must be > 0, got {self.representable_threshold}")
        if not _finite(self.constraint_tolerance) or self.constraint_tolerance < 0:
            reasons.append(f"constraint_tolerance must be >= 0, got {self.constraint_tolerance}")
        if not isinstance(self.max_obstacles, int) or self.max_obstacles < 1:
            reasons.append(f"max_obstacles must be an integer >= 1, got {self.max_obstacles}")
        if self.protected is not None:
            reasons += self.protected.validate()
        reasons += solver_reasons(self.solver)
        return reasons


@dataclass(frozen=True)
class NullspaceFilterParameters(_Checked):
    """Paper V filter: QP of Eq. 45 in ``z = [dk_n, dd_n]``.

    ``nullspace_stiffness``/``nullspace_damping`` are the nominal ``k_n``, ``d_n`` of Eq. 15 (must
    equal the nominal controller's). The safety distance of link ``i`` is
    ``D_s,i = r_capsule,i + r_obstacle + barrier.safety_distance`` (Sec. 4.3, ``D_s,i = r_r,i + r_o``
    with the protective distance ``r_r,i`` = capsule radius + the required surface clearance).
    """

    barrier: BarrierParameters = field(default_factory=lambda: BarrierParameters(safety_distance=0.05))
    tank: TankParameters = field(default_factory=TankParameters)
    nullspace_stiffness: float = 10.0  # k_n [Nm/rad]
    nullspace_damping: float | None = None  # d_n [Nm s/rad]; None -> 2 sqrt(k_n)
    beta: float = 1.0  # W_z = diag(1, beta) of Eq. 28, > 0
    activation_distance: float = 0.3  # links farther than this from an obstacle's surface add no row [m]
    min_gain: float = 1e-3  # strictness of Eq. 44: k_n', d_n' >= min_gain
    tank_margin: float = 1e-6  # J kept above the floor by the tank row (solver tolerance)
    constraint_tolerance: float = 1e-6
    max_rows: int = 24  # barrier rows allocated once (links x obstacles)
    solver: str = "proxsuite"  # QP solver of Eq. 45 (pandahrc.safety.qp_solver.TWO_VARIABLE_QP_SOLVERS)

    def damping_value(self) -> float:
        return (
            2.0 * math.sqrt(self.nullspace_stiffness)
            if self.nullspace_damping is None
            else float(self.nullspace_damping)
        )

    def validate(self) -> list[str]:
        reasons = self.barrier.validate() + self.tank.validate()
        if not _finite(self.nullspace_stiffness) or self.nullspace_stiffness <= 0:
            reasons.append(f"null-space stiffness k_n must be > 0 (Eq. 44), got {self.nullspace_stiffness}")
        elif not _finite(self.damping_value()) or self.damping_value() <= 0:
            reasons.append(f"null-space damping d_n must be > 0 (Eq. 44), got {self.nullspace_damping}")
        if not _finite(self.beta) or self.beta <= 0:
            reasons.append(f"beta of W_z (Eq. 28) must be > 0, got {self.beta}")
        if not _finite(self.activation_distance) or self.activation_distance <= 0:
            reasons.append(f"activation_distance must be > 0 m, got {self.activation_distance}")
        if not _finite(self.min_gain) or self.min_gain <= 0:
            reasons.append(f"min_gain must be > 0 (strict positivity, Eq. 44), got {self.min_gain}")
        if not _finite(self.tank_margin) or self.tank_margin < 0:
            reasons.append(f"tank_margin must be >= 0, got {self.tank_margin}")
        if not _finite(self.constraint_tolerance) or self.constraint_tolerance < 0:
            reasons.append(f"constraint_tolerance must be >= 0, got {self.constraint_tolerance}")
        if not isinstance(self.max_rows, int) or self.max_rows < 1:
            reasons.append(f"max_rows must be an integer >= 1, got {self.max_rows}")
        reasons += solver_reasons(self.solver, TWO_VARIABLE_QP_SOLVERS)
        return reasons


@dataclass(frozen=True)
class FallbackParameters(_Checked):
    """The safe action used when a QP is infeasible or fails (:mod:`pandahrc.safety.fallback`)."""

    joint_damping: np.ndarray = field(
        default_factory=lambda: np.array([40.0, 40.0, 40.0, 40.0, 10.0, 10.0, 5.0])
    )  # Cartesian mode: tau = -D_j dq + C dq [Nm s/rad]
    nullspace_damping: float = 20.0  # null-space mode: d_n' while the null-space motion is shut down

    def validate(self) -> list[str]:
        reasons = []
        d = np.asarray(self.joint_damping, dtype=float)
        if d.shape != (7,) or not np.all(np.isfinite(d)) or np.any(d <= 0):
            reasons.append(f"fallback joint damping needs 7 finite values > 0, got {d.tolist()}")
        if not _finite(self.nullspace_damping) or self.nullspace_damping <= 0:
            reasons.append(f"fallback null-space damping must be > 0, got {self.nullspace_damping}")
        return reasons


def field_names(cls: type) -> tuple[str, ...]:
    """Names of a parameter dataclass's fields (for building from mappings)."""
    return tuple(f.name for f in fields(cls))
