"""alice's model module: her gain."""


def gain(u):
    return 3.0 * u
