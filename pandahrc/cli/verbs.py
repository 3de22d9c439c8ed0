"""Adding sub-commands from modules that each define ``register(subparsers)``."""

from __future__ import annotations

import importlib
from collections.abc import Iterable
from typing import Any


def register_modules(subparsers: Any, module_names: Iterable[str]) -> None:
    """Import each module and call its ``register``; a module that is absent is skipped."""
    for name in module_names:
        try:
            module = importlib.import_module(name)
        except ModuleNotFoundError as exc:
            if exc.name == name:
                continue
            raise
        module.register(subparsers)
