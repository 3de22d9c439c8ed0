"""The one exception of the bag package: :class:`BagError`, a one-line message for the user."""

from __future__ import annotations


class BagError(Exception):
    """A bag that cannot be used as asked (not MCAP, unknown type, empty topic filter, ...).

    ``str(error)`` is a single line fit for ``pandahrc: error: ...``; nothing else is needed to
    understand it (the path and the offending value are in the text).
    """

    def __init__(self, message: str) -> None:
        super().__init__(" ".join(message.split()))
