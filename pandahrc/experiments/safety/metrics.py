"""What the safety experiments measure of a run: the filter's outputs per cycle and their statistics."""

from __future__ import annotations

import copy
from collections.abc import Callable
from typing import Any

import numpy as np

from pandahrc.experiments.closed_loop import StageTap


def stats(values: list[float], prefix: str) -> dict[str, float | None]:
    """``{prefix}_median``, ``_p99`` and ``_max`` of ``values`` (None for none)."""
    arr = np.asarray(values, dtype=float)
    if not arr.size:
        return {f"{prefix}_median": None, f"{prefix}_p99": None, f"{prefix}_max": None}
    return {
        f"{prefix}_median": float(np.median(arr)),
        f"{prefix}_p99": float(np.percentile(arr, 99)),
        f"{prefix}_max": float(arr.max()),
    }


class FilterTap(StageTap):
    """Keeps every cycle's filter outputs of the filter stage."""

    def __init__(self) -> None:
        super().__init__()
        self.cartesian: list[Any] = []
        self.nullspace: list[Any] = []

    def keep(self, inputs: Any, out: Any) -> None:
        if out.cartesian is not None:
            self.cartesian.append(out.cartesian)
        if out.nullspace is not None:
            self.nullspace.append(out.nullspace)


def bench_tap(
    part: str,
    record: list[Any] | None = None,
    trace: list[Any] | None = None,
    reference: Callable[[Any, list[Any] | None], Any] | None = None,
) -> Callable[[Any], None]:
    """A tap on the filter stage's ``part`` (``cartesian`` or ``nullspace``) for the benches:
    ``record`` receives every QP it solves, ``trace`` a copy of its inputs every cycle (replayed
    by ``pandahrc bench cbf-step``), ``reference(filter, record)`` builds the plain oracle
    implementation put in the filter's place."""

    def tap(stage: Any) -> None:
        flt = getattr(stage, part)
        if reference is not None:
            flt = reference(flt, record)
            setattr(stage, part, flt)
        elif record is not None:
            flt.qp.record = record
        if trace is not None:
            compute = flt.compute

            def traced(inputs: Any) -> Any:
                trace.append(copy.deepcopy(inputs))
                return compute(inputs)

            flt.compute = traced

    return tap
