"""Messages and service requests from YAML values, and back, as ``ros2 topic pub`` / ``service call`` do.

:func:`fill_message` sets the fields of a generated message from a mapping (``{data: [1, 2]}``),
checking every name and value against the field's declared type (``get_fields_and_field_types``)
before it reaches the generated setters, so a wrong field, a wrong kind of value, an integer out
of its type's range or a non-finite float is a :class:`FieldError` that names the field path.
:func:`message_to_plain` turns a message into plain values for YAML output.
"""

from __future__ import annotations

import importlib
import math
import re
from typing import Any

import numpy as np

_INTEGER_RANGES = {
    "int8": (-(2**7), 2**7 - 1),
    "uint8": (0, 2**8 - 1),
    "int16": (-(2**15), 2**15 - 1),
    "uint16": (0, 2**16 - 1),
    "int32": (-(2**31), 2**31 - 1),
    "uint32": (0, 2**32 - 1),
    "int64": (-(2**63), 2**63 - 1),
    "uint64": (0, 2**64 - 1),
    "byte": (0, 255),
    "octet": (0, 255),
    "char": (0, 255),
}
_FLOAT32_MAX = 3.4028234663852886e38
_FLOATS = ("float", "double", "float32", "float64", "long double")
_SEQUENCE = re.compile(r"^sequence<(?P<item>.+?)(?:,\s*(?P<max>\d+))?>$")
_ARRAY = re.compile(r"^(?P<item>.+)\[(?P<size>\d+)\]$")
_BOUNDED_STRING = re.compile(r"^w?string<=(?P<max>\d+)$")


class FieldError(ValueError):
    """A value that does not fit the message field it is given for (the message names the path)."""


def interface_class(type_name: str, kind: str) -> Any:
    """``'pkg/<kind>/Type'`` or ``'pkg/Type'`` -> the generated class (``kind``: ``msg`` or ``srv``)."""
    parts = type_name.split("/")
    if len(parts) not in (2, 3) or (len(parts) == 3 and parts[1] != kind) or not all(parts):
        raise FieldError(f"not a {kind} type: {type_name!r} (e.g. std_msgs/{kind}/Name)")
    if not all(re.fullmatch(r"[A-Za-z_][A-Za-z0-9_]*", p) for p in parts):
        raise FieldError(f"not a {kind} type: {type_name!r}")
    try:
        cls = getattr(importlib.import_module(f"{parts[0]}.{kind}"), parts[-1])
    except (ImportError, AttributeError):
        raise FieldError(f"unknown {kind} type {type_name!r} (is its package installed?)") from None
    if not hasattr(cls, "get_fields_and_field_types" if kind == "msg" else "Request"):
        raise FieldError(f"unknown {kind} type {type_name!r}")
    return cls


def _number(path: str, type_name: str, value: Any, allow_nonfinite: bool) -> Any:
    if type_name in _FLOATS:
        if isinstance(value, bool) or not isinstance(value, (int, float)):
            raise FieldError(f"{path}: {value!r} is not a number ({type_name})")
        number = float(value)
        if not allow_nonfinite and not math.isfinite(number):
            raise FieldError(f"{path}: non-finite value {value!r} refused")
        if type_name in ("float", "float32") and math.isfinite(number) and abs(number) > _FLOAT32_MAX:
            raise FieldError(f"{path}: {value!r} is out of the range of {type_name}")
        return number
    if type_name in _INTEGER_RANGES:
        if isinstance(value, bool) or not isinstance(value, int):
            raise FieldError(f"{path}: {value!r} is not an integer ({type_name})")
        low, high = _INTEGER_RANGES[type_name]
        if not low <= value <= high:
            raise FieldError(f"{path}: {value} is out of the range of {type_name} [{low}, {high}]")
        return bytes([value]) if type_name in ("byte", "octet") else value
    if type_name == "boolean":
        if not isinstance(value, bool):
            raise FieldError(f"{path}: {value!r} is not a bool (true/false)")
        return value
    raise FieldError(f"{path}: field type {type_name!r} is not supported")


def _value(path: str, type_name: str, value: Any, current: Any, allow_nonfinite: bool) -> Any:
    """The value to assign to a field of ``type_name`` (``current``: its present value)."""
    sequence, array = _SEQUENCE.match(type_name), _ARRAY.match(type_name)
    if sequence or array:
        match = sequence or array
        assert match is not None
        item = match.group("item")
        if not isinstance(value, list):
            raise FieldError(f"{path}: {value!r} is not a list ({type_name})")
        if array and len(value) != int(match.group("size")):
            raise FieldError(f"{path}: {len(value)} values for {type_name}")
        if sequence and sequence.group("max") and len(value) > int(sequence.group("max")):
            raise FieldError(f"{path}: {len(value)} values, at most {sequence.group('max')} ({type_name})")
        if "/" in item:
            cls = interface_class(item, "msg")
            return [
                fill_message(cls(), v, f"{path}[{i}]", allow_nonfinite=allow_nonfinite)
                for i, v in enumerate(value)
            ]
        return [_value(f"{path}[{i}]", item, v, None, allow_nonfinite) for i, v in enumerate(value)]
    if "/" in type_name:
        if current is None:
            current = interface_class(type_name, "msg")()
        return fill_message(current, value, path, allow_nonfinite=allow_nonfinite)
    bounded = _BOUNDED_STRING.match(type_name)
    if type_name in ("string", "wstring") or bounded:
        if not isinstance(value, str):
            raise FieldError(f"{path}: {value!r} is not a string (quote it: '\"{value}\"')")
        if bounded and len(value) > int(bounded.group("max")):
            raise FieldError(f"{path}: string longer than {bounded.group('max')} characters")
        return value
    return _number(path, type_name, value, allow_nonfinite)


def fill_message(msg: Any, values: Any, path: str = "", *, allow_nonfinite: bool = False) -> Any:
    """Set ``msg``'s fields from the mapping ``values`` (``None``: leave the defaults); return ``msg``.

    Raises :class:`FieldError` for a name the type does not have or a value its field cannot hold.
    """
    if values is None:
        return msg
    fields = msg.get_fields_and_field_types()
    if not isinstance(values, dict):
        names = ", ".join(fields) or "none"
        raise FieldError(f"{path or type(msg).__name__}: {values!r} is not a mapping of fields ({names})")
    for name, value in values.items():
        where = f"{path}.{name}" if path else str(name)
        if name not in fields:
            names = ", ".join(fields) or "none"
            raise FieldError(f"{where}: {type(msg).__name__} has no such field (its fields: {names})")
        converted = _value(where, fields[name], value, getattr(msg, name), allow_nonfinite)
        try:
            setattr(msg, name, converted)
        except (AssertionError, TypeError, ValueError) as exc:
            raise FieldError(f"{where}: {value!r} refused ({exc})") from None
    return msg


def message_to_plain(msg: Any) -> Any:
    """A message as nested dicts, lists and scalars (for YAML output)."""
    if hasattr(msg, "get_fields_and_field_types"):
        return {name: message_to_plain(getattr(msg, name)) for name in msg.get_fields_and_field_types()}
    if isinstance(msg, np.ndarray):
        return msg.tolist()
    if isinstance(msg, (list, tuple)):
        return [message_to_plain(v) for v in msg]
    if isinstance(msg, bytes):  # an octet field's value, or one item of an octet sequence
        return msg[0] if len(msg) == 1 else list(msg)
    if hasattr(msg, "tolist"):  # array.array of a numeric sequence
        return msg.tolist()
    return msg
