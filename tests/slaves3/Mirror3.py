"""Mirror3: a PythonFMU3 slave of the tests (FMI 3.0, built and run by PythonFMU3 itself, not by
our toolchain).  Each input of the types PythonFMU3 offers (Float64, Int32, Int64, UInt64,
Boolean, String) is copied to its output at every step: the output after a step is the input at
the step's start.  No array: PythonFMU3 0.3.4 sets arrays with ``reshape(newshape=...)``, which
NumPy 2.1 removed (measured: fmi3SetFloat64 of an array returns fmi3Fatal); tests/native/types3.c
has the array."""
from pythonfmu3 import Boolean, Float64, Fmi3Causality, Fmi3Slave, Fmi3Variability, Int32, Int64, String, UInt64
from pythonfmu3.enums import Fmi3Initial

SCALARS = ((Float64, "x", 0.0), (Int32, "n", 0), (Int64, "big", 0), (UInt64, "count", 0), (Boolean, "flag", False), (String, "text", ""))


class Mirror3(Fmi3Slave):
    description = "copies each input to its output, a step later"

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        self.time = 0.0
        self.register_variable(Float64("time", causality=Fmi3Causality.independent, variability=Fmi3Variability.continuous))
        for kind, name, start in SCALARS:
            variability = Fmi3Variability.continuous if kind is Float64 else Fmi3Variability.discrete
            for side, causality in (("in", Fmi3Causality.input), ("out", Fmi3Causality.output)):
                setattr(self, f"{name}_{side}", start)
                initial = {"initial": Fmi3Initial.exact} if side == "out" else {}
                self.register_variable(kind(f"{name}_{side}", causality=causality, variability=variability, start=start, **initial))

    def do_step(self, current_time, step_size):
        for _, name, _ in SCALARS:
            setattr(self, f"{name}_out", getattr(self, f"{name}_in"))
        self.time = current_time + step_size
        return True
