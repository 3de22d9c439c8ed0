"""The node-graph figure: real node types, and a PNG is written."""

from __future__ import annotations

from pathlib import Path

from pandahrc.nodes.registry import NODE_TYPES
from pandahrc.report.node_graphs import GRAPHS, draw

EXPERIMENT_INPUTS = {"scripted_wrench", "experiment_person", "experiment_obstacle", "contact_episode_inputs"}


def test_every_box_is_a_node_type_or_an_experiment_input() -> None:
    for graph in GRAPHS:
        for name in graph.nodes:
            assert name in NODE_TYPES or name in EXPERIMENT_INPUTS, name
        for src, dst, topic in graph.edges:
            assert src in graph.nodes and dst in graph.nodes and topic


def test_draw_writes_a_png(tmp_path: Path) -> None:
    out = draw(tmp_path / "graphs.png")
    assert out.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n" and out.stat().st_size > 20_000
