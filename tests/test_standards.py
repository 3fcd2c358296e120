"""What differs between FMI 2.0 and 3.0 is said once, in cosim/master/standards.py: no other module
of the master branches on the version, and each standard's answers are those of its text (the
functions' spellings are tested in test_kinds.py beside the types)."""
import ast
import ctypes
from pathlib import Path

from fmpy.fmi2 import FMU2Model, FMU2Slave
from fmpy.fmi3 import FMU3Model, FMU3Slave

from cosim.master import native
from cosim.master.standards import MODEL_EXCHANGE, STANDARDS

MASTER = Path(__file__).resolve().parents[1] / "cosim" / "master"


def test_no_module_of_the_master_branches_on_the_fmi_version():
    branches = []
    for path in sorted(MASTER.rglob("*.py")):
        for node in ast.walk(ast.parse(path.read_text())):
            if isinstance(node, ast.Compare) and any(isinstance(side, ast.Attribute) and side.attr == "fmi_version"
                                                     for side in (node.left, *node.comparators)):
                branches.append(f"{path.relative_to(MASTER)}:{node.lineno}")
    assert branches == []


def test_each_standard_answers_as_its_text_says():
    two, three = STANDARDS[2], STANDARDS[3]
    assert (two.version, three.version) == (2, 3) and (two.slave, three.slave) == (FMU2Slave, FMU3Slave)
    assert two.step_outputs() == () and two.asked(()) is None and two.transfer_tail(4) == ()
    outputs = three.step_outputs()  # eventHandlingNeeded, terminateSimulation, earlyReturn, lastSuccessfulTime
    assert [type(v) for v in outputs] == [ctypes.c_bool, ctypes.c_bool, ctypes.c_bool, ctypes.c_double]
    outputs[1].value, outputs[3].value = True, 2.5
    assert three.asked(outputs) == outputs[1:3] and three.discard_details(None, outputs) == (True, 2.5)
    assert [t.value for t in three.transfer_tail(4)] == [4] and len(three.step_arguments(outputs)) == 4
    assert (two.transfer_prototype, two.step_prototype, three.transfer_prototype, three.step_prototype) == \
        (native.TRANSFER, native.STEP, native.TRANSFER3, native.STEP3)
    stepper = three.stepper(1, 2, outputs)
    assert (stepper.fmi3, stepper.terminate, stepper.last) == (1, ctypes.addressof(outputs[1]), ctypes.addressof(outputs[3]))
    assert two.stepper(1, 2, ()).fmi3 == 0 and (two.loop_flag, three.loop_flag) == (0, 1)
    assert (two.instantiate_function, three.instantiate_function) == ("fmi2Instantiate", "fmi3InstantiateCoSimulation")


def test_each_model_exchange_interface_answers_as_its_text_says():
    """FMI 2.0's model exchange calls are fmi2NewDiscreteStates and fmi2GetDerivatives, FMI 3.0's
    fmi3UpdateDiscreteStates and fmi3GetContinuousStateDerivatives; a run the FMU asks to end says
    so as each standard's DoStep says it (fmi2Discard; fmi3OK with terminateSimulation)."""
    two, three = MODEL_EXCHANGE[2], MODEL_EXCHANGE[3]
    assert (two.slave, three.slave) == (FMU2Model, FMU3Model) and (two.interface, three.interface) == ("modelExchange",) * 2
    assert [two.function_name(two.update), two.function_name(two.derivatives)] == ["fmi2NewDiscreteStates", "fmi2GetDerivatives"]
    assert [three.function_name(three.update), three.function_name(three.derivatives)] == \
        ["fmi3UpdateDiscreteStates", "fmi3GetContinuousStateDerivatives"]
    assert (two.instantiate_function, three.instantiate_function) == ("fmi2Instantiate", "fmi3InstantiateModelExchange")
    assert two.ending((), 1.5) == 2 and STANDARDS[2].interface == "coSimulation"
    outputs = three.step_outputs()
    assert three.ending(outputs, 1.5) == 0 and three.discard_details(None, outputs) == (True, 1.5)
