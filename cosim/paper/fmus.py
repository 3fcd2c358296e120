"""Our FMUs by name: the plant, one controller per law (keyed by the law's command-line name),
and where each slave's source and equations live.  Names only: nothing here imports the models."""
from __future__ import annotations

PLANT_FMU = "TwoLinkArm"
CONTROLLER_FMUS = {"apidsm": "APIDSMController", "itsm": "ITSMController", "anftsm": "ANFTSMController"}
SOURCES = {  # model identifier: (package of the slave script, modules whose docstrings hold its equations)
    PLANT_FMU: ("plant_fmu", ("fmu_src.plant", "fmu_src.arm")),
    "APIDSMController": ("controller_fmu", ("fmu_src.apidsm",)),
    "ITSMController": ("controller_fmu", ("fmu_src.itsm",)),
    "ANFTSMController": ("controller_fmu", ("fmu_src.anftsm",)),
}
ALL = tuple(SOURCES)
LABELS = {law: name[: -len("Controller")] for law, name in CONTROLLER_FMUS.items()}  # as the paper names them: "APIDSM"
