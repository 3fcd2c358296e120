"""ANFTSMController: the adaptive nonsingular fast terminal sliding-mode comparison law (fmu_src.anftsm)."""
from fmu_glue.controller import ControllerSlave
from fmu_src.anftsm import ANFTSM, ANFTSMParams


class ANFTSMController(ControllerSlave):
    description = "ANFTSM comparison controller of Liang et al. (2022), Table 2"
    law_class = ANFTSM
    params_class = ANFTSMParams
    gains = {
        "a": (None, "exponent a of sig(e, a) in the sliding surface"),
        "beta": (None, "exponent beta of sig(edot, beta), 1 < beta < 2"),
        "k1": (None, "gain on sig(e, a) in the sliding surface"),
        "k2": (None, "gain on sig(edot, beta) in the sliding surface"),
        "k": ("1/s2", "linear reaching gain"),
        "xi": ("rad/s2", "margin added to the adaptive bound in the switching term"),
        "lambda": (None, "adaptation rate of a_hat"),
        "a_hat0": (None, "initial adaptive estimate a_hat of d_hat = a0 + a1 ||q|| + a2 ||qdot||^2"),
    }
    state_descriptions = {"a_hat": (None, "adaptive estimate a_hat of the disturbance bound")}

    def __init__(self, **kwargs):
        # Keep: pythonfmu 0.7's binary crashes on the second instantiation of a slave class
        # that does not define __init__ itself (measured; see FMI notes in the README).
        super().__init__(**kwargs)
