"""APIDSMController: the paper's adaptive chattering-free PID sliding-mode law (fmu_src.apidsm)."""
from fmu_glue.controller import ControllerSlave
from fmu_src.apidsm import APIDSM, APIDSMParams


class APIDSMController(ControllerSlave):
    description = "APIDSM controller of Liang et al. (2022): PID sliding surface, variable-gain asinh reaching law, adaptive bound"
    law_class = APIDSM
    params_class = APIDSMParams

    def __init__(self, **kwargs):
        # Keep: pythonfmu 0.7's binary crashes on the second instantiation of a slave class
        # that does not define __init__ itself (measured; see FMI notes in the README).
        super().__init__(**kwargs)
