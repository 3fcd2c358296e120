"""ITSMController: the integral terminal sliding-mode comparison law (fmu_src.itsm)."""
from fmu_glue.controller import ControllerSlave
from fmu_src.itsm import ITSM, ITSMParams


class ITSMController(ControllerSlave):
    description = "ITSM comparison controller of Liang et al. (2022), Table 2"
    law_class = ITSM
    params_class = ITSMParams

    def __init__(self, **kwargs):
        # Keep: pythonfmu 0.7's binary crashes on the second instantiation of a slave class
        # that does not define __init__ itself (measured; see FMI notes in the README).
        super().__init__(**kwargs)
