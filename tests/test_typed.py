"""cosim/master/typed.py in process: a value as a user types it (--set, --vary) and text read by
the type of the variable it sets (a Binary's hex, an array's elements in FMPy's and in a list's
spelling); what does not read is left as text for the type's rule to name."""
from types import SimpleNamespace

import pytest

from cosim.master.errors import UsageError
from cosim.master.typed import _element, typed_text, value_of


@pytest.mark.parametrize("text, value", [
    ("1", 1), ("+2", 2), ("-3", -3), (" 4 ", 4), ("0", 0), ("1.5", 1.5), ("-2e-3", -0.002), ("1e3", 1000.0), (".5", 0.5),
    ("true", True), ("FALSE", False), (" True ", True), ('"3"', "3"), ('""', ""), ('"a b"', "a b"), ('  "x"  ', "x"),
    ("low", "low"), ("1.2.3", "1.2.3"), ('"', '"'), ("a\"", "a\""), ("", ""),
])
def test_a_typed_value_is_a_boolean_a_number_or_text(text, value):
    got = value_of(text, "--set a.x")
    assert got == value and type(got) is type(value)


def test_text_that_is_no_number_keeps_its_spaces():
    assert value_of(" some text ", "--set a.s") == " some text "


@pytest.mark.parametrize("text", ["nan", "inf", "-inf", " NaN ", "1e400"])
def test_a_number_that_is_not_finite_is_refused_naming_where(text):
    with pytest.raises(UsageError) as info:
        value_of(text, "--set plant.m2")
    assert str(info.value) == f"--set plant.m2: {text.strip()!r} must be finite"


@pytest.mark.parametrize("python, text, value", [
    (bytes, "00ff10", b"\x00\xff\x10"), (bytes, " ab ", b"\xab"), (bytes, "", b""), (bytes, "xyz", "xyz"),
    (bool, "true", True), (bool, "0", False), (bool, "1", True), (bool, "FALSE", False), (bool, "yes", "yes"),
    (int, "7", 7), (int, "-7", -7), (int, "7.5", "7.5"), (int, "x", "x"),
    (float, "7", 7), (float, "+7", 7), (float, "7.25", 7.25), (float, "-1e-3", -0.001), (float, "x", "x"),
    (str, " spaced ", "spaced"), (None, "7", "7"),
])
def test_an_element_is_read_by_its_kind(python, text, value):
    got = _element(SimpleNamespace(python=python) if python is not None else None, text)
    assert got == value and type(got) is type(value)


def var(python, shape=()):
    return SimpleNamespace(kind=SimpleNamespace(python=python), shape=shape)


@pytest.mark.parametrize("text", ["1 2 3", "[1, 2, 3]", "1,2,3", " [ 1 2 3 ] ", "1, 2,3"])
def test_an_arrays_elements_in_each_spelling(text):
    assert typed_text(var(float, (3,)), text) == [1, 2, 3]


def test_arrays_of_text_booleans_and_binaries_and_a_scalar_element():
    assert typed_text(var(str, (2,)), "a b") == ["a", "b"]
    assert typed_text(var(str, (2,)), "[a b,c d]") == ["a b", "c d"]
    assert typed_text(var(bool, (2,)), "true 0") == [True, False]
    assert typed_text(var(bytes, (2,)), "00 ff") == [b"\x00", b"\xff"]
    assert typed_text(var(float, (2,)), "1 x") == [1, "x"]  # left for the type's rule
    assert typed_text(var(float, (3,)), "2.5", scalar=True) == "2.5"  # a.v[2]=2.5: one element, as text
    assert typed_text(var(float, (2,)), "") == []
    assert typed_text(SimpleNamespace(kind=None, shape=(2,)), "1 2") == ["1", "2"]


def test_a_scalars_text_is_read_only_for_a_binary():
    assert typed_text(var(bytes), "0aff") == b"\x0a\xff"
    assert typed_text(var(bytes), "not hex") == "not hex"
    assert typed_text(var(float), "1.5") == "1.5" and typed_text(var(str), " x ") == " x "
    assert typed_text(SimpleNamespace(kind=None, shape=()), "1") == "1"
