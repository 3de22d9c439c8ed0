"""Message type strings <-> generated Python classes.

Accepts both spellings ROS uses: ``'pkg/msg/Type'`` (rosbag2, ``ros2 topic``) and ``'pkg/Type'``
(the dependency names inside ``.msg`` files); :func:`normalize_type` turns either into the
former, which is what rosbag2 writes as schema name and topic type.
"""

from __future__ import annotations

import importlib
import re
from typing import Any

from pandahrc.bags.errors import BagError

_NAME = r"[A-Za-z][A-Za-z0-9_]*"
_TYPE_RE = re.compile(rf"^({_NAME})/(?:({_NAME})/)?({_NAME})$")


def split_type(type_name: str) -> tuple[str, str, str]:
    """``'pkg/msg/Type'`` or ``'pkg/Type'`` -> ``(pkg, 'msg', Type)``; :class:`BagError` otherwise."""
    match = _TYPE_RE.match(type_name.strip())
    if match is None:
        raise BagError(f"not a message type name: {type_name!r} (expected 'pkg/msg/Type')")
    package, namespace, name = match.groups()
    return package, namespace or "msg", name


def normalize_type(type_name: str) -> str:
    """The ``pkg/msg/Type`` spelling of a type name."""
    package, namespace, name = split_type(type_name)
    return f"{package}/{namespace}/{name}"


def message_class(type_name: str) -> Any:
    """The generated class for a type name; :class:`BagError` if its package is not installed."""
    package, namespace, name = split_type(type_name)
    try:
        module = importlib.import_module(f"{package}.{namespace}")
        cls = getattr(module, name)
    except (ImportError, AttributeError):
        raise BagError(
            f"unknown message type {normalize_type(type_name)!r} (is the {package} package installed?)"
        ) from None
    if not hasattr(cls, "get_fields_and_field_types"):
        raise BagError(f"{normalize_type(type_name)!r} is not a ROS 2 message class")
    return cls


def type_name_of(cls: Any) -> str:
    """The ``pkg/msg/Type`` name of a generated message class (or of an instance)."""
    if not isinstance(cls, type):
        cls = type(cls)
    parts = cls.__module__.split(".")
    namespace = parts[1] if len(parts) > 1 else "msg"
    return f"{parts[0]}/{namespace}/{cls.__name__}"
