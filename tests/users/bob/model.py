"""bob's model module: his slope (alice's has a gain, no slope)."""


def slope():
    return -2.0
