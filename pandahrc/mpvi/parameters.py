"""Parameters of the MPVI controller (Paper VI) and of its 1-step baseline (Paper IV).

Defaults are the values of Paper VI Sec. 6.1: horizon ``h_p = h_c = 10`` steps of
``T_s = 0.1 s``, ``Q = I_6`` (position and velocity weights 1), ``R = 0.1 I_3``,
``K = 150 N/m`` and ``10 Nm/rad``, ``D = 2 sqrt(K)``; ``gamma`` and ``D_s`` are per
experiment (Sec. 6.2: ``D_s = 0.05 m``, ``gamma = 5``).

:meth:`MpviParameters.validate` returns the list of reasons a parameter set is refused
(empty when valid); :meth:`MpviParameters.check` raises :class:`ValueError` with them.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field, replace
from typing import Any

from pandahrc.geometry import Sphere
from pandahrc.safety.protected import CHOICES
from pandahrc.safety.qp_solver import QP_SOLVERS

PREDICTORS = ("zero", "constant", "linear")
REALIZATIONS = ("force", "compliance")
LINEARIZATIONS = ("reference", "plan", "current")
PROTECTED_GEOMETRIES = CHOICES  # tcp | hand (pandahrc.safety.protected)


@dataclass(frozen=True)
class MpviParameters:
    """Everything the MPVI law and its 1-step baseline need (SI units)."""

    horizon: int = 10  # h_p = h_c, number of prediction steps
    step: float = 0.1  # T_s, prediction step [s] (Eqs. 41-42)
    q_position: float = 1.0  # Q block on the position error [1/m^2] (Q = diag(q_p I, q_v I))
    q_velocity: float = 1.0  # Q block on the velocity error [s^2/m^2]
    r_input: float = 0.1  # R = r I on the input (external-force) deviation [1/N^2]
    gamma: float = 5.0  # gamma of the forward-invariance condition, Eq. 28 [1/s]
    safety_distance: float = 0.05  # D_s [m], from the obstacle sphere's surface (radius 0 = point, Eq. 25)
    obstacles: tuple[Sphere, ...] = field(default_factory=tuple)
    # tcp: the paper's EE point rho (R = r_o + D_s); hand: the link 7, hand and finger capsules
    # (pandahrc.mpvi.protection.MPVI_HAND_LINKS), R_i = r_i + r_o + protection_clearance
    protected_geometry: str = "tcp"
    protection_clearance: float = 0.0  # protected_geometry hand: surface distance kept [m], >= 0
    predictor: str = "linear"  # human-force model over the horizon: zero | constant | linear (Eqs. 45, 76)
    slope_samples: int = 10  # N_r of Eq. 77
    slope_sample_period: float = 0.01  # spacing of the N_r samples [s]; each sample = mean over it
    linearization: str = (
        "reference"  # ray to: reference-behaviour prediction X^r_j | previous plan | current rho
    )
    max_correction: float = math.inf  # bound on each modal component of the force correction [N]
    instant_constraint: bool = True  # add the current-state row (see pandahrc.mpvi.problem)
    instant_gain: float | None = (
        100.0  # gamma_0: decay rate allowed for psi = h + h_dot/gamma by that row [1/s]
    )
    instant_margin: float = 0.001  # that row keeps psi >= margin [m] (robustness to model error)
    model_tolerance: float = 1e-3  # relative change of W (max norm) re-evaluating the LPV model (0: always)
    # False: F = K (rho_d - rho) - D rho_dot, Paper VI Eq. 7 and Paper IV Eq. 22 (the robot lags a
    # moving reference by D v / K); True: the damping acts on rho_d_dot - rho_dot (no lag)
    reference_velocity_feedforward: bool = False
    translational_stiffness: float = 150.0  # K_t [N/m] (isotropic: the modal decoupling needs it)
    translational_damping: float | None = None  # D_t [Ns/m]; None -> 2 sqrt(K_t)
    rotational_stiffness: float = 10.0  # K_r [Nm/rad]
    rotational_damping: float | None = None  # D_r [Nms/rad]; None -> 2 sqrt(K_r)
    nullspace_stiffness: float = 0.5  # k_n [Nm/rad]
    delta_tau_max: float = 1.0  # torque change limit per 1 ms cycle [Nm]
    solver: str = "proxsuite"  # QP solver of Eq. 44: proxsuite | daqp (pandahrc.mpvi.problem)
    solver_eps: float = 1e-9  # proxsuite absolute tolerance (daqp: its primal tolerance)
    solver_max_iter: int = 100  # proxsuite iteration limit (not converged -> fallback)
    baseline_braking_acceleration: float = 10.0  # a_br of Paper IV Eq. 31 [m/s^2]
    baseline_exponent: int = 1  # Z of Paper IV kappa(h) = gamma h^Z (1: the class-K function of Eq. 28)
    # how the 1-step baseline applies its QP force: "force" (added as computed) or "compliance"
    # (as Paper IV's diagonal stiffness/damping variation, Eqs. 48-51: clipped to what K' >= 0.05 K,
    # dD >= 0 can produce; see pandahrc.safety.one_step.compliance_realization)
    baseline_realization: str = "compliance"
    baseline_max_gain_factor: float = 10.0  # compliance realization: K' <= f K, D' <= f D (a reading)
    baseline_min_stiffness_fraction: float = 0.05  # compliance realization: K' >= f K (S++, Eq. 49)

    def damping_t(self) -> float:
        d = self.translational_damping
        return 2.0 * math.sqrt(self.translational_stiffness) if d is None else float(d)

    def damping_r(self) -> float:
        d = self.rotational_damping
        return 2.0 * math.sqrt(self.rotational_stiffness) if d is None else float(d)

    def with_changes(self, **changes: Any) -> MpviParameters:
        return replace(self, **changes)

    def validate(self) -> list[str]:
        """Reasons this parameter set cannot be used (empty list: valid)."""
        reasons: list[str] = []

        def finite(name: str) -> bool:
            value = getattr(self, name)
            if not isinstance(value, (int, float)) or isinstance(value, bool) or not math.isfinite(value):
                reasons.append(f"{name} must be a finite number, got {value!r}")
                return False
            return True

        if not isinstance(self.horizon, int) or isinstance(self.horizon, bool) or self.horizon < 1:
            reasons.append(f"horizon must be an integer >= 1, got {self.horizon!r}")
        elif self.horizon > 200:
            reasons.append(f"horizon must be <= 200 steps (QP size), got {self.horizon}")
        if finite("step") and self.step <= 0.0:
            reasons.append(f"step (T_s) must be > 0 s, got {self.step}")
        for name in ("q_position", "q_velocity", "r_input"):
            if finite(name) and getattr(self, name) < 0.0:
                reasons.append(f"{name} must be >= 0 (a weight), got {getattr(self, name)}")
        if not reasons and self.r_input == 0.0 and self.q_position == 0.0 and self.q_velocity == 0.0:
            reasons.append("q_position, q_velocity and r_input cannot all be 0 (no cost)")
        if finite("gamma") and self.gamma <= 0.0:
            reasons.append(f"gamma must be > 0 (Eq. 28), got {self.gamma}")
        if finite("safety_distance") and self.safety_distance <= 0.0:
            reasons.append(f"safety_distance D_s must be > 0 m, got {self.safety_distance}")
        for obstacle in self.obstacles:
            if not isinstance(obstacle, Sphere):
                reasons.append(f"obstacle {obstacle!r} must be a pandahrc.geometry.Sphere")
        if self.protected_geometry not in PROTECTED_GEOMETRIES:
            reasons.append(
                f"protected_geometry must be one of {list(PROTECTED_GEOMETRIES)}, "
                f"got {self.protected_geometry!r}"
            )
        if finite("protection_clearance") and not 0.0 <= self.protection_clearance <= 1.0:
            reasons.append(f"protection_clearance must be in [0, 1] m, got {self.protection_clearance}")
        if self.predictor not in PREDICTORS:
            reasons.append(f"predictor must be one of {list(PREDICTORS)}, got {self.predictor!r}")
        if self.linearization not in LINEARIZATIONS:
            reasons.append(f"linearization must be one of {list(LINEARIZATIONS)}, got {self.linearization!r}")
        if not isinstance(self.slope_samples, int) or self.slope_samples < 2:
            reasons.append(f"slope_samples (N_r) must be an integer >= 2, got {self.slope_samples!r}")
        if finite("slope_sample_period") and self.slope_sample_period <= 0.0:
            reasons.append(f"slope_sample_period must be > 0 s, got {self.slope_sample_period}")
        if not (isinstance(self.max_correction, (int, float)) and self.max_correction > 0.0):
            reasons.append(f"max_correction must be > 0 N (inf = unbounded), got {self.max_correction!r}")
        if self.instant_gain is not None and finite("instant_gain") and self.instant_gain <= 0.0:
            reasons.append(f"instant_gain must be > 0 1/s (or unset for gamma), got {self.instant_gain}")
        if finite("instant_margin") and not 0.0 <= self.instant_margin < self.safety_distance:
            reasons.append(f"instant_margin must be in [0, D_s), got {self.instant_margin}")
        if finite("model_tolerance") and not 0.0 <= self.model_tolerance < 1.0:
            reasons.append(f"model_tolerance must be in [0, 1), got {self.model_tolerance}")
        if finite("translational_stiffness") and self.translational_stiffness <= 0.0:
            reasons.append(
                f"translational_stiffness must be > 0 N/m (Eq. 13), got {self.translational_stiffness}"
            )
        if finite("rotational_stiffness") and self.rotational_stiffness < 0.0:
            reasons.append(f"rotational_stiffness must be >= 0, got {self.rotational_stiffness}")
        for name in ("translational_damping", "rotational_damping"):
            value = getattr(self, name)
            if value is not None and finite(name) and value <= 0.0:
                reasons.append(f"{name} must be > 0 (or unset for 2 sqrt(K)), got {value}")
        if finite("nullspace_stiffness") and self.nullspace_stiffness < 0.0:
            reasons.append(f"nullspace_stiffness must be >= 0, got {self.nullspace_stiffness}")
        if finite("delta_tau_max") and self.delta_tau_max <= 0.0:
            reasons.append(f"delta_tau_max must be > 0 Nm, got {self.delta_tau_max}")
        if self.solver not in QP_SOLVERS:
            reasons.append(f"solver must be one of {list(QP_SOLVERS)}, got {self.solver!r}")
        if finite("solver_eps") and self.solver_eps <= 0.0:
            reasons.append(f"solver_eps must be > 0, got {self.solver_eps}")
        if not isinstance(self.solver_max_iter, int) or self.solver_max_iter < 1:
            reasons.append(f"solver_max_iter must be an integer >= 1, got {self.solver_max_iter!r}")
        if finite("baseline_braking_acceleration") and self.baseline_braking_acceleration <= 0.0:
            reasons.append(
                f"baseline_braking_acceleration must be > 0, got {self.baseline_braking_acceleration}"
            )
        if (
            not isinstance(self.baseline_exponent, int)
            or self.baseline_exponent < 1
            or self.baseline_exponent % 2 == 0
        ):
            reasons.append(f"baseline_exponent Z must be an odd integer >= 1, got {self.baseline_exponent!r}")
        if finite("baseline_max_gain_factor") and self.baseline_max_gain_factor < 1.0:
            reasons.append(f"baseline_max_gain_factor must be >= 1, got {self.baseline_max_gain_factor}")
        if (
            finite("baseline_min_stiffness_fraction")
            and not 0.0 < self.baseline_min_stiffness_fraction <= 1.0
        ):
            reasons.append(
                "baseline_min_stiffness_fraction must be in (0, 1], "
                f"got {self.baseline_min_stiffness_fraction}"
            )
        if self.baseline_realization not in REALIZATIONS:
            reasons.append(
                f"baseline_realization must be one of {list(REALIZATIONS)}, got {self.baseline_realization!r}"
            )
        return reasons

    def check(self) -> MpviParameters:
        """``self`` if valid, else :class:`ValueError` listing every reason."""
        reasons = self.validate()
        if reasons:
            raise ValueError("; ".join(reasons))
        return self

    def needs_rebuild(self, other: MpviParameters) -> bool:
        """True when switching to ``other`` needs a new QP (dimensions, box, solver settings, extra row)."""
        return (
            self.horizon != other.horizon
            or self.step != other.step
            or len(self.obstacles) != len(other.obstacles)
            or self.protected_geometry != other.protected_geometry
            or math.isfinite(self.max_correction) != math.isfinite(other.max_correction)
            or self.max_correction != other.max_correction
            or self.instant_constraint != other.instant_constraint
            or self.instant_gain != other.instant_gain
            or self.instant_margin != other.instant_margin
            or (self.solver, self.solver_eps, self.solver_max_iter)
            != (other.solver, other.solver_eps, other.solver_max_iter)
        )


def parameters_from_mapping(
    spec: dict[str, Any] | None, base: MpviParameters | None = None
) -> MpviParameters:
    """``MpviParameters`` from a scenario ``params:`` block (unknown keys and invalid values are errors).

    ``obstacles`` is a list of ``{name, center, radius}`` spheres (``pandahrc.geometry`` mappings).
    """
    from pandahrc.geometry import obstacle_from_mapping

    spec = dict(spec or {})
    base = base or MpviParameters()
    known = set(base.__dataclass_fields__)
    unknown = sorted(set(spec) - known)
    if unknown:
        raise ValueError(f"unknown MPVI parameter(s) {unknown}; known: {sorted(known)}")
    if "obstacles" in spec:
        obstacles = []
        for item in spec["obstacles"] or []:
            obstacle = item if isinstance(item, Sphere) else obstacle_from_mapping(dict(item))
            if not isinstance(obstacle, Sphere):
                raise ValueError(f"MPVI obstacles must be spheres, got {item!r}")
            obstacles.append(obstacle)
        spec["obstacles"] = tuple(obstacles)
    for key in ("horizon", "slope_samples", "solver_max_iter", "baseline_exponent"):
        if key in spec and isinstance(spec[key], float) and float(spec[key]).is_integer():
            spec[key] = int(spec[key])
    return replace(base, **spec).check()
