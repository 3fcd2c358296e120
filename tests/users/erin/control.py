"""erin's helper module: the control law, apart from the FMI glue."""


def proportional(gain: int, error: float) -> float:
    return gain * error
