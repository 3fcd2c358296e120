"""The control laws, one record each: the command-line key, the paper's name, the module and the
classes of its mathematics, and the FMU that carries it.  Names only until ``load()``: reading the
registry imports no law (the command line reads it at every start)."""
from __future__ import annotations

import importlib
from dataclasses import dataclass


@dataclass(frozen=True)
class Law:
    key: str  # the command-line name: "apidsm"
    label: str  # as the paper names it: "APIDSM"
    module: str  # where its equations live (the docstring holds them)
    law_class: str
    params_class: str
    fmu: str  # model identifier of its controller FMU, the name of its slave script and class

    def load(self) -> tuple[type, type]:
        """(the law's class, its parameters' class)."""
        module = importlib.import_module(self.module)
        return getattr(module, self.law_class), getattr(module, self.params_class)


LAWS = {law.key: law for law in (
    Law("apidsm", "APIDSM", "fmu_src.apidsm", "APIDSM", "APIDSMParams", "APIDSMController"),
    Law("itsm", "ITSM", "fmu_src.itsm", "ITSM", "ITSMParams", "ITSMController"),
    Law("anftsm", "ANFTSM", "fmu_src.anftsm", "ANFTSM", "ANFTSMParams", "ANFTSMController"),
)}


def make_law(key: str, **kwargs):
    """A law with the paper's gains; ``kwargs`` go to the law (nominal, tau_max)."""
    try:
        law_class, params_class = LAWS[key.lower()].load()
    except KeyError:
        raise ValueError(f"unknown controller {key!r}; choose one of {', '.join(LAWS)}") from None
    return law_class(params_class(), **kwargs)
