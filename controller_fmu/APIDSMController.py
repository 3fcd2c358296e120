"""APIDSMController: the paper's adaptive chattering-free PID sliding-mode law (fmu_src.apidsm)."""
from fmu_glue.controller import ControllerSlave
from fmu_src.apidsm import APIDSM, APIDSMParams


class APIDSMController(ControllerSlave):
    description = "APIDSM controller of Liang et al. (2022): PID sliding surface, variable-gain asinh reaching law, adaptive bound"
    law_class = APIDSM
    params_class = APIDSMParams
    gains = {
        "k1": ("1/s", "proportional gain of the sliding surface s = edot + k1 e + k2 int(phi(e))"),
        "k2": ("1/s2", "integral terminal gain of the sliding surface"),
        "alpha": (None, "exponent of phi(e) = |e|^alpha atan(e)"),
        "k3": (None, "gain of the reaching law R(s) = k3 |s| asinh(b s) / N(s, y)"),
        "eps": (None, "floor of the variable gain N and dead zone of the adaptation (||s|| < eps)"),
        "delta": (None, "decay rate of the variable gain N in |s|"),
        "zeta": (None, "boundary layer of sat(s)"),
        "a_hat0": (None, "initial adaptive estimate a_hat of d_hat = a0 + a1 ||q|| + a2 ||qdot||^2"),
        "y_min": ("rad", "floor of |q_i| in 1/|y| of the variable gain"),
    }
    state_descriptions = {
        "integral": (None, "integral of phi(e) in the sliding surface"),
        "a_hat": (None, "adaptive estimate a_hat of the disturbance bound"),
    }

    def __init__(self, **kwargs):
        # Keep: pythonfmu 0.7's binary crashes on the second instantiation of a slave class
        # that does not define __init__ itself (measured; see FMI notes in the README).
        super().__init__(**kwargs)
