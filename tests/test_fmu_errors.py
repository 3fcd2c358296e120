"""Bad input inside the FMUs: a clear log message naming the variable, the value and the rule.

pythonfmu 0.7's binary turns any Python exception into fmi2Fatal and a refused step into
fmi2Discard (measured), so those are the statuses asserted here; see the README.
"""
import math

import pytest
from fmpy.fmi1 import FMICallException
from fmpy.fmi2 import fmi2Discard, fmi2Error, fmi2Fatal

from fmi_helpers import Instance

CASES = [
    ("TwoLinkArm", {"m1": -1.0}, "m1", "-1.0", "> 0"),
    ("TwoLinkArm", {"l2": 0.0}, "l2", "0.0", "> 0"),
    ("TwoLinkArm", {"substeps": 0}, "substeps", "0", "integer >= 1"),
    ("TwoLinkArm", {"J1": math.inf}, "J1", "inf", "finite"),
    ("TwoLinkArm", {"q0[2]": math.nan}, "q0[2]", "nan", "finite"),
    ("APIDSMController", {"zeta": 0.0}, "zeta", "0.0", "> 0"),
    ("APIDSMController", {"zeta": -0.2}, "zeta", "-0.2", "> 0"),
    ("APIDSMController", {"nominal.m2": -1.2}, "nominal.m2", "-1.2", "> 0"),
    ("APIDSMController", {"k1[2]": math.nan}, "k1[2]", "nan", "finite"),
    ("ITSMController", {"d": 1.0}, "d", "1.0", "(0, 1)"),
    ("ANFTSMController", {"beta": 3.0}, "beta", "3.0", "(1, 2)"),
    ("ANFTSMController", {"tau_max": 0.0}, "tau_max", "0.0", "> 0"),
]


@pytest.mark.parametrize("name, values, variable, shown, rule", CASES)
def test_parameter_out_of_domain_fails_initialization_with_a_message(fmus, name, values, variable, shown, rule):
    inst = Instance(fmus[name], "bad")
    inst.fmu.setupExperiment(startTime=0.0)
    inst.fmu.enterInitializationMode()
    inst.set(values)
    with pytest.raises(FMICallException) as info:
        inst.fmu.exitInitializationMode()
    assert info.value.status in (fmi2Error, fmi2Fatal)
    errors = [m for s, m in inst.log if s >= fmi2Error]
    assert any(f"parameter {variable} = {shown}" in m and rule in m and "bad" in m for m in errors), inst.log


@pytest.mark.parametrize("name, inputs", [("TwoLinkArm", ["tau[1]", "tau[2]"]), ("APIDSMController", ["q[1]", "q[2]", "qdot[1]", "qdot[2]"])])
@pytest.mark.parametrize("bad", [math.nan, math.inf])
def test_non_finite_input_refuses_the_step_and_keeps_the_instance_usable(fmus, name, inputs, bad):
    inst = Instance(fmus[name], "host").initialize()
    good = [0.5, 1.5, 0.0, 0.0][: len(inputs)] if name != "TwoLinkArm" else [10.0, 5.0]
    inst.set_reals(inputs, good)
    inst.fmu.doStep(0.0, 1e-3)
    inst.set_reals(inputs[:1], [bad])
    with pytest.raises(FMICallException) as info:
        inst.fmu.doStep(1e-3, 1e-3)
    assert info.value.status == fmi2Discard
    message = [m for s, m in inst.log if s == fmi2Error][-1]
    assert f"{inputs[0]} = {bad!r}" in message and "t = 0.001" in message and "finite" in message
    inst.set_reals(inputs, good)
    inst.fmu.doStep(1e-3, 1e-3)  # still usable
    inst.free()
