"""The types of both standards as the master moves them (cosim/master/kinds.py): the rules a
value must keep, the names of an array's elements, and the standard's name of each function."""

import pytest

from cosim.master.kinds import FLOAT32_MAX, FMI2, FMI3, element_names, kind_of, rule
from cosim.master.standards import STANDARDS


@pytest.mark.parametrize("kind, value, broken", [
    ("Float32", FLOAT32_MAX, ""), ("Float32", -FLOAT32_MAX, ""), ("Float32", 3.5e38, "takes a finite number in"),
    ("Float32", -3.5e38, "takes a finite number in"), ("Float64", 1e308, ""),
    ("Int8", 127, ""), ("Int8", -128, ""), ("Int8", 128, "[-128, 127]"), ("UInt8", 0, ""), ("UInt8", -1, "[0, 255]"),
    ("Int64", 2**63 - 1, ""), ("Int64", 2**63, "[-9223372036854775808, 9223372036854775807]"),
    ("UInt64", 2**64 - 1, ""), ("UInt32", 2**32, "[0, 4294967295]"), ("Int16", True, "whole number"),
    ("Boolean", True, ""), ("Boolean", 0, "takes true or false"),
    ("String", "x", ""), ("String", b"x", "takes a string"),
    ("Binary", b"\x00", ""), ("Binary", bytearray(b"ab"), ""), ("Binary", "ab", "takes bytes"),
])
def test_each_fmi3_type_takes_the_values_of_its_range(kind, value, broken):
    found = rule(FMI3[kind], value)
    assert (found == "") == (broken == "") and broken in found, found


def test_a_clock_is_not_moved_by_a_fixed_step_master():
    assert kind_of(3, "Clock") is None
    assert rule(None, True) == "cannot be set by a fixed-step master"


def test_the_families_connect_across_the_standards():
    assert FMI2["Real"].family == FMI3["Float64"].family and FMI2["Integer"].family == FMI3["Int32"].family
    assert FMI2["Enumeration"].function == "Integer" and FMI3["Enumeration"].function == "Int64"
    assert FMI3["Float32"].family != FMI3["Float64"].family


def test_an_arrays_elements_are_named_from_1_in_row_major_order():
    assert element_names("y", ()) == ["y"]
    assert element_names("y", (3,)) == ["y[1]", "y[2]", "y[3]"]
    assert element_names("m", (2, 3)) == ["m[1,1]", "m[1,2]", "m[1,3]", "m[2,1]", "m[2,2]", "m[2,3]"]


@pytest.mark.parametrize("version, function, name", [
    (2, "doStep", "fmi2DoStep"), (3, "doStep", "fmi3DoStep"),
    (2, "getFMUState", "fmi2GetFMUstate"), (3, "getFMUState", "fmi3GetFMUState"),
    (2, "deserializeFMUState", "fmi2DeSerializeFMUstate"), (3, "deserializeFMUState", "fmi3DeserializeFMUState"),
    (3, "enterInitializationMode", "fmi3EnterInitializationMode"),
])
def test_a_function_is_named_as_its_standard_spells_it(version, function, name):
    assert STANDARDS[version].function_name(function) == name
