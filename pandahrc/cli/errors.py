"""How CLI commands fail: one line on stderr, a non-zero exit, no traceback."""

from __future__ import annotations

import sys


class CliError(Exception):
    """An expected failure with a message for the user."""

    def __init__(self, message: str, code: int = 2) -> None:
        super().__init__(message)
        self.code = code


def fail(message: str, code: int = 2) -> int:
    print(f"pandahrc: error: {message}", file=sys.stderr)
    return code
