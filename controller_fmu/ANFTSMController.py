"""ANFTSMController: the adaptive nonsingular fast terminal sliding-mode comparison law (fmu_src.anftsm)."""
from fmu_glue.controller import ControllerSlave
from fmu_src.anftsm import ANFTSM, ANFTSMParams


class ANFTSMController(ControllerSlave):
    description = "ANFTSM comparison controller of Liang et al. (2022), Table 2"
    law_class = ANFTSM
    params_class = ANFTSMParams

    def __init__(self, **kwargs):
        # Keep: pythonfmu 0.7's binary crashes on the second instantiation of a slave class
        # that does not define __init__ itself (measured; see FMI notes in the README).
        super().__init__(**kwargs)
