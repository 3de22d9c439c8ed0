"""The regenerated results table: rows from JSON summaries, headline selection, refusals."""

from __future__ import annotations

import json
from pathlib import Path

from pandahrc.report.scenario_table import flatten, headline, main, row


def test_flatten_joins_nested_keys_and_keeps_lists() -> None:
    assert flatten({"a": {"b": 1, "c": [1, 2]}, "d": 2.5}) == {"a.b": 1, "a.c": [1, 2], "d": 2.5}


def test_a_declared_headline_picks_its_paths_in_order_and_skips_missing_ones() -> None:
    metrics = {"CL": {"mean": 0.1}, "OL": {"mean": 0.2}, "CL-NS": {"mean": 0.3}}
    assert headline("stiction_cl_ol", metrics) == [("CL-NS.mean", 0.3), ("CL.mean", 0.1), ("OL.mean", 0.2)]


def test_without_a_headline_the_first_scalars_are_shown_but_not_flags_or_text() -> None:
    metrics = {"ok": True, "name": "x", "a": 1, "b": {"c": 2.0}, "d": 3, "e": 4, "f": 5}
    assert headline("not_declared", metrics) == [("a", 1), ("b.c", 2.0), ("d", 3), ("e", 4)]


def test_a_row_shows_via_times_digest_and_numbers() -> None:
    summary = {
        "scenario": "impedance_push",
        "via": "nodes",
        "sim_duration": 5.0,
        "wall_time": 2.25,
        "digest": "0123456789abcdef",
        "metrics": {"final_position_error": 0.00074, "wrench_rms_error": float("nan")},
    }
    assert row(summary) == (
        "| `impedance_push` | nodes | 5 | 2.25 | `0123456789ab` | "
        "`final_position_error` 0.00074; `wrench_rms_error` NaN |"
    )


def test_from_json_rebuilds_the_table_and_refuses_a_missing_summary(tmp_path: Path, capsys) -> None:
    (tmp_path / "impedance_push.json").write_text(
        json.dumps({"scenario": "impedance_push", "via": "direct", "metrics": {"final_position_error": 1e-3}})
    )
    out = tmp_path / "table.md"
    assert main(["--from-json", str(tmp_path), "--only", "impedance_push", "--out", str(out)]) == 0
    text = out.read_text()
    assert "| `impedance_push` | direct | — | — | — | `final_position_error` 0.001 |" in text
    assert main(["--from-json", str(tmp_path), "--only", "cbf_head_nullspace", "--out", str(out)]) == 2
    assert capsys.readouterr().err.strip() == f"error: no summary for cbf_head_nullspace in {tmp_path}"
