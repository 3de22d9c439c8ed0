"""Iterate: execute the reference, evaluate, update it (IRLC Eq. 13 or linear ILC Eq. 35).

Iteration 0 executes the demonstration ``xi_R`` itself (``xi_d^0 = xi_R``) unless an initial
reference is given (``peg_in_hole_stiffer`` starts from the last reference of ``peg_in_hole``).
After each execution the per-iteration figures of :class:`IterationReport` are computed and the
reference is updated for the next one. Iteration ``i`` runs on a plant seeded ``seed + i``, so
stiction draws differ between iterations (as on a real robot) but are the same for both methods.
Each execution runs ``via`` the nodes or the direct closed loop (the same result; the direct
loop is the default, it needs no DDS).
"""

from __future__ import annotations

import time
from collections.abc import Callable
from dataclasses import asdict, dataclass
from typing import Any

import numpy as np

from pandahrc.control.orientation import orientation_error
from pandahrc.experiments.learning.execution import ExecutionRecord, execute_reference
from pandahrc.experiments.learning.loop import VIA
from pandahrc.experiments.learning.tasks import Task
from pandahrc.learning.convergence import conditions_along, performance_change_model
from pandahrc.learning.irlc import IterationSignals, error_signal, irlc_update, performance_index, zeta_signal
from pandahrc.learning.linear_ilc import (
    IlcFilters,
    LinearIlc,
    SecondOrderModel,
    convergence_criterion,
    fit_second_order,
    impedance_model,
    variance_accounted_for,
)
from pandahrc.learning.pose_trajectory import PoseTrajectory, rotation_exp
from pandahrc.model.dynamics import RobotModel

METHODS = ("irlc", "ilc")
MIN_FIT_SAMPLES = 1000  # iteration-0 samples before the first contact needed to fit Eq. 36


def realised_stiffness(stiffness: np.ndarray) -> np.ndarray:
    """The stiffness the impedance law realises for small pose errors [N/m; Nm/rad].

    Translation as set; rotation scaled by the law's orientation error per radian (the
    quaternion vector part of :func:`pandahrc.control.orientation.orientation_error`, as
    franka's example controller: 1/2), measured here rather than assumed.
    """
    angle = 1e-4
    err = orientation_error(rotation_exp(np.array([angle, 0.0, 0.0])), np.array([0.0, 0.0, 0.0, 1.0]))
    scale = float(np.linalg.norm(err)) / angle
    out = np.asarray(stiffness, dtype=float).copy()
    out[3:] *= scale
    return out


@dataclass
class IterationReport:
    """One iteration's figures (what ``summary.json`` lists)."""

    iteration: int
    completed: bool  # task completed (simulator ground truth)
    tracking_error: float  # RMS over t of |p_R - p| [m]
    tracking_error_max: float  # max over t of |p_R - p| [m]
    rotation_error: float  # RMS over t of |phi_R - phi| [rad]
    V: float  # beta int zeta^T D zeta dt (Eq. 21) [J]
    dV: float | None  # V^i - V^{i-1} (Eq. 22 - Eq. 21, measured) [J]; None at iteration 0
    dV_model: float | None  # Eq. 24 along iteration i-1 with its M_xi, C_xi [J]; None at i = 0 and for ILC
    dF_mean: float  # mean over t of |F_t^i - F_t^0| (translational input force, Eq. 8) [N]
    dF_max: float  # max over t of the same [N]
    dF_reference_mean: float  # mean over t of |K_t (xi_d^i - xi_d^0)_t|: force the reference shift asks [N]
    dF_reference_max: float  # max over t of the same [N]
    conditions_hold: bool  # Theorem 3.1 (18)-(20), per-DOF reading, at every checked sample
    conditions_hold_coupled: bool  # the same with the full 6x6 matrices (Omega >= 0 sufficient form)
    condition_margins: dict[str, float]  # min over t of g_e1, g_e2, Eq. 20 slack [Ns/m]; share holding
    hit: bool  # impact on the box before entering
    entry_lateral: float | None  # |tip_xy - hole axis| when the tip came within 1 mm of the top [m]
    final_depth: float  # tip depth at the end [m]
    latched: bool | None  # snap_fit only
    detail: str  # the evaluator's one-line verdict
    wall_time: float  # s of wall clock for this iteration (execution + evaluation + update)
    sim_time: float  # s simulated
    digest: str  # sha256 of the execution's joint-state stream (the same via nodes and direct)

    def as_dict(self) -> dict[str, Any]:
        return asdict(self)


class LearningCampaign:
    """``LearningCampaign(task, demo, method).run(n)``; the reference after each update is kept."""

    def __init__(
        self,
        task: Task,
        demonstration: PoseTrajectory,
        method: str = "irlc",
        seed: int = 0,
        initial_reference: PoseTrajectory | None = None,
        stride: int = 10,
        via: str = "direct",
    ) -> None:
        if method not in METHODS:
            raise ValueError(f"method must be one of {METHODS}, got {method!r}")
        if via not in VIA:
            raise ValueError(f"via must be nodes or direct, got {via!r}")
        self.task = task
        self.demo = demonstration
        self.method = method
        self.seed = int(seed)
        self.stride = int(stride)
        self.via = via
        self.gains = task.irlc_gains()
        self.model = RobotModel()
        xi_R = demonstration.xi
        if initial_reference is not None:
            if len(initial_reference) != len(demonstration):
                raise ValueError(
                    f"initial reference has {len(initial_reference)} samples, "
                    f"the demonstration {len(demonstration)}"
                )
            initial = demonstration.with_values(initial_reference.xi)
        else:
            initial = demonstration.with_values(xi_R)
        self.reference = initial  # the reference the next iteration executes
        self._first_reference = initial.xi.copy()  # xi_d^0
        self.xi_R = xi_R
        self.dxi_R = demonstration.velocity()
        self.ilc: LinearIlc | None = None
        self.ilc_models: dict[str, SecondOrderModel] = {}
        self.ilc_criterion: dict[str, dict[str, float | bool]] = {}
        self.reports: list[IterationReport] = []
        self._first: ExecutionRecord | None = None
        self._prev: tuple[ExecutionRecord, np.ndarray, np.ndarray] | None = None
        self.last_executed_reference = self.reference

    # -- one iteration ----------------------------------------------------------------
    def step(
        self, on_progress: Callable[[int, int], None] | None = None
    ) -> tuple[IterationReport, ExecutionRecord]:
        """Execute the current reference, evaluate it, and update the reference."""
        i = len(self.reports)
        t_wall = time.perf_counter()
        executed_reference = self.reference
        rec = execute_reference(
            self.task, executed_reference, self.seed + i, self.stride, self.model, on_progress, self.via
        )
        if self._first is None:
            self._first = rec
        g = self.gains
        e = error_signal(self.xi_R, rec.xi)
        zeta = zeta_signal(g, self.xi_R, rec.xi, rec.dxi, self.dxi_R)
        V = performance_index(g, zeta)
        dV = dV_model = None
        if self._prev is not None:
            prev_rec, prev_zeta, prev_e = self._prev
            dV = V - self.reports[-1].V
            if self.method == "irlc":  # Eq. 23 (and so Eq. 24) presumes the IRLC update (15)
                dV_model = performance_change_model(
                    g, prev_zeta, zeta, prev_e, e, prev_rec.terms, prev_rec.stride, 1e-3
                )
        pos_err = np.linalg.norm(e[:, :3], axis=1)
        dF = np.linalg.norm(rec.force[:, :3] - self._first.force[:, :3], axis=1)
        shift = executed_reference.xi[:, :3] - self._first_reference[:, :3]
        dF_ref = np.linalg.norm(g.stiffness[:3] * shift, axis=1)
        per_dof = conditions_along(g, rec.terms, coupled=False)
        coupled = conditions_along(g, rec.terms, coupled=True)
        res = rec.result
        self._update(rec, e)
        report = IterationReport(
            iteration=i,
            completed=bool(res.completed),
            tracking_error=float(np.sqrt(np.mean(pos_err**2))),
            tracking_error_max=float(pos_err.max()),
            rotation_error=float(np.sqrt(np.mean(np.sum(e[:, 3:] ** 2, axis=1)))),
            V=V,
            dV=dV,
            dV_model=dV_model,
            dF_mean=float(dF.mean()),
            dF_max=float(dF.max()),
            dF_reference_mean=float(dF_ref.mean()),
            dF_reference_max=float(dF_ref.max()),
            conditions_hold=per_dof.holds,
            conditions_hold_coupled=coupled.holds,
            condition_margins={
                "g_e1_min": per_dof.g_e1_min,
                "g_e2_min": per_dof.g_e2_min,
                "slack20_min": per_dof.slack20_min,
                "fraction": per_dof.fraction,
                "coupled_g_e1_min": coupled.g_e1_min,
                "coupled_slack20_min": coupled.slack20_min,
                "coupled_fraction": coupled.fraction,
            },
            hit=bool(res.hit),
            entry_lateral=None if res.entry_lateral is None else float(res.entry_lateral),
            final_depth=float(res.final_depth),
            latched=res.latched,
            detail=res.detail,
            wall_time=time.perf_counter() - t_wall,
            sim_time=executed_reference.duration,
            digest=rec.digest,
        )
        self.reports.append(report)
        self._prev = (rec, zeta, e)
        self.last_executed_reference = executed_reference
        return report, rec

    def _update(self, rec: ExecutionRecord, e: np.ndarray) -> None:
        xi_d = self.reference.xi
        if self.method == "irlc":
            new = irlc_update(self.gains, xi_d, self.xi_R, IterationSignals(rec.xi, rec.dxi), self.dxi_R)
        else:
            if self.ilc is None:
                self.ilc = self._design_ilc(xi_d, rec)
            new = self.ilc.update(xi_d, e)
        self.reference = self.reference.with_values(new)

    def _design_ilc(self, u0: np.ndarray, rec: ExecutionRecord) -> LinearIlc:
        """Eq. 36 from iteration 0 (before the first box contact), Eqs. 37-38 per DOF group.

        Per group (translation, rotation) the task's ``ilc.models`` chooses the source:

        - ``fit``: least squares on iteration 0 (:func:`fit_second_order`), as Paper III did;
        - ``impedance``: Eq. 36 derived from the impedance behaviour (Eq. 9) of the robot in
          iteration 0: the stiffness the law realises, its D and the mean diagonal of ``M_xi``
          along iteration 0 (:func:`impedance_model`). The tasks use it for the rotations, whose
          motion in the simulated iteration 0 follows the translational accelerations through the
          off-diagonal ``M_xi`` rather than their own reference, so a SISO fit there is not
          identified (variance accounted for < 0 over the whole demonstration, or a damping ratio
          on its lower bound over a short one).

        Both candidates and the variance each accounts for are reported in ``ilc_criterion``.
        """
        n = len(u0)
        contact = rec.result.first_contact_time
        end = n if contact is None else max(MIN_FIT_SAMPLES, min(n, int(contact / 1e-3)))
        opts = self.task.ilc_options
        stiffness = realised_stiffness(self.gains.stiffness)
        inertia = np.mean([np.diag(t.M_xi) for t in rec.terms[: max(1, end // rec.stride)]], axis=0)
        filters: list[IlcFilters] = []
        for name, cols, guess in (
            ("translation", slice(0, 3), SecondOrderModel(3.78, 0.64)),
            ("rotation", slice(3, 6), SecondOrderModel(2.58, 1.44)),
        ):
            fitted = fit_second_order(u0[:end, cols], rec.xi[:end, cols], guess=guess)
            physical = impedance_model(
                float(np.mean(stiffness[cols])),
                float(np.mean(self.gains.damping[cols])),
                float(np.mean(inertia[cols])),
            )
            source = opts["models"][name]
            model = fitted if source == "fit" else physical
            f = IlcFilters(model, q_cutoff_hz=opts["q_cutoff_hz"], h_cutoff_hz=opts["h_cutoff_hz"])
            crit = convergence_criterion(f)
            self.ilc_models[name] = model
            self.ilc_criterion[name] = {
                "omega_n": model.omega_n,
                "delta": model.delta,
                "source": source,
                "fit_omega_n": fitted.omega_n,
                "fit_delta": fitted.delta,
                "fit_vaf": variance_accounted_for(fitted, u0[:end, cols], rec.xi[:end, cols]),
                "impedance_omega_n": physical.omega_n,
                "impedance_delta": physical.delta,
                "impedance_vaf": variance_accounted_for(physical, u0[:end, cols], rec.xi[:end, cols]),
                "eq38_holds": crit.holds,
                "eq38_worst_ratio": crit.worst_ratio,
                "fit_samples": end,
            }
            filters.extend([f, f, f])
        return LinearIlc(filters)

    # -- many iterations -----------------------------------------------------------------
    def run(
        self,
        iterations: int,
        stop_when_completed: bool = True,
        on_iteration: Callable[[IterationReport, ExecutionRecord, PoseTrajectory], None] | None = None,
    ) -> list[IterationReport]:
        """Up to ``iterations`` executions (iteration 0 included); stops after the first completed one."""
        for _ in range(iterations):
            report, rec = self.step()
            if on_iteration is not None:
                on_iteration(report, rec, self.last_executed_reference)
            if stop_when_completed and report.completed:
                break
        return self.reports
