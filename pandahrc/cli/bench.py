"""``pandahrc bench <name>``: every benchmark module under ``pandahrc.bench`` that has ``register``."""

from __future__ import annotations

from typing import Any

from pandahrc.cli.verbs import register_modules

BENCH_MODULES = (
    "pandahrc.bench.loop",
    "pandahrc.bench.messages",
    "pandahrc.bench.direct_loop",
    "pandahrc.bench.contact",
    "pandahrc.bench.cbf_qp",
    "pandahrc.bench.cbf_step",
    "pandahrc.bench.cbf_placement",
    "pandahrc.bench.mpvi_qp",
    "pandahrc.bench.mpvi_predictor",
    "pandahrc.bench.irlc_ilc",
    "pandahrc.bench.bag_play",
    "pandahrc.bench.sensing",
    "pandahrc.bench.soak",
)


def register(subparsers: Any) -> None:
    p = subparsers.add_parser("bench", help="benchmarks (print and write JSON)")
    register_modules(p.add_subparsers(dest="bench_cmd", required=True), BENCH_MODULES)
