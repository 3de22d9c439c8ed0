"""Linear ILC baseline (Paper III Eqs. 35-38): model, ZOH, mirrored-zero inverse, filters, Eq. 38."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from pandahrc.learning.linear_ilc import (
    IlcFilters,
    LinearIlc,
    SecondOrderModel,
    convergence_criterion,
    fit_second_order,
    impedance_model,
    variance_accounted_for,
)

PAPER_TRANSLATION = SecondOrderModel(3.78, 0.64)
PAPER_ROTATION = SecondOrderModel(2.58, 1.44)
H = 1e-3


@pytest.mark.parametrize("model", [PAPER_TRANSLATION, PAPER_ROTATION])
def test_zoh_discretisation_poles_and_dc_gain(model: SecondOrderModel) -> None:
    B, A = model.discretize(H)
    w, d = model.omega_n, model.delta
    s_poles = np.roots([1.0, 2 * d * w, w * w])
    np.testing.assert_allclose(np.sort_complex(np.roots(A)), np.sort_complex(np.exp(s_poles * H)), rtol=1e-9)
    assert np.sum(B) / np.sum(A) == pytest.approx(1.0, rel=1e-9)  # G(1) = G_c(0) = 1
    assert len(B) == 2  # relative degree 1 after ZOH: one sampling zero


@pytest.mark.parametrize("model", [PAPER_TRANSLATION, PAPER_ROTATION])
def test_sampling_zero_is_mirrored_not_inverted(model: SecondOrderModel) -> None:
    f = IlcFilters(model)
    assert f.mirrored_zeros.size == 1 and -1.0 < f.mirrored_zeros[0] < -0.99  # the ZOH zero near z = -1
    w = np.linspace(1e-4, np.pi, 2000)
    z = np.exp(1j * w)
    p = f.G(z) * f.G_inverse(z)
    assert np.max(np.abs(p.imag)) < 1e-9  # zero phase
    assert np.all(p.real >= -1e-12) and np.all(p.real <= 1.0 + 1e-9)
    assert p.real[0] == pytest.approx(1.0, abs=1e-6)  # exact inverse at DC
    a = f.mirrored_zeros[0]
    np.testing.assert_allclose(p.real, np.abs(z - a) ** 2 / (1 - a) ** 2, rtol=1e-7)
    # a plain inverse would have a pole at a (ringing at Nyquist); this one stays bounded there
    assert np.abs(f.G_inverse(np.array([-1.0 + 0j])))[0] < 1e6


@pytest.mark.parametrize("model", [PAPER_TRANSLATION, PAPER_ROTATION])
def test_eq38_holds_for_the_paper_models(model: SecondOrderModel) -> None:
    f = IlcFilters(model, q_cutoff_hz=50.0, h_cutoff_hz=1.0)
    crit = convergence_criterion(f)
    w = np.linspace(1e-6, np.pi, 4096)
    z = np.exp(1j * w)
    ratio = np.abs(1.0 - f.G(z) * f.L(z)) * np.abs(f.Q(z))
    assert crit.holds and crit.worst_ratio == pytest.approx(ratio.max(), rel=1e-12)
    assert crit.worst_ratio < 1.0
    # 1 - G L = 1 - P (1 - H) with P = G G~^-1 in [0, 1]: never above 1
    assert crit.sup_one_minus_gl <= 1.0 + 1e-9


def test_eq38_fails_when_the_model_is_far_off() -> None:
    f = IlcFilters(PAPER_TRANSLATION)
    slow = SecondOrderModel(0.8, 0.3)  # the DOF is much slower and lightly damped
    assert convergence_criterion(f, plant=PAPER_TRANSLATION).holds
    assert not convergence_criterion(f, plant=slow).holds


def test_filters_time_domain_match_frequency_response() -> None:
    f = IlcFilters(PAPER_TRANSLATION)
    n = 20000
    t = np.arange(n) * H
    for hz in (0.5, 2.0, 20.0):
        w = 2 * np.pi * hz
        x = np.sin(w * t)
        zc = np.exp(1j * w * H)
        y = f.apply_L(x)
        L = f.L(np.array([zc]))[0]
        mid = slice(6000, 14000)
        expected = np.abs(L) * np.sin(w * t[mid] + np.angle(L))
        np.testing.assert_allclose(y[mid], expected, atol=1e-6 * np.abs(L))
        yq = f.apply_Q(x)
        np.testing.assert_allclose(yq[mid], f.Q(np.array([zc]))[0].real * x[mid], atol=1e-6)  # zero phase


def test_fit_recovers_second_order_parameters() -> None:
    n = 6000
    t = np.arange(n) * H
    s = np.clip((t - 0.5) / 2.0, 0, 1)
    u = np.column_stack([0.2 * (10 * s**3 - 15 * s**4 + 6 * s**5), -0.1 * np.sin(2 * np.pi * 0.4 * t)])
    for truth in (PAPER_TRANSLATION, PAPER_ROTATION):
        y = np.column_stack([truth.response(u[:, j]) for j in range(2)]) + 0.3
        fit = fit_second_order(u, y)
        assert fit.omega_n == pytest.approx(truth.omega_n, rel=1e-4)
        assert fit.delta == pytest.approx(truth.delta, rel=1e-4)


def test_impedance_model_is_eq9_of_one_dof() -> None:
    m = impedance_model(150.0, 50.0, 10.5)  # Paper III translation: K, D and a 10.5 kg Cartesian mass
    assert m.omega_n == pytest.approx(3.78, abs=0.005)  # the paper's identified 3.78 rad/s ...
    assert m.delta == pytest.approx(0.64, abs=0.011)  # ... and 0.64
    assert 10.5 * m.omega_n**2 == pytest.approx(150.0)
    assert 2 * m.delta * m.omega_n * 10.5 == pytest.approx(50.0)
    with pytest.raises(ValueError):
        impedance_model(150.0, 50.0, 0.0)


def test_variance_accounted_for_tells_identified_from_unidentified() -> None:
    n = 6000
    t = np.arange(n) * H
    s = np.clip((t - 0.5) / 2.0, 0, 1)
    u = 0.2 * (10 * s**3 - 15 * s**4 + 6 * s**5)
    y = PAPER_TRANSLATION.response(u) + 0.1
    assert variance_accounted_for(PAPER_TRANSLATION, u, y) == pytest.approx(1.0, abs=1e-12)
    assert variance_accounted_for(PAPER_ROTATION, u, y) < 0.99  # another model explains less
    # an output moved by something else (here: a different input) is not explained by its own input
    other = PAPER_TRANSLATION.response(0.2 * np.sin(2 * np.pi * 0.3 * t))
    assert variance_accounted_for(PAPER_TRANSLATION, 0.01 * u, other) < 0.5


def test_ilc_iterations_reduce_the_error_on_its_own_model() -> None:
    n = 5000
    t = np.arange(n) * H
    s = np.clip((t - 0.3) / 1.5, 0, 1)
    y_R = 0.1 * (10 * s**3 - 15 * s**4 + 6 * s**5)
    filters = [IlcFilters(PAPER_TRANSLATION)] * 3 + [IlcFilters(PAPER_ROTATION)] * 3
    ilc = LinearIlc(filters)
    u = np.tile(y_R[:, None], (1, 6))
    norms = []
    for _ in range(4):
        y = np.column_stack([filters[j].model.response(u[:, j]) + u[0, j] for j in range(6)])
        e = np.tile(y_R[:, None], (1, 6)) - y
        norms.append(np.linalg.norm(e, axis=0))
        u = ilc.update(u, e)
    norms_arr = np.array(norms)
    assert np.all(np.diff(norms_arr, axis=0) < 0)
    assert np.all(norms_arr[-1] < 0.2 * norms_arr[0])


def test_realised_stiffness_is_what_the_impedance_law_exerts() -> None:
    from pandahrc.control.cartesian_impedance import CartesianImpedance, ImpedanceGains, ImpedanceInputs
    from pandahrc.control.orientation import quat_from_matrix
    from pandahrc.experiments.learning.campaign import realised_stiffness
    from pandahrc.learning.pose_trajectory import rotation_exp
    from pandahrc.model.dynamics import RobotModel

    K = np.array([150.0] * 3 + [15.0] * 3)
    model = RobotModel()
    q = np.array([0.0, -0.7854, 0.0, -2.3562, 0.0, 1.5708, 1.5708])
    dyn = model.compute(q, np.zeros(7))
    law = CartesianImpedance(ImpedanceGains(stiffness=K, damping=np.array([50.0] * 3 + [10.0] * 3)))
    angle, axis = 2e-3, np.array([0.0, 0.6, 0.8])
    q_d = quat_from_matrix(rotation_exp(angle * axis) @ dyn.rotation)
    dp = np.array([1e-3, -2e-3, 0.5e-3])
    law.reset(ImpedanceInputs(q, np.zeros(7), dyn, dyn.position + dp, q_d))
    out = law.compute(ImpedanceInputs(q, np.zeros(7), dyn, dyn.position + dp, q_d))
    k = realised_stiffness(K)
    np.testing.assert_allclose(out.force[:3], k[:3] * dp, rtol=1e-9)
    np.testing.assert_allclose(out.force[3:], k[3:] * angle * axis, rtol=1e-3, atol=1e-9)  # small-angle
    assert k[3] == pytest.approx(7.5, rel=1e-6)  # the quaternion vector part: K / 2 per radian


def test_task_ilc_model_sources_are_validated(tmp_path: Path) -> None:
    from pandahrc.experiments.learning.tasks import TaskError, load_task

    opts = load_task("peg_in_hole").ilc_options
    assert opts["models"] == {"translation": "fit", "rotation": "impedance"}
    bad = tmp_path / "bad.yaml"
    bad.write_text("extends: peg_in_hole\nilc: {models: {rotation: guess}}\n")
    with pytest.raises(TaskError, match="ilc.models"):
        load_task(bad)
