"""ITSMController: the integral terminal sliding-mode comparison law (fmu_src.itsm)."""
from fmu_glue.controller import ControllerSlave
from fmu_src.itsm import ITSM, ITSMParams


class ITSMController(ControllerSlave):
    description = "ITSM comparison controller of Liang et al. (2022), Table 2"
    law_class = ITSM
    params_class = ITSMParams
    gains = {
        "a": (None, "terminal exponent a; beta = 2a / (a + 1)"),
        "K1": (None, "gain on sig(e, a) in the integral of the sliding surface"),
        "K2": (None, "gain on sig(edot, beta) in the integral of the sliding surface"),
        "k0": ("N.m", "constant of the switching gain"),
        "a0": ("N.m", "bound coefficient a0 of the switching gain"),
        "a2": (None, "bound coefficient a2 on ||qdot||^2 of the switching gain"),
        "d": (None, "relative bound d on ||tau_eq|| of the switching gain, 0 < d < 1"),
        "smoothing": ("rad/s", "boundary of s / (||s|| + smoothing); 0 is the law as printed"),
    }
    state_descriptions = {"integral": ("rad/s", "integral part of the sliding surface")}

    def __init__(self, **kwargs):
        # Keep: pythonfmu 0.7's binary crashes on the second instantiation of a slave class
        # that does not define __init__ itself (measured; see FMI notes in the README).
        super().__init__(**kwargs)
