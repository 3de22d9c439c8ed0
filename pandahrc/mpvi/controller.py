"""MPVI on the Panda: one 1 kHz cycle of Paper VI Eq. 44 with the first input applied, as a control law.

Per cycle (:meth:`MpviController.compute`):

1. state: ``rho``, ``rho_dot = J_t dq``; reference ``rho_d, rho_d_dot`` at ``t + j T_s``, j = 0..h;
   error ``x_k = [rho_d - rho, rho_d_dot - rho_dot]`` (Eq. 8);
2. human-force prediction ``U^r`` at ``t + j T_s``, j = 0..h-1 (Eqs. 45-46, 76-77);
3. model update: ``W = J_t M^-1 J_t^T``, modal decomposition, ZOH (Eqs. 10-11, 41-42);
4. condensing and barrier rows at every horizon step (Eqs. 49-55), QP (44) on proxsuite (or daqp,
   ``params.solver``);
5. first input applied: ``F = F_ref + [Delta u, 0]`` with ``F_ref = K (p_d - p) - D v`` the
   reference impedance force (Eq. 7, gravity excluded as the robot adds it; ``K (p_d - p) +
   D (v_d - v)`` with ``reference_velocity_feedforward``) and
   ``Delta u = -V u_tilde_0`` (:mod:`pandahrc.mpvi.problem`); torque
   ``tau = J^T F + null-space posture + C dq`` (the Cartesian impedance law, rate-limited).

Protected geometry (``protected_geometry``, :mod:`pandahrc.mpvi.protection`): ``tcp`` is Paper VI's
EE point (one sphere ``R = r_o + D_s`` per obstacle); ``hand`` protects the capsules of link 7, the
hand and both fingers, beyond the paper: per obstacle and capsule a sphere of Eq. 25 moved by the
capsule's closest point's offset from ``rho`` (the orientation held over the horizon), recomputed
every cycle before the condensing, so the QP, its rows and the 1-step law stay the paper's with more
spheres. ``h`` is then the minimum over those spheres (surface distance minus the clearance).

Fallback (documented, counted in ``fallbacks``): when the solver reports the QP infeasible (with a
finite ``max_correction``, or with ``hand``, whose several spheres per obstacle can leave a QP
feasible only with corrections of kN or not at all; proxsuite's certificate is now and then false
on such a nearly infeasible QP, and a cold retry is made first) or not converged, the command is
the 1-step SCBF filter of Paper IV (:mod:`pandahrc.safety.one_step`), which is always feasible; an
unsolved QP never passes its (meaningless) iterate.

Reconfiguration (:meth:`reconfigure`): a new :class:`MpviProblem` (new QP) is built
first when the QP's dimensions or its solver change (horizon, step, obstacle count, box on/off,
``solver``), then all
references are swapped at once; weights and ``gamma`` update in place.
"""

from __future__ import annotations

import math
import time
from typing import NamedTuple

import numpy as np

from pandahrc.control.base import ControlLaw
from pandahrc.control.cartesian_impedance import ImpedanceGains
from pandahrc.control.orientation import quat_from_matrix
from pandahrc.model.dynamics import Dynamics, RobotModel
from pandahrc.mpvi.barrier import safety_radius
from pandahrc.mpvi.force_prediction import ForcePredictor
from pandahrc.mpvi.impedance_model import ModalModel, modal_model, translational_mobility
from pandahrc.mpvi.parameters import MpviParameters
from pandahrc.mpvi.problem import MpviProblem, QpStatus
from pandahrc.mpvi.protection import ProtectedPoints, protected_points
from pandahrc.mpvi.reference import PathReference
from pandahrc.mpvi.torque import ImpedanceTorque
from pandahrc.safety.one_step import compliance_realization, one_step_correction


class MpviInputs(NamedTuple):
    q: np.ndarray  # (7,) rad
    dq: np.ndarray  # (7,) rad/s
    dynamics: Dynamics  # model terms at (q, dq)
    time: float  # t_k [s] (the reference's time base)
    reference: PathReference  # rho_d(t) [m]
    orientation_d: np.ndarray  # (4,) [x, y, z, w] orientation reference
    force_ext: np.ndarray  # (3,) estimated external force ON the robot at the EE, base frame [N]


class MpviOutputs(NamedTuple):
    tau: np.ndarray  # (7,) J^T F + tau_nullspace + C dq, rate-limited, w/o gravity [Nm]
    force: np.ndarray  # (6,) commanded F = F_ref + [correction, 0] [N; Nm]
    force_reference: np.ndarray  # (6,) F_ref = K e_d + D (v_d - v), reference impedance (Eq. 7) [N; Nm]
    correction: np.ndarray  # (3,) Delta u = F - F_ref (translation) [N]
    h: float  # min over the barrier spheres of Eq. 25, |rho - rho_obs| - R [m] (inf without obstacles)
    predicted_force: np.ndarray  # (h_p, 3) U^r: F_hat(t + j T_s | t), j = 0..h_p-1 [N]
    status: QpStatus  # how the command was obtained
    iterations: int  # proxsuite iterations this cycle
    solve_time: float  # proxsuite update + solve wall time [s]
    step_time: float  # whole compute(): model update, condensing, QP, torque [s]
    fallbacks: int  # cycles so far that used the fallback
    law_time: float  # model update + condensing + QP (W, Eqs. 8-11, 41-62, proxsuite) [s]
    step_cpu_time: float = 0.0  # step_time as thread CPU time (excludes preemption) [s]


def impedance_gains(params: MpviParameters) -> ImpedanceGains:
    kt, kr = params.translational_stiffness, params.rotational_stiffness
    return ImpedanceGains(
        stiffness=np.array([kt] * 3 + [kr] * 3),
        damping=np.array([params.damping_t()] * 3 + [params.damping_r()] * 3),
        nullspace_stiffness=params.nullspace_stiffness,
        delta_tau_max=params.delta_tau_max,
    )


def build_problem(params: MpviParameters, spheres_per_obstacle: int = 1) -> MpviProblem:
    """Eq. 44 for ``params``, one row block per obstacle and protected primitive."""
    return MpviProblem(
        3,
        params.horizon,
        params.step,
        len(params.obstacles) * spheres_per_obstacle,
        q_position=params.q_position,
        q_velocity=params.q_velocity,
        r_input=params.r_input,
        gamma=params.gamma,
        max_correction=params.max_correction,
        eps=params.solver_eps,
        max_iter=params.solver_max_iter,
        instant_constraint=params.instant_constraint,
        instant_gain=params.instant_gain,
        instant_margin=params.instant_margin,
        solver=params.solver,
    )


class MpviController(ControlLaw[MpviInputs, MpviOutputs]):
    """Model predictive variable impedance (Paper VI) with the Cartesian impedance torque shell."""

    def __init__(self, params: MpviParameters | None = None, model: RobotModel | None = None) -> None:
        """``model`` serves the kinematics of the protected capsules (``protected_geometry: hand``)."""
        self.params = (params or MpviParameters()).check()
        self._robot = model
        self._torque = ImpedanceTorque(impedance_gains(self.params))
        self._predictor = self._new_predictor(self.params)
        self._protection: ProtectedPoints | None = self._new_protection(self.params)
        self._problem = build_problem(self.params, self._spheres_per_obstacle())
        self._set_obstacles(self.params)
        self._lead = self.params.step * np.arange(self.params.horizon + 1)
        self._lead_inputs = self._lead[:-1].copy()
        self._model: ModalModel | None = None  # LPV model in use (kept while W is within model_tolerance)
        self._W_model = np.zeros((3, 3))
        self._W_scale = 0.0
        self._orientation_src: np.ndarray | None = None
        self._zero3 = np.zeros(3)
        self._plan: np.ndarray | None = None
        self._last_reference: np.ndarray | None = None
        self._last_solution: tuple | None = None
        self.fallbacks = 0
        self._orientation_d: np.ndarray | None = None
        self.timings: dict[str, list[float]] | None = None  # set to {} to record the step breakdown [s]
        self._modal_time = 0.0

    @staticmethod
    def _new_predictor(p: MpviParameters) -> ForcePredictor:
        return ForcePredictor(p.predictor, p.slope_samples, p.slope_sample_period)

    def _new_protection(self, p: MpviParameters) -> ProtectedPoints | None:
        return protected_points(p.protected_geometry, p.protection_clearance, self._robot)

    def _spheres_per_obstacle(self) -> int:
        return 1 if self._protection is None else self._protection.count

    def _set_obstacles(self, p: MpviParameters) -> None:
        """The barrier spheres: one per obstacle (``tcp``) or per obstacle and primitive (``hand``,
        centres moved every cycle by :meth:`ProtectedPoints.centers`)."""
        if self._protection is None:
            self._center_velocities: np.ndarray | None = None  # Paper VI's fixed obstacles
            self._centers = np.array([o.center for o in p.obstacles]).reshape(-1, 3)
            self._radii = np.array([safety_radius(o, p.safety_distance) for o in p.obstacles])
            return
        self._radii = self._protection.radii(p.obstacles)
        self._centers = np.zeros((self._radii.size, 3))
        self._center_velocities = np.zeros((self._radii.size, 3))

    # -- lifecycle ---------------------------------------------------------------------
    def reset(self, inputs: MpviInputs) -> None:
        """Zero torque history, posture = current q, empty force history, cold QP."""
        self._torque.reset(inputs.q, inputs.orientation_d)
        self._orientation_d = np.asarray(inputs.orientation_d, dtype=float).copy()
        self._predictor.reset()
        self._problem.reset()
        self._model = None
        self._plan = None

    def reconfigure(self, params: MpviParameters) -> None:
        """Switch to ``params`` (ValueError with the reasons if invalid; nothing changes then)."""
        params.check()
        old = self.params
        protection = self._protection
        if (params.protected_geometry, params.protection_clearance) != (
            old.protected_geometry,
            old.protection_clearance,
        ):
            protection = self._new_protection(params)
        per_obstacle = 1 if protection is None else protection.count
        problem = build_problem(params, per_obstacle) if old.needs_rebuild(params) else None
        predictor = (
            self._new_predictor(params)
            if (params.predictor, params.slope_samples, params.slope_sample_period)
            != (old.predictor, old.slope_samples, old.slope_sample_period)
            else None
        )
        gains = impedance_gains(params)
        # swap (nothing below can fail)
        if problem is not None:
            self._problem = problem
            self._plan = None
            self._lead = params.step * np.arange(params.horizon + 1)
            self._lead_inputs = self._lead[:-1].copy()
        else:
            self._problem.set_weights(params.q_position, params.q_velocity, params.r_input, params.gamma)
        if predictor is not None:
            self._predictor = predictor
        self._protection = protection
        self._torque.set_gains(gains)
        self.params = params
        self._model = None  # stiffness/damping may have changed: re-evaluate the LPV model
        self._set_obstacles(params)

    def take_over(self, other: MpviController) -> None:
        """Bumpless switch from ``other`` (torque history, posture, orientation, force history)."""
        self._torque._tau_prev = other._torque._tau_prev.copy()
        self._torque._q_ns = other._torque._q_ns.copy()
        if other._orientation_d is not None:
            self._orientation_d = other._orientation_d.copy()
            self._torque.set_orientation(self._orientation_d)
        if (self.params.predictor, self.params.slope_samples, self.params.slope_sample_period) == (
            other.params.predictor,
            other.params.slope_samples,
            other.params.slope_sample_period,
        ):
            self._predictor = other._predictor

    @property
    def predictor(self) -> ForcePredictor:
        return self._predictor

    # -- the cycle ------------------------------------------------------------------------
    def _correction(
        self,
        inputs: MpviInputs,
        rho: np.ndarray,
        v: np.ndarray,
        ref_p: np.ndarray,
        ref_v: np.ndarray,
        Ur: np.ndarray,
        W: np.ndarray,
        v_d0: np.ndarray,
    ) -> tuple[np.ndarray, QpStatus, int, float]:
        p = self.params
        t0 = time.perf_counter()
        model = self._lpv_model(W)
        self._modal_time = time.perf_counter() - t0
        lin: np.ndarray | None
        if p.linearization == "current":
            lin = np.broadcast_to(rho, (p.horizon, 3))
        elif p.linearization == "plan":
            lin = self._plan
        else:
            lin = None  # the reference behaviour X^r
        sol = self._problem.solve(
            model, rho, v, ref_p, ref_v, Ur, self._centers, self._radii, lin, self._center_velocities
        )
        if sol.status in (QpStatus.SOLVED, QpStatus.UNCONSTRAINED):
            if p.linearization == "plan":
                self._plan = self._problem.planned_positions(model, sol)
            else:
                self._plan = None
            self._last_reference = sol.reference_positions
            self._last_solution = (model, sol)
            return sol.correction, sol.status, sol.iterations, sol.solve_time
        self.fallbacks += 1
        self._plan = None
        self._last_reference = sol.reference_positions
        self._last_solution = None
        corr = self._one_step(rho, v, W, ref_p[0] - rho, v_d0 - v, inputs.force_ext)
        return corr, sol.status, sol.iterations, sol.solve_time

    def _lpv_model(self, W: np.ndarray) -> ModalModel:
        """Eqs. 8-11 at the current ``W`` in modal form. The model object last built is kept while
        ``W`` has moved by at most ``model_tolerance`` (relative, max norm) since it was built, so
        that the QP keeps its cached matrices (0: a new model every cycle)."""
        model = self._model
        tol = self.params.model_tolerance
        if model is not None and tol > 0.0 and float(np.abs(W - self._W_model).max()) <= tol * self._W_scale:
            return model
        p = self.params
        model = modal_model(W, p.translational_stiffness, p.damping_t())
        self._model = model
        self._W_model = W
        self._W_scale = float(np.abs(W).max())
        return model

    def _one_step(
        self,
        rho: np.ndarray,
        v: np.ndarray,
        W: np.ndarray,
        e_p: np.ndarray,
        e_v: np.ndarray,
        force_ext: np.ndarray,
    ) -> np.ndarray:
        p = self.params
        nominal = p.translational_stiffness * e_p + p.damping_t() * e_v + force_ext
        corr, _ = one_step_correction(
            rho,
            v,
            W,
            nominal,
            self._centers,
            self._radii,
            p.gamma,
            p.baseline_braking_acceleration,
            p.baseline_exponent,
        )
        return corr

    def compute(self, inputs: MpviInputs) -> MpviOutputs:
        c0 = time.thread_time()
        t0 = time.perf_counter()
        dyn = inputs.dynamics
        rho = dyn.position
        J = dyn.J
        v = J[:3] @ inputs.dq
        ref_p, ref_v = inputs.reference.sample_ahead(inputs.time, self._lead)
        self._predictor.update(inputs.time, inputs.force_ext)
        Ur = self._predictor.predict(self._lead_inputs)
        tW = time.perf_counter()
        W = translational_mobility(dyn.M, J)
        t1 = time.perf_counter()
        if self._protection is not None:  # the moved spheres of link 7, the hand, fingers (condensing)
            self._protection.centers(rho, dyn.rotation, self._centers)
            if self._center_velocities is not None:
                self._protection.center_velocities(rho, J[3:] @ inputs.dq, self._center_velocities)
        self._modal_time = 0.0
        if self.params.reference_velocity_feedforward:
            v_d0, U_model = ref_v[0], Ur
        else:
            # Eq. 7: F = K (rho_d - rho) - D rho_dot; in the error state of Eq. 8 the reference
            # velocity then enters as the known input -D rho_d_dot next to the external force
            v_d0, U_model = self._zero3, Ur - self.params.damping_t() * ref_v[:-1]
        corr, status, iters, solve_time = self._correction(inputs, rho, v, ref_p, ref_v, U_model, W, v_d0)
        t2 = time.perf_counter()
        od = inputs.orientation_d
        if od is not self._orientation_src:
            if self._orientation_d is None or not np.array_equal(self._orientation_d, od):
                self._orientation_d = np.asarray(od, dtype=float).copy()
                self._torque.set_orientation(self._orientation_d)
            self._orientation_src = od
        tau, force = self._torque.compute(
            inputs.q, inputs.dq, J, rho, dyn.rotation, dyn.coriolis, ref_p[0], v_d0, corr
        )
        radii = self._radii
        if radii.size == 1:
            c = self._centers[0]
            dx, dy, dz = float(rho[0] - c[0]), float(rho[1] - c[1]), float(rho[2] - c[2])
            h = math.sqrt(dx * dx + dy * dy + dz * dz) - float(radii[0])
        elif radii.size:
            diff = rho - self._centers
            h = float(np.min(np.sqrt(np.einsum("ij,ij->i", diff, diff)) - radii))
        else:
            h = math.inf
        force_ref = force.copy()
        force_ref[:3] -= corr
        t3 = time.perf_counter()
        if self.timings is not None:
            # model update: W, modal decomposition, condensed-matrix build (Eqs. 10-11, 41-42, 50);
            # condensing: protected points (hand), X^r, barrier rows, Hessian assembly (Eqs. 47,
            # 51-55, 62); QP: the solver (proxsuite or daqp);
            # mpvi = the three (the law itself); other: reference sampling, force prediction,
            # torque shell, h
            build = self._problem.last_build_time if status != QpStatus.ONE_STEP else 0.0
            model_update = (t1 - tW) + self._modal_time + build
            condensing = (t2 - t1) - self._modal_time - build - solve_time
            for key, value in (
                ("model_update", model_update),
                ("condensing", condensing),
                ("qp", solve_time),
                ("mpvi", t2 - tW),
                ("other", (tW - t0) + (t3 - t2)),
                ("step", t3 - t0),
            ):
                self.timings.setdefault(key, []).append(value)
        return MpviOutputs(
            tau,
            force,
            force_ref,
            corr,
            h,
            Ur,
            status,
            iters,
            solve_time,
            t3 - t0,
            self.fallbacks,
            t2 - tW,
            time.thread_time() - c0,
        )

    def planned_positions(self) -> np.ndarray | None:
        """The last plan's ``rho(t + j T_s)``, j = 1..h (None after a fallback); off the 1 kHz path."""
        if self._last_solution is None:
            return None
        model, sol = self._last_solution
        return self._problem.planned_positions(model, sol)


class OneStepController(MpviController):
    """The 1-step formulation of Paper IV (Eq. 47) in the same shell: MPVI's baseline."""

    def _correction(
        self,
        inputs: MpviInputs,
        rho: np.ndarray,
        v: np.ndarray,
        ref_p: np.ndarray,
        ref_v: np.ndarray,
        Ur: np.ndarray,
        W: np.ndarray,
        v_d0: np.ndarray,
    ) -> tuple[np.ndarray, QpStatus, int, float]:
        t0 = time.perf_counter()
        e_p, e_v = ref_p[0] - rho, v_d0 - v
        corr = self._one_step(rho, v, W, e_p, e_v, inputs.force_ext)
        p = self.params
        if p.baseline_realization == "compliance":
            corr = compliance_realization(
                corr,
                e_p,
                e_v,
                p.translational_stiffness,
                p.damping_t(),
                p.baseline_max_gain_factor,
                p.baseline_min_stiffness_fraction,
            )
        return corr, QpStatus.ONE_STEP, 0, time.perf_counter() - t0


def orientation_of(dynamics: Dynamics) -> np.ndarray:
    """Current EE orientation ``[x, y, z, w]`` (to hold it as the orientation reference)."""
    return quat_from_matrix(dynamics.rotation)
