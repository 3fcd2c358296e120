"""The SI units our FMUs use, as FMI 2.0 UnitDefinitions (exponents of the SI base units)."""
from xml.etree.ElementTree import Element, SubElement

BASE_UNITS = {
    "rad": {"rad": 1},
    "rad/s": {"rad": 1, "s": -1},
    "rad/s2": {"rad": 1, "s": -2},
    "N.m": {"kg": 1, "m": 2, "s": -2},
    "kg": {"kg": 1},
    "m": {"m": 1},
    "s": {"s": 1},
    "kg.m2": {"kg": 1, "m": 2},
    "m/s2": {"m": 1, "s": -2},
    "1/s": {"s": -1},
    "1/s2": {"s": -2},
}


def unit_definitions(names) -> Element:
    """A <UnitDefinitions> element for the given unit names (each must be in BASE_UNITS)."""
    root = Element("UnitDefinitions")
    for name in sorted(names):
        unit = SubElement(root, "Unit", name=name)
        SubElement(unit, "BaseUnit", {k: str(v) for k, v in BASE_UNITS[name].items()})
    return root
