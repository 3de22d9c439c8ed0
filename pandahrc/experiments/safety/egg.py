"""Paper IV Sec. 4 on the node suite: kinesthetic teaching past a fragile object (an egg).

The node graph: ``hardware_node`` -> ``cartesian_impedance_controller`` (K = 250/10,
D = 2 sqrt(K), following a minimum-jerk path from the start pose, no null-space stiffness) ->
``cbf_safety_filter`` (``mode: cartesian``, ``dof`` 6: joint 7 locked at -pi/2; its nominal is
the impedance's command, remapped) -> the hardware, and a scripted person
(:class:`~pandahrc.experiments.safety.operators.GuidingOperator`) who grabs the hand and pulls
it toward the egg. ``via="nodes"`` runs the real nodes composed over loopback DDS
(:func:`pandahrc.scenarios.chain.run_chain`, the person in a
:class:`~pandahrc.experiments.input_node.WrenchInputNode`), ``via="direct"`` the same stages on
the direct closed loop (:func:`pandahrc.experiments.closed_loop.run_closed_loop`): same seed,
same joint-state stream.

The filter protects what ``protect`` declares (the paper's TCP sphere, or the hand and finger
capsules: beyond the paper, an object beside the palm or a finger is not seen by the TCP row).
The metric is the simulator's contact time with the egg and the true distances and ``h`` of
that geometry after every step (:class:`pandahrc.safety.protected.ProtectionMonitor`); a run
passes on ``h >= 0`` and no contact. ``params.filter_enabled: false`` gives the unfiltered
baseline (the same graph, the filter passing the nominal through); ``params.compare_baseline``
(default) runs both and reports the baseline under ``baseline_*``.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Callable
from typing import Any

import numpy as np

from pandahrc.control.orientation import quat_from_matrix
from pandahrc.experiments.safety.metrics import bench_tap as metrics_tap
from pandahrc.experiments.safety.metrics import stats
from pandahrc.experiments.safety.node_graph import FILTER, reference_path, run_filtered
from pandahrc.experiments.safety.operators import GuidingOperator
from pandahrc.experiments.safety.settings import tank_parameters
from pandahrc.geometry import Obstacle, Sphere
from pandahrc.model.dynamics import RobotModel
from pandahrc.safety.cartesian_filter import CartesianFilterInputs
from pandahrc.safety.parameters import CartesianFilterParameters, TankParameters
from pandahrc.safety.protected import (
    ProtectedGeometry,
    ProtectionMonitor,
    protected_geometry,
    protected_objects,
)
from pandahrc.safety.qp_solver import RecordedProblem
from pandahrc.safety.reference import ReferenceCartesianFilter
from pandahrc.scenarios.context import ScenarioContext, ScenarioOutcome


def egg_protection(
    ctx: ScenarioContext,
) -> tuple[ProtectedGeometry | None, tuple[Obstacle, ...], tuple[Obstacle, ...]]:
    """The protected robot geometry, the barrier obstacles and the true bodies of the egg scenario.

    With a ``protect`` block (``{robot: tcp|hand, tcp_radius, clearance, objects: [names]}``) the
    objects are the scene's own (shape, size, position) and every ``D_s,i = r_i + r_o + clearance``
    follows from the geometry; without it the papers' form: ``params.egg`` (a point,
    ``radius`` 0) and ``params.safety_distance`` (``D_s = r_rb + r_o``, Paper IV Eq. 25); the
    true body is then the scene object ``egg`` (its metric distances are to its surface).
    """
    spec = ctx.get("protect")
    if spec is None:
        p = dict(ctx.get("params", {}) or {})
        egg = dict(p.get("egg") or {})
        centre = np.asarray(egg.get("position", [0.307, 0.125, 0.37]), dtype=float)
        point = Sphere("egg", centre, float(egg.get("radius", 0.0)))
        scene_names = {str(o.get("name")) for o in (dict(ctx.get("scene") or {}).get("objects") or [])}
        body = protected_objects(ctx.get("scene"), ["egg"]) if "egg" in scene_names else (point,)
        return None, (point,), body
    spec = {"robot": spec} if isinstance(spec, str) else dict(spec)
    names = [str(n) for n in (spec.get("objects") or ["egg"])]
    objects = protected_objects(ctx.get("scene"), names)
    return protected_geometry(spec), objects, objects


def papers_parameters(params: CartesianFilterParameters) -> CartesianFilterParameters:
    """``params`` in the papers' form (no protected geometry, the TCP radius in ``D_s``), for
    :class:`pandahrc.safety.reference.ReferenceCartesianFilter`; refuses any other geometry."""
    g = params.protected
    if g is None:
        return params
    if not g.is_tcp_sphere:
        raise ValueError(f"the reference Cartesian filter protects the TCP only, not {g.name!r}")
    barrier = dataclasses.replace(params.barrier, safety_distance=g.tcp_radius + g.clearance)
    return dataclasses.replace(params, barrier=barrier, protected=None)


def _obstacle_values(objects: tuple[Obstacle, ...]) -> dict[str, Any]:
    """The filter's obstacle parameters for spheres (the egg scenario's objects)."""
    flat: list[float] = []
    for o in objects:
        if not isinstance(o, Sphere):
            raise ValueError(f"cbf_egg_guidance protects spheres; {o.name!r} is a {type(o).__name__}")
        flat += [*map(float, o.center), float(o.radius)]
    return {"sphere_obstacles": flat, "obstacle_names": [o.name for o in objects]}


def filter_values(ctx: ScenarioContext, enabled: bool) -> dict[str, Any]:
    """The ``cbf_safety_filter`` parameters of the egg scenario."""
    p = dict(ctx.get("params", {}) or {})
    geometry, objects, _ = egg_protection(ctx)
    if geometry is None:
        safety_distance, robot, clearance = float(p.get("safety_distance", 0.05)), "tcp", 0.0
    elif geometry.is_tcp_sphere:
        safety_distance, robot, clearance = geometry.tcp_radius + geometry.clearance, "tcp", 0.0
    else:
        safety_distance, robot, clearance = float(p.get("safety_distance", 0.05)), "hand", geometry.clearance
    tank = tank_parameters(p)
    for key in ("alpha_fraction", "coriolis_bound"):  # the node sets T(0), floor and ceiling only
        if getattr(tank, key) != getattr(TankParameters(), key):
            raise ValueError(
                f"params.tank.{key}: the cbf_safety_filter node uses {getattr(TankParameters(), key)}"
            )
    return {
        "enabled": bool(enabled),
        "mode": "cartesian",
        "dof": int(p.get("dof", 6)),
        "gamma": float(p.get("gamma", 1.0)),
        "exponent": int(p.get("exponent", 3)),
        "safety_distance": safety_distance,
        "braking_acceleration": float(p.get("braking_acceleration", 10.0)),
        "protected_geometry": robot,
        "protection_clearance": float(clearance),
        "stiffness": [float(v) for v in p.get("stiffness", [250.0] * 3 + [10.0] * 3)],
        "damping": [float(v) for v in p.get("damping") or []],
        "tank_initial_energy": tank.initial_energy,
        "tank_floor": tank.floor,
        "tank_ceiling": tank.ceiling,
        "solver": str(p.get("solver", "proxsuite")),
        **_obstacle_values(objects),
    }


def bench_tap(
    record: list[RecordedProblem] | None = None,
    trace: list[CartesianFilterInputs] | None = None,
    reference: bool = False,
) -> Callable[[Any], None]:
    """The benches' tap on the Cartesian filter (:func:`~pandahrc.experiments.safety.metrics.bench_tap`);
    ``reference`` puts :class:`pandahrc.safety.reference.ReferenceCartesianFilter` in its place."""

    def oracle(flt: Any, rec: list[RecordedProblem] | None) -> Any:
        return ReferenceCartesianFilter(papers_parameters(flt.params), record=rec)

    return metrics_tap("cartesian", record, trace, oracle if reference else None)


def egg_trial(
    ctx: ScenarioContext,
    filter_enabled: bool,
    via: str | None = None,
    tap: Callable[[Any], None] | None = None,
) -> dict[str, Any]:
    """One run of the egg scenario ``via`` nodes or direct (default ``ctx.via``); its metrics (no
    ``baseline_*`` keys) and under ``_digest`` the hardware's digest of the joint-state stream.

    ``tap(stage)``, when given, sees the filter's stage before the first state (a bench that
    records its QPs, traces its inputs or swaps in the reference filter: :func:`bench_tap`).
    """
    p = dict(ctx.get("params", {}) or {})
    duration = float(ctx.get("duration", 6.0))
    q0 = np.asarray((ctx.get("plant") or {})["q0"], dtype=float)
    K = [float(v) for v in p.get("stiffness", [250.0] * 3 + [10.0] * 3)]
    impedance = {"stiffness": K, "nullspace_stiffness": 0.0}
    if p.get("damping"):
        impedance["damping"] = [float(v) for v in p["damping"]]
    values = filter_values(ctx, filter_enabled)
    geometry, objects, bodies = egg_protection(ctx)
    fparams = cartesian_parameters(values)
    model = RobotModel()
    truth = ProtectionMonitor(geometry, objects, fparams.barrier, model, bodies=bodies)
    n = fparams.dof
    person = GuidingOperator(dict(p.get("operator") or {}), ctx.seed, objects[0].center)
    p0, R0 = RobotModel().ee_pose(q0)
    times, poses = reference_path(p0, quat_from_matrix(R0), dict(p.get("trajectory") or {}), duration)

    def observe(s: Any) -> None:
        dyn = model.compute(s.q, s.dq)
        truth.step(s.q, s.dq, dyn.position, (dyn.J[:, :n] @ s.dq[:n])[:3], s.gt_contact_bodies)

    done = run_filtered(ctx, impedance, values, q0, (times, poses), observe, via, tap, person=person)
    run, stage, filter_tap = done.run, done.filter, done.tap
    metrics: dict[str, Any] = {"filter_enabled": filter_enabled, **truth.metrics()}
    metrics["max_operator_force"] = person.max_force
    metrics["robot_mode"] = run.robot_mode
    metrics["_digest"] = run.digest
    if filter_enabled:
        outs = filter_tap.cartesian
        metrics.update(
            {
                "constraint_active_time": sum(o.active for o in outs) * 1e-3,
                "max_stiffness_deviation": float(max(np.max(np.abs(o.stiffness - K)) for o in outs)),
                "max_damping_deviation": float(
                    max(np.max(np.abs(o.damping - fparams.damping_vector())) for o in outs)
                ),
                "damping_raised_steps": sum(
                    int(o.variation.damping_raised) for o in outs if o.variation is not None
                ),
                "tank_short_steps": sum(int(o.variation.tank_short) for o in outs if o.variation is not None),
                "min_tank_energy": float(min(o.tank_energy for o in outs)),
                "tank_floor": fparams.tank.floor,
                "fallback_count": stage.fallback_count,
                "qp_solves": stage.cartesian.qp.solves,
            }
        )
        metrics.update(stats([o.solve_time for o in outs], "solve_time"))
        metrics.update(stats([o.solve_cpu_time for o in outs], "solve_cpu_time"))
        metrics.update(stats([o.solve_time for o in outs if o.active], "active_solve_time"))
    return metrics


def cartesian_parameters(values: dict[str, Any]) -> CartesianFilterParameters:
    """The Cartesian filter's parameters the node builds from ``values`` (checked as it checks them)."""
    from pandahrc.experiments.closed_loop import checked_values
    from pandahrc.stages.cbf_safety_filter import filter_parameters

    return filter_parameters(checked_values(FILTER, values))[0]


def cbf_egg_guidance(ctx: ScenarioContext) -> ScenarioOutcome:
    p = ctx.get("params", {}) or {}
    enabled = bool(p.get("filter_enabled", True))
    metrics = egg_trial(ctx, enabled)
    digest = metrics.pop("_digest")
    if enabled and bool(p.get("compare_baseline", True)):
        base = egg_trial(ctx, False)
        metrics["baseline_digest"] = base.pop("_digest")
        metrics.update({f"baseline_{k}": v for k, v in base.items() if k != "filter_enabled"})
    return ScenarioOutcome(
        metrics=metrics,
        sim_duration=float(ctx.get("duration", 6.0)) * (2 if "baseline_min_h" in metrics else 1),
        digest=digest,
    )


cbf_egg_guidance.runs_via = True  # type: ignore[attr-defined]
