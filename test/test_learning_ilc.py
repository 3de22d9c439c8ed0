"""Linear ILC baseline (Paper III Eqs. 35-38): model, ZOH, mirrored-zero inverse, filters, Eq. 38."""

from __future__ import annotations

import numpy as np
import pytest

from pandahrc.learning.linear_ilc import (
    IlcFilters,
    LinearIlc,
    SecondOrderModel,
    convergence_criterion,
    fit_second_order,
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
