"""``pandahrc bench <name>``: every benchmark module under ``pandahrc.bench`` that has ``register``."""

from __future__ import annotations

import importlib
from typing import Any

BENCH_MODULES = (
    "pandahrc.bench.loop",
    "pandahrc.bench.contact",
    "pandahrc.bench.cbf_qp",
    "pandahrc.bench.mpvi_qp",
)


def register(subparsers: Any) -> None:
    p = subparsers.add_parser("bench", help="benchmarks (print and write JSON)")
    sub = p.add_subparsers(dest="bench_cmd", required=True)
    for name in BENCH_MODULES:
        try:
            module = importlib.import_module(name)
        except ModuleNotFoundError as exc:
            if exc.name == name:
                continue
            raise
        module.register(sub)
