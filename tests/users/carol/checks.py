"""carol's checks of the input."""
import logging

log = logging.getLogger(__name__)


def check(u):
    if u < 0:
        raise ValueError(f"u = {u} is negative")
    if u > 2:
        log.error("u = %g is above 2", u)
