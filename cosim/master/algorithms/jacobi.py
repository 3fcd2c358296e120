"""Jacobi: every output read before any input is set."""
from __future__ import annotations

from . import FixedStep


class Jacobi(FixedStep):
    """Every connected output read before any input is set, as libcosim does; then every
    component steps from t: the Jacobi (parallel) scheme of the literature. Each connection is one step late through any chain of direct
    feedthrough, and there is no algebraic loop to refuse."""

    name = "jacobi"


ALGORITHM = Jacobi
