"""bench loop's suite: alternating plain / recorded pairs of the teach_session chain, medians."""

from __future__ import annotations

import statistics
from typing import Any

import pytest

from pandahrc.bench.loop import suite


@pytest.mark.usefixtures("ros")
def test_the_suite_alternates_its_pairs_and_reports_their_medians(monkeypatch: pytest.MonkeyPatch) -> None:
    import pandahrc.scenarios.chain as chain

    order: list[bool] = []
    run_chain = chain.run_chain

    def spy(ctx: Any, *args: Any, **kwargs: Any) -> Any:
        order.append(ctx.record is not None)
        return run_chain(ctx, *args, **kwargs)

    monkeypatch.setattr(chain, "run_chain", spy)
    out = suite(0.3, rounds=3)
    assert order == [False, True] * 3  # plain, recorded, plain, recorded, ...
    rounds = out["rounds"]
    assert len(rounds) == 3
    for label in ("plain", "recorded"):
        for key in ("real_time_factor", "wall_time"):
            assert out[label][key] == statistics.median(r[label][key] for r in rounds)
    extras = [r["recorded"]["wall_time"] / r["plain"]["wall_time"] - 1.0 for r in rounds]
    assert [r["recording_extra_wall_time"] for r in rounds] == extras
    assert out["recording_extra_wall_time"] == statistics.median(extras)
    assert out["same_digest"] and out["plain"]["digest"] == out["recorded"]["digest"]
    assert out["recorded"]["messages_recorded"] > 18 * 300  # every 1 kHz topic, 0.3 s
