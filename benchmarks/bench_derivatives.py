"""What our model exchange interface costs a host: a derivative call through our FMI 2.0 front
against the Modelica Reference FMUs' C, and a whole model exchange run of the plant in FMPy
against its co-simulation run.

    python benchmarks/bench_derivatives.py [--repeat 5] [--calls 20000]

Each FMU is instantiated for model exchange by FMPy in this process and initialized; then, by
ctypes on the raw C functions (no FMPy wrapper in the way): ``fmi2GetDerivatives`` alone, and an
evaluation as a solver makes one (``fmi2SetTime``, ``fmi2SetContinuousStates``,
``fmi2GetDerivatives``), each ``--calls`` times, µs per call.  Our plant (TwoLinkArm, four
states, its arm's dynamics in Python) against the Reference VanDerPol (two states, C), built
from tests/reference_fmus with the machine's C compiler.  Then fmpy.simulate_fmu of the plant,
10 s with constant torques, output every 1 ms: its model exchange interface under FMPy's CVODE
(rtol 1e-5, its default) against its co-simulation interface.  Medians of ``--repeat``
interleaved runs.
"""
from __future__ import annotations

import argparse
import ctypes
import statistics
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path[:0] = [str(ROOT), str(ROOT / "tests")]


def per_call(path: str, calls: int) -> tuple[float, float]:
    """(µs per fmi2GetDerivatives, µs per SetTime + SetContinuousStates + GetDerivatives) of the FMU at ``path``."""
    import fmpy
    from fmpy.fmi2 import FMU2Model

    md = fmpy.read_model_description(path)
    fmu = FMU2Model(guid=md.guid, unzipDirectory=fmpy.extract(path), modelIdentifier=md.modelExchange.modelIdentifier, instanceName="b")
    fmu.instantiate()
    fmu.setupExperiment(startTime=0.0)
    fmu.enterInitializationMode()
    fmu.exitInitializationMode()
    fmu.newDiscreteStates()
    fmu.enterContinuousTimeMode()
    n = md.numberOfContinuousStates
    x, dx = (ctypes.c_double * n)(), (ctypes.c_double * n)()
    fmu.getContinuousStates(x, n)
    c, size, now = ctypes.c_void_p(fmu.component), ctypes.c_size_t(n), ctypes.c_double(0.1)
    get, set_time, set_states = fmu.dll.fmi2GetDerivatives, fmu.dll.fmi2SetTime, fmu.dll.fmi2SetContinuousStates
    began = time.perf_counter()
    for _ in range(calls):
        get(c, dx, size)
    alone = time.perf_counter() - began
    began = time.perf_counter()
    for _ in range(calls):
        set_time(c, now)
        set_states(c, x, size)
        get(c, dx, size)
    evaluation = time.perf_counter() - began
    fmu.terminate()
    fmu.freeInstance()
    return alone / calls * 1e6, evaluation / calls * 1e6


def whole_run(path: str, interface: str) -> float:
    import fmpy

    began = time.perf_counter()
    fmpy.simulate_fmu(path, fmi_type=interface, stop_time=10.0, output_interval=1e-3, start_values={"tau[1]": 20.0, "tau[2]": 6.0})
    return time.perf_counter() - began


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeat", type=int, default=5)
    parser.add_argument("--calls", type=int, default=20000)
    args = parser.parse_args()

    import pytest  # reference_build skips through pytest when there is no C compiler
    import reference_build

    from cosim.toolchain.build import build_all

    try:
        vdp = str(reference_build.built("VanDerPol", 2))
    except pytest.skip.Exception as exc:
        print(f"cannot build the Reference FMUs: {exc}")
        return 1
    (plant,) = build_all(tempfile.mkdtemp(prefix="bench-derivatives-"), names=("TwoLinkArm",))
    plant = str(plant)
    calls: dict = {"TwoLinkArm": [], "VanDerPol": []}
    runs: dict = {"ModelExchange": [], "CoSimulation": []}
    for _ in range(args.repeat):
        for name, path in (("TwoLinkArm", plant), ("VanDerPol", vdp)):
            calls[name].append(per_call(path, args.calls))
        for interface in runs:
            runs[interface].append(whole_run(plant, interface))
    print(f"µs per call, median of {args.repeat} interleaved runs of {args.calls} calls:")
    print(f"{'FMU':<12}{'GetDerivatives':>16}{'SetTime+SetStates+GetDerivatives':>36}")
    for name, measured in calls.items():
        print(f"{name:<12}{statistics.median(m[0] for m in measured):>16.2f}{statistics.median(m[1] for m in measured):>36.2f}")
    me, cs = (statistics.median(runs[k]) for k in ("ModelExchange", "CoSimulation"))
    print(f"fmpy.simulate_fmu of the plant, 10 s, output every 1 ms: model exchange (CVODE) {me:.3f} s, "
          f"co-simulation {cs:.3f} s, ratio {me / cs:.2f}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
