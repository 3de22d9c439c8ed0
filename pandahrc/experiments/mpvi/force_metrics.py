"""Eq. 78 of Paper VI: the error of the human-force prediction over the horizon, per lead.

Evaluated offline on a run's recorded force-estimate stream (the law ran one predictor; the
others see the same stream): zero, constant and linear (Eq. 76 with the slope of Eq. 77) and the
``jerk`` reading of Eq. 77 (the slope of the Cartesian acceleration times the effective TCP mass).
"""

from __future__ import annotations

import numpy as np

from pandahrc.experiments.mpvi.run import MpviRun
from pandahrc.mpvi.force_prediction import ForcePredictor
from pandahrc.mpvi.parameters import MpviParameters


def force_prediction_mae(
    t: np.ndarray,
    current: np.ndarray,
    slope: np.ndarray,
    actual: np.ndarray,
    step: float,
    horizon: int,
    window: np.ndarray | None = None,
    slope_gain: float = 1.0,
    axis: int | None = None,
) -> dict[str, list[float]]:
    """Eq. 78 per lead ``j T_s`` (j = 1..h) for the zero / constant / linear models [N].

    ``F_hat(t_k + j T | t_k) = F_k + c r_k j T`` (Eq. 76 with ``r_k`` proportional to the fitted slope,
    Eq. 77: ``c = slope_gain``; ``r_k = 0`` constant, ``F_hat = 0`` zero);
    the mean runs over every ``k`` whose target sample ``k + j T f`` exists (and, with ``window``,
    whose prediction time ``t_k`` is in the window). The error of one prediction is the Euclidean
    norm of the force error, or with ``axis`` the absolute error of that component (Fig. 9: z).
    """
    dt = float(t[1] - t[0])
    out: dict[str, list[float]] = {"zero": [], "constant": [], "linear": []}

    def err(e: np.ndarray) -> float:
        return float(np.mean(np.linalg.norm(e, axis=1) if axis is None else np.abs(e[:, axis])))

    for j in range(1, horizon + 1):
        lag = int(round(j * step / dt))
        if lag >= t.size:
            break
        target = actual[lag:]
        now, r = current[:-lag], slope[:-lag]
        if window is not None:
            keep = window[:-lag]
            target, now, r = target[keep], now[keep], r[keep]
            if target.shape[0] == 0:
                break
        out["zero"].append(err(target))
        out["constant"].append(err(target - now))
        out["linear"].append(err(target - (now + r * (slope_gain * j * step))))
    return out


SLOPE_GAINS = (1.0, 0.5, 0.25)  # proportionality factors of Eq. 77 reported for the linear model


def linear_mae_by_gain(
    t: np.ndarray, current: np.ndarray, slope: np.ndarray, actual: np.ndarray, step: float, horizon: int
) -> dict[str, float]:
    """Mean over the horizon of Eq. 78 for the linear model with ``r_k = c x`` the fitted slope, per ``c``.

    Eq. 77 only says ``r_k`` is *proportional* to the least-squares slope; the paper gives no factor.
    """
    return {
        f"{c:g}": float(
            np.mean(force_prediction_mae(t, current, slope, actual, step, horizon, None, c)["linear"])
        )
        for c in SLOPE_GAINS
    }


def predictor_slopes(run: MpviRun, samples: int, sample_period: float, model: str = "linear") -> np.ndarray:
    """``r_k`` along a run of the ``linear`` model (Eq. 77 on the force estimate) or of the ``jerk``
    reading (Eq. 77 on the Cartesian acceleration times the effective TCP mass; needs a run with
    ``record_motion``: the acceleration is the backward difference of the measured velocity)."""
    predictor = ForcePredictor(model, samples, sample_period)
    slopes = np.zeros_like(run.force_estimate)
    acc = mass = None
    if model == "jerk":
        if run.velocity is None or run.mass is None:
            raise ValueError("the jerk model needs a run recorded with record_motion=True")
        dt = float(run.t[1] - run.t[0])
        acc, mass = np.diff(run.velocity, axis=0, prepend=run.velocity[:1]) / dt, run.mass
    for k in range(run.t.size):
        predictor.update(
            float(run.t[k]),
            run.force_estimate[k],
            None if acc is None else acc[k],
            None if mass is None else mass[k],
        )
        slopes[k] = predictor.slope
    return slopes


def slopes_of_models(run: MpviRun, params: MpviParameters) -> dict[str, np.ndarray]:
    """:func:`predictor_slopes` of the ``linear`` and ``jerk`` models with the law's sampling."""
    return {
        model: predictor_slopes(run, params.slope_samples, params.slope_sample_period, model)
        for model in ("linear", "jerk")
    }


def prediction_report(
    run: MpviRun,
    slopes: dict[str, np.ndarray],
    step: float,
    horizon: int,
    window: np.ndarray | None,
    axis: int | None,
    actual: np.ndarray | None = None,
) -> dict[str, list[float]]:
    """Eq. 78 per lead for zero, constant and every slope model (``linear``, ``jerk``, ...)."""
    target = run.force_estimate if actual is None else actual
    out: dict[str, list[float]] = {}
    for name, r in slopes.items():
        mae = force_prediction_mae(run.t, run.force_estimate, r, target, step, horizon, window, axis=axis)
        out.setdefault("zero", mae["zero"])
        out.setdefault("constant", mae["constant"])
        out[name] = mae["linear"]
    return out


def better(a: list[float], b: list[float]) -> list[int]:
    """Leads j (1-based) where ``a`` has the lower MAE than ``b``."""
    return [j + 1 for j, (x, y) in enumerate(zip(a, b, strict=True)) if x < y]


def lead_means(per_step: dict[str, list[float]]) -> dict[str, float]:
    return {m: float(np.mean(v)) for m, v in per_step.items()}
