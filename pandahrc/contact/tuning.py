"""Threshold tuning on a tuning split (Paper II Sec. 4: 28 collisions + 28 cooperations, one operator).

The paper fixes N and the band and tunes ``F_th`` (all contacts detected, no false positive)
and ``gamma`` ("chosen conservatively high, since it is preferred to misclassify human
cooperation events than accidental collisions"). Here a grid search over the recorded tuning
episodes keeps the grid points that are best lexicographically in (no false detection in free
motion, accuracy, specificity) and picks among them the one deepest inside that optimal set (the
largest Chebyshev distance, in grid steps, to a grid point outside it; beyond the grid counts as
outside): with 28 + 28 events the optimum is usually a plateau, and its edge is the choice least
likely to generalise. Remaining ties go to the more collision-favouring classifier threshold
(larger ``gamma``; smaller ``stop_rate`` in robust mode), then the larger ``F_th``. Only
replays: the spectra do not depend on the tuned values.

The grid's second axis is the classifier threshold that decides most labels: ``gamma`` (Eq. 6) in
paper mode; in robust mode ``stop_rate`` (the stop test, :mod:`pandahrc.contact.evidence`), with
``cos_collision`` and the re-arm thresholds kept at the scenario's values (on development
campaigns the angle test changed no label once the stop test was there).
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import numpy as np

from pandahrc.contact.episode import EpisodeRecord
from pandahrc.contact.evaluation import replay, score_episode, summarize
from pandahrc.contact.parameters import ContactParameters

F_TH_GRID = (0.04, 0.06, 0.08, 0.1, 0.14, 0.2, 0.28, 0.4, 0.57, 0.85, 1.2)
GAMMA_GRID = (1.5, 2.0, 2.5, 3.0, 4.0, 5.0, 6.2, 8.0, 10.0, 13.0, 16.0, 20.0, 30.0)
STOP_GRID = (3.0, 5.0, 7.0, 10.0, 14.0, 20.0, 28.0, 40.0)


def evaluate(
    records: Sequence[EpisodeRecord],
    spectra: Sequence[np.ndarray],
    params: ContactParameters,
    indices: Sequence[int] | None = None,
) -> dict[str, Any]:
    """:func:`summarize` of ``params`` over the records (optionally a subset by index)."""
    chosen = range(len(records)) if indices is None else indices
    scores = [score_episode(i, records[i], replay(records[i], params, spectra[i])) for i in chosen]
    return summarize(scores)


def tune(
    records: Sequence[EpisodeRecord],
    spectra: Sequence[np.ndarray],
    base: ContactParameters,
    indices: Sequence[int],
) -> tuple[ContactParameters, list[dict[str, Any]]]:
    """Best parameters for ``base.mode`` on the tuning episodes ``indices``, and the whole grid."""
    robust = base.mode == "robust"
    second = STOP_GRID if robust else GAMMA_GRID
    name = "stop_rate" if robust else "gamma"
    table: list[dict[str, Any]] = []
    keys: dict[tuple[int, int], tuple[float, ...]] = {}
    for i, f_th in enumerate(F_TH_GRID):
        for j, value in enumerate(second):
            params = base.with_values(F_th=f_th, **{name: value}).checked()
            m = evaluate(records, spectra, params, indices)
            table.append({"F_th": f_th, name: value, "accuracy": m["accuracy"],
                          "specificity": m["specificity"], "sensitivity": m["sensitivity"],
                          "false_detections": m["false_detections"]})
            keys[(i, j)] = (-float(m["false_detections"]), m["accuracy"] or 0.0, m["specificity"] or 0.0)
    best_key = max(keys.values())
    optimal = {cell for cell, key in keys.items() if key == best_key}
    outside = [(i, j) for i in range(-1, len(F_TH_GRID) + 1) for j in range(-1, len(second) + 1)
               if (i, j) not in optimal]

    def rank(cell: tuple[int, int]) -> tuple[float, ...]:
        margin = min(max(abs(cell[0] - o[0]), abs(cell[1] - o[1])) for o in outside)
        bias = -cell[1] if robust else cell[1]
        return (margin, bias, cell[0])

    i, j = max(optimal, key=rank)
    best = base.with_values(F_th=F_TH_GRID[i], **{name: second[j]}).checked()
    return best, table
