"""Our FMUs by name: the plant and one controller per law (fmu_src.laws holds the law's record),
and where each slave's source and equations live.  Names only: nothing here imports the models."""
from __future__ import annotations

from fmu_src.laws import LAWS

PLANT_FMU = "TwoLinkArm"
CONTROLLER_FMUS = {key: law.fmu for key, law in LAWS.items()}  # "apidsm" -> "APIDSMController"
LABELS = {key: law.label for key, law in LAWS.items()}  # "apidsm" -> "APIDSM"
SOURCES = {  # model identifier: (package of the slave script, modules whose docstrings hold its equations)
    PLANT_FMU: ("plant_fmu", ("fmu_src.plant", "fmu_src.arm")),
    **{law.fmu: ("controller_fmu", (law.module,)) for law in LAWS.values()},
}
ALL = tuple(SOURCES)
