"""The registry of control laws by their command-line names."""
from __future__ import annotations

from .anftsm import ANFTSM, ANFTSMParams
from .apidsm import APIDSM, APIDSMParams
from .itsm import ITSM, ITSMParams

LAWS = {
    "apidsm": (APIDSM, APIDSMParams),
    "itsm": (ITSM, ITSMParams),
    "anftsm": (ANFTSM, ANFTSMParams),
}


def make_law(key: str, **kwargs):
    """A law with the paper's gains; ``kwargs`` go to the law (nominal, tau_max)."""
    try:
        law_class, params_class = LAWS[key.lower()]
    except KeyError:
        raise ValueError(f"unknown controller {key!r}; choose one of {', '.join(LAWS)}") from None
    return law_class(params_class(), **kwargs)
