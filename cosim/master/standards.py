"""What differs between FMI 2.0 and FMI 3.0, and between their co-simulation and model exchange
interfaces, one class each, so that the rest of the master asks its component's standard instead
of branching on the version: the functions' names and FMPy's wrappers of them, instantiation,
what fmi3DoStep says beside its status (and how an FMI 2.0 FMU says it instead), the count of
values FMI 3.0's transfers take, the C prototypes the C loop calls through, and the names of the
model exchange calls.  The types of each standard are in kinds.py."""
from __future__ import annotations

import ctypes

import fmpy
from fmpy.fmi1 import FMICallException
from fmpy.fmi2 import FMU2Model, FMU2Slave, fmi2LastSuccessfulTime, fmi2Terminated
from fmpy.fmi3 import FMU3Model, FMU3Slave

from . import native
from .status import Status


class Fmi2:
    version = 2
    interface = "coSimulation"  # the modelDescription.xml element (and FMPy's attribute) of the interface
    slave = FMU2Slave  # FMPy's class of an instance
    transfer_prototype, step_prototype = native.TRANSFER, native.STEP
    loop_flag = 0  # loop.c's fmi3 field of an Op
    instantiate_function = "fmi2Instantiate"
    deserialize = "deSerializeFMUstate"  # FMPy's wrapper of fmi2DeSerializeFMUstate
    platform = fmpy.platform  # the binaries/ folder of this machine: linux64, win64, darwin64

    def library(self, model: str) -> str:
        """Where FMPy loads the model's library from, relative to the extracted FMU."""
        return f"binaries/{self.platform}/{model}{fmpy.sharedLibraryExtension}"

    def function_name(self, function: str) -> str:
        """The standard's name of FMPy's wrapper ``function``: "doStep" -> "fmi2DoStep",
        "getFMUState" -> "fmi2GetFMUstate" (FMI 2.0 spells it so)."""
        name = f"fmi2{function[0].upper()}{function[1:]}"
        return name.replace("FMUState", "FMUstate").replace("fmi2Deserialize", "fmi2DeSerialize")

    def step_outputs(self) -> tuple:
        """The variables DoStep writes beside its status: none."""
        return ()

    def step_arguments(self, outputs: tuple) -> tuple:
        """What the raw DoStep takes after (component, t, h, noSetFMUStatePriorToCurrentPoint)."""
        return ()

    def asked(self, outputs: tuple) -> tuple | None:
        """(terminateSimulation, earlyReturn) of the last DoStep, or None where the standard has neither."""
        return None

    def transfer_tail(self, values: int) -> tuple:
        """What a raw Get or Set takes after its values: nothing."""
        return ()

    def instantiate(self, fmu, callbacks, log_message) -> None:
        """Instantiate ``fmu`` (FMPy's) with logging on: FMI 2.0 ``callbacks``, or FMI 3.0's ``log_message``."""
        fmu.instantiate(callbacks=callbacks, loggingOn=True)

    def initialize(self, call, start_time: float, stop_time: float) -> None:
        """Enter initialization mode, the experiment set up; ``call`` makes a checked call."""
        call("setupExperiment", None, start_time, stop_time)
        call("enterInitializationMode")

    def discard_details(self, fmu, outputs: tuple) -> tuple[bool, float | None]:
        """After DoStep returned Discard: (does the FMU ask to terminate, its last successful
        time), each from fmi2Get*Status where the FMU supports it."""
        results = []
        for getter, kind in (("getBooleanStatus", fmi2Terminated), ("getRealStatus", fmi2LastSuccessfulTime)):
            try:
                results.append(getattr(fmu, getter)(kind))
            except FMICallException:
                results.append(None)
        return bool(results[0]), results[1]

    def floats(self, call, vrs: list[int], count: int) -> list[float]:
        """The values of the Real variables ``vrs`` (``count`` values in all)."""
        return call("getReal", vrs)

    def ending(self, outputs: tuple, t: float) -> int:
        """What a DoStep returns to end the run at ``t`` as the FMU asked (a model exchange
        component's integration says it so): fmi2Discard, its terminate status said apart."""
        return Status.DISCARD

    def stepper(self, address: int, pointer: int, outputs: tuple) -> native.Stepper:
        """The C loop's record of a component's DoStep."""
        return native.Stepper(address, pointer)


class Fmi3(Fmi2):
    version = 3
    slave = FMU3Slave
    transfer_prototype, step_prototype = native.TRANSFER3, native.STEP3
    loop_flag = 1
    instantiate_function = "fmi3InstantiateCoSimulation"
    platform = fmpy.platform_tuple  # x86_64-linux, aarch64-linux, x86_64-windows, ...
    deserialize = "deserializeFMUState"

    def function_name(self, function: str) -> str:
        """The standard's name of FMPy's wrapper ``function``: "doStep" -> "fmi3DoStep"."""
        return f"fmi3{function[0].upper()}{function[1:]}"

    def step_outputs(self) -> tuple:
        """eventHandlingNeeded, terminateSimulation, earlyReturn, lastSuccessfulTime."""
        return (ctypes.c_bool(), ctypes.c_bool(), ctypes.c_bool(), ctypes.c_double())

    def step_arguments(self, outputs: tuple) -> tuple:
        return tuple(ctypes.byref(v) for v in outputs)

    def asked(self, outputs: tuple) -> tuple | None:
        return outputs[1:3]

    def transfer_tail(self, values: int) -> tuple:
        """The count of values (an array's elements each), which FMI 3.0 takes beside the count of value references."""
        return (ctypes.c_size_t(values),)

    def instantiate(self, fmu, callbacks, log_message) -> None:
        fmu.instantiate(loggingOn=True, logMessage=log_message)

    def initialize(self, call, start_time: float, stop_time: float) -> None:
        call("enterInitializationMode", None, start_time, stop_time)

    def discard_details(self, fmu, outputs: tuple) -> tuple[bool, float | None]:
        """From fmi3DoStep's own terminateSimulation and lastSuccessfulTime."""
        _, terminate, _, last = outputs
        return bool(terminate.value), last.value

    def floats(self, call, vrs: list[int], count: int) -> list[float]:
        return call("getFloat64", vrs, count)

    def ending(self, outputs: tuple, t: float) -> int:
        """fmi3OK with terminateSimulation and lastSuccessfulTime ``t`` in DoStep's outputs."""
        outputs[1].value, outputs[3].value = True, t
        return Status.OK

    def stepper(self, address: int, pointer: int, outputs: tuple) -> native.Stepper:
        return native.Stepper(address, pointer, 1, *(ctypes.addressof(v) for v in outputs))


class Fmi2ModelExchange(Fmi2):
    """FMI 2.0's model exchange interface: instantiated as a model, stepped by the master's
    integration (cosim/master/integration.py) through these names of its calls."""

    interface = "modelExchange"
    slave = FMU2Model
    update = "newDiscreteStates"  # FMPy's wrapper of the event iteration's call
    derivatives = "getDerivatives"


class Fmi3ModelExchange(Fmi3):
    """FMI 3.0's model exchange interface."""

    interface = "modelExchange"
    slave = FMU3Model
    instantiate_function = "fmi3InstantiateModelExchange"
    update = "updateDiscreteStates"
    derivatives = "getContinuousStateDerivatives"


STANDARDS = {2: Fmi2(), 3: Fmi3()}
MODEL_EXCHANGE = {2: Fmi2ModelExchange(), 3: Fmi3ModelExchange()}
