"""The variable types a fixed-step master transfers, in FMI 2.0's words and in FMI 3.0's.

A ``Kind`` says, for one type of one standard, which Get/Set function moves it, the C type of
one value, the Python type a user gives, its range, and its ``family``: what a connection needs
on both ends.  FMI 2.0's Real and FMI 3.0's Float64 are one family (so a 3.0 plant connects to
a 2.0 controller), and so are Integer and Int32, the Booleans, the Strings and the
Enumerations (2.0 moves them as fmi2Integer, 3.0 as fmi3Int64).  FMI 3.0's Clock is not
transferred by a fixed-step master without event mode: none is listed.
"""
from __future__ import annotations

import ctypes
import math
from typing import NamedTuple


class Kind(NamedTuple):
    name: str  # as modelDescription.xml says it
    function: str  # the Get/Set function's type: fmi2GetReal -> "Real", fmi3GetInt64 (3.0 enumerations) -> "Int64"
    ctype: object  # one value in C
    family: str  # what both ends of a connection share
    python: type  # what a user sets: float, int, bool, str, bytes
    bounds: tuple[float, float] | None = None  # a number's range


def _whole(bits: int, signed: bool) -> tuple[int, int]:
    return (-(2 ** (bits - 1)), 2 ** (bits - 1) - 1) if signed else (0, 2**bits - 1)


FLOAT32_MAX = 3.4028234663852886e38

FMI2 = {k.name: k for k in (
    Kind("Real", "Real", ctypes.c_double, "Float64", float),
    Kind("Integer", "Integer", ctypes.c_int, "Int32", int, _whole(32, True)),
    Kind("Enumeration", "Integer", ctypes.c_int, "Enumeration", int, _whole(32, True)),
    Kind("Boolean", "Boolean", ctypes.c_int, "Boolean", bool),
    Kind("String", "String", ctypes.c_char_p, "String", str),
)}

FMI3 = {k.name: k for k in (
    Kind("Float64", "Float64", ctypes.c_double, "Float64", float),
    Kind("Float32", "Float32", ctypes.c_float, "Float32", float, (-FLOAT32_MAX, FLOAT32_MAX)),
    Kind("Int8", "Int8", ctypes.c_int8, "Int8", int, _whole(8, True)),
    Kind("UInt8", "UInt8", ctypes.c_uint8, "UInt8", int, _whole(8, False)),
    Kind("Int16", "Int16", ctypes.c_int16, "Int16", int, _whole(16, True)),
    Kind("UInt16", "UInt16", ctypes.c_uint16, "UInt16", int, _whole(16, False)),
    Kind("Int32", "Int32", ctypes.c_int32, "Int32", int, _whole(32, True)),
    Kind("UInt32", "UInt32", ctypes.c_uint32, "UInt32", int, _whole(32, False)),
    Kind("Int64", "Int64", ctypes.c_int64, "Int64", int, _whole(64, True)),
    Kind("UInt64", "UInt64", ctypes.c_uint64, "UInt64", int, _whole(64, False)),
    Kind("Enumeration", "Int64", ctypes.c_int64, "Enumeration", int, _whole(64, True)),
    Kind("Boolean", "Boolean", ctypes.c_bool, "Boolean", bool),
    Kind("String", "String", ctypes.c_char_p, "String", str),
    Kind("Binary", "Binary", ctypes.POINTER(ctypes.c_uint8), "Binary", bytes),
)}

KINDS = {2: FMI2, 3: FMI3}


def kind_of(version: int, type_name: str) -> Kind | None:
    """The Kind of a variable of ``type_name`` in an FMU of FMI ``version``; None when a
    fixed-step master does not transfer it (a Clock)."""
    return KINDS[version].get(type_name)


def rule(kind: Kind | None, value) -> str:
    """"" if ``value`` fits a variable of ``kind``, else the rule it breaks."""
    if kind is None:
        return "cannot be set by a fixed-step master"
    if kind.python is bool:
        return "" if isinstance(value, bool) else "takes true or false"
    if kind.python is int:
        low, high = kind.bounds
        if isinstance(value, bool) or not isinstance(value, int) or not low <= value <= high:
            return f"takes a whole number in [{low}, {high}]"
        return ""
    if kind.python is float:
        if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value):
            return "takes a finite number"
        if kind.bounds and not kind.bounds[0] <= value <= kind.bounds[1]:
            return f"takes a finite number in [{kind.bounds[0]!r}, {kind.bounds[1]!r}]"
        return ""
    if kind.python is bytes:
        return "" if isinstance(value, (bytes, bytearray)) else "takes bytes (or their hex, as the CSV writes them)"
    return "" if isinstance(value, str) else "takes a string"


def element_names(name: str, shape: tuple[int, ...]) -> list[str]:
    """The names of an array variable's elements in row-major order, indices from 1 as FMI
    3.0's structured names count them: ``y[1]``, ``y[2]``; ``m[1,1]``, ``m[1,2]``; a scalar is
    its own name."""
    if not shape:
        return [name]
    names = [""]
    for extent in shape:
        names = [f"{head},{i}" if head else str(i) for head in names for i in range(1, extent + 1)]
    return [f"{name}[{index}]" for index in names]
