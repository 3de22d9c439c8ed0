"""The safety filter's stage without ROS: pass-through bit for bit, one row per obstacle when
filtering, refusal of a bad combination with nothing changed, obstacles moved with stamps."""

from __future__ import annotations

import numpy as np
import pytest

from pandahrc.experiments.closed_loop import checked_values
from pandahrc.model.limits import Q_READY
from pandahrc.stages.cbf_safety_filter import STATE_LABELS, SafetyFilterInput, SafetyFilterStage

TAU = np.array([0.5, -1.0, 0.25, 2.0, -0.5, 0.125, 0.0])


def _stage(**given: object) -> SafetyFilterStage:
    return SafetyFilterStage(checked_values("cbf_safety_filter", given))


def _input(stage_ns: int = 0, q: np.ndarray | None = Q_READY) -> SafetyFilterInput:
    dq = None if q is None else np.zeros(7)
    return SafetyFilterInput(stage_ns, TAU.copy(), q, dq, np.zeros(7))


def test_without_obstacles_or_disabled_the_nominal_passes_unchanged() -> None:
    stage = _stage()
    assert not stage.needs_state
    out = stage.step(_input(q=None))
    assert out.tau.tobytes() == TAU.tobytes() and not out.filtered and out.qp_status == "inactive"
    assert len(out.state) == len(STATE_LABELS) and out.state[0] == np.inf
    off = _stage(enabled=False, sphere_obstacles=[0.4, 0.0, 0.5, 0.05])
    out = off.step(_input(q=None))
    assert out.tau.tobytes() == TAU.tobytes() and out.qp_status == "disabled"
    assert off.pass_through == 1 and off.filtered == 0


def test_a_far_obstacle_gives_its_row_and_leaves_the_nominal() -> None:
    stage = _stage(sphere_obstacles=[2.0, 2.0, 2.0, 0.05], obstacle_names=["far"])
    assert stage.needs_state
    with pytest.raises(ValueError, match="joint state"):
        stage.step(_input(q=None))
    out = stage.step(_input())
    assert out.tau.tobytes() == TAU.tobytes() and not out.filtered and out.h_min > 0.0
    assert len(out.state) == len(STATE_LABELS) + 1 and out.state[0] == out.h_min
    hand = _stage(sphere_obstacles=[2.0, 2.0, 2.0, 0.05], protected_geometry="hand")
    assert len(hand.step(_input()).state) == len(STATE_LABELS) + 3  # hand and both fingers
    peg = [0.0, 0.0, 0.0734, 0.0, 0.0, 0.1534, 0.01]
    held = _stage(sphere_obstacles=[2.0, 2.0, 2.0, 0.05], protected_geometry="hand", protected_tool=peg)
    assert len(held.step(_input()).state) == len(STATE_LABELS) + 4  # and the held tool
    with pytest.raises(ValueError, match="needs protected_geometry hand"):
        _stage(sphere_obstacles=[2.0, 2.0, 2.0, 0.05], protected_tool=peg)


def test_a_refused_combination_changes_nothing_and_obstacles_move_with_stamps() -> None:
    stage = _stage(sphere_obstacles=[2.0, 2.0, 2.0, 0.05], obstacle_names=["ball"])
    before = stage.cartesian
    with pytest.raises(ValueError):
        stage.configure({"tank_floor": 3.0, "tank_initial_energy": 2.0})  # T(0) below the floor
    assert stage.cartesian is before and stage.values["tank_floor"] == 0.1
    stage.move_obstacle("ball", np.array([2.0, 2.0, 2.0]), 1_000_000)
    stage.move_obstacle("ball", np.array([2.0, 2.001, 2.0]), 2_000_000)
    (ball,) = stage.tracker.snapshot()
    assert ball.velocity[1] > 0.0 and ball.velocity[0] == 0.0
    assert not ball.acceleration.any()  # one velocity sample: no acceleration yet
    stage.move_obstacle("ball", np.array([2.0, 2.003, 2.0]), 3_000_000)  # 1 m/s, then 2 m/s
    (ball,) = stage.tracker.snapshot()
    assert ball.acceleration[1] == pytest.approx(0.2 * 1000.0) and ball.acceleration[0] == 0.0
    with pytest.raises(KeyError):
        stage.move_obstacle("cup", np.zeros(3), 3_000_000)


def test_solver_selects_both_filters_qps_and_a_stage_on_daqp_filters_as_on_proxsuite() -> None:
    """``solver`` reaches both filters' parameters; near an obstacle both stages give the same
    command (du within 1e-8 N through J^T: 1e-7 Nm) and the same status; a bad name is refused."""
    from pandahrc.model.dynamics import RobotModel
    from pandahrc.safety.qp_solver import DaqpQP, WarmStartedQP

    p = RobotModel().compute(Q_READY, np.zeros(7)).position
    obstacle = [*map(float, p + [0.0, 0.0, -0.06]), 0.0]  # under the hand, inside D_s
    stages = {s: _stage(mode="both", sphere_obstacles=obstacle, solver=s) for s in ("proxsuite", "daqp")}
    assert isinstance(stages["daqp"].cartesian.qp, DaqpQP) and isinstance(stages["daqp"].nullspace.qp, DaqpQP)
    assert isinstance(stages["proxsuite"].cartesian.qp, WarmStartedQP)
    assert stages["daqp"].cartesian.params.solver == stages["daqp"].nullspace.params.solver == "daqp"
    push = SafetyFilterInput(
        0, np.array([0.0, 3.0, 0.0, -3.0, 0.0, 1.0, 0.0]), Q_READY, np.zeros(7), np.zeros(7)
    )
    a, b = (s.step(push) for s in stages.values())
    assert (
        a.filtered and a.active and (a.active, a.fallback, a.qp_status) == (b.active, b.fallback, b.qp_status)
    )
    np.testing.assert_allclose(b.tau, a.tau, rtol=0.0, atol=1e-7)
    stage = stages["daqp"]
    before = stage.cartesian
    with pytest.raises(ValueError, match=r"solver must be one of \['proxsuite', 'daqp'\], got 'osqp'"):
        stage.configure({"solver": "osqp"})
    assert stage.cartesian is before and stage.values["solver"] == "daqp"
    stage.configure({"solver": "proxsuite"})
    assert isinstance(stage.cartesian.qp, WarmStartedQP) and isinstance(stage.nullspace.qp, WarmStartedQP)
