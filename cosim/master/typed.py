"""What a user types, read: a value of --set or --vary as text (true or false, a number, text in
double quotes, other text), and text read by the type of the variable it sets (a Binary's hex as
the CSV writes it, an array's elements as FMPy's start values take them, an Enumeration's item by
its name)."""
from __future__ import annotations

import math

from .errors import UsageError


def value_of(text: str, where: str):
    """``text`` as a value: true or false a Boolean, a number a number, text in double quotes the
    String inside them ('"3"' is the text 3), any other text a String (its variable's type then
    decides whether it fits); a number that is not finite is refused, naming ``where``."""
    stripped = text.strip()
    if len(stripped) >= 2 and stripped[0] == stripped[-1] == '"':
        return stripped[1:-1]
    if stripped.lower() in ("true", "false"):
        return stripped.lower() == "true"
    try:
        value = int(stripped) if stripped.lstrip("+-").isdigit() else float(stripped)
    except ValueError:
        return text
    if isinstance(value, float) and not math.isfinite(value):
        raise UsageError(f"{where}: {stripped!r} must be finite")
    return value


def _element(kind, text: str):
    """One value as a user types it, read by its Kind: true/false, a number, a Binary's hex, else the text."""
    text = text.strip()
    python = kind.python if kind is not None else None
    if python is bytes:
        try:
            return bytes.fromhex(text)
        except ValueError:
            return text
    if python is bool and text.lower() in ("true", "false", "1", "0"):
        return text.lower() in ("true", "1")
    if python in (int, float):
        try:
            return int(text) if python is int or text.lstrip("+-").isdigit() else float(text)
        except ValueError:
            return text
    return text


def typed_text(var, text: str, scalar: bool = False):
    """``text`` as a value of ``var``: an array's elements ("1 2 3", "[1, 2, 3]", "1,2,3") or one
    value; what does not read is left as text, for the type's rule to name."""
    if var.shape and not scalar:
        inner = text.strip()
        if inner.startswith("[") and inner.endswith("]"):
            inner = inner[1:-1]
        if var.kind is not None and var.kind.python is str:
            return inner.split(",") if "," in inner else inner.split()
        return [_element(var.kind, t) for t in inner.replace(",", " ").split()]
    if var.kind is not None and var.kind.python is bytes:
        return _element(var.kind, text)
    named = dict(getattr(var, "items", ()))  # an Enumeration's item by its name
    return named.get(text.strip(), text)
