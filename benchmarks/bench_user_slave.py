"""The per-call cost of a user's pythonfmu slave through our libraries (cosim build-fmu) against
pythonfmu's own library (a plain pythonfmu build), with a slave that does nothing and with the
paper's controller.

    python benchmarks/bench_user_slave.py [--repeat 7] [--steps 20000]

Each figure is the median over --repeat runs of the time per communication step, the variants
interleaved run by run, each run a fresh process that loads one FMU through FMPy's ctypes
functions and makes, per step, the calls a master makes: fmi2SetReal of the inputs, fmi2DoStep,
fmi2GetReal of the outputs (three calls).

  nothing    a pythonfmu Fmi2Slave with one Real input and one output whose do_step returns True:
             the libraries' own cost
  APIDSM     the paper's controller (4 inputs, 8 outputs), our FMU on our libraries against the
             same FMU on pythonfmu's library (on_pythonfmus_library in tests/fmi_helpers.py)
"""
from __future__ import annotations

import argparse
import json
import statistics
import subprocess
import sys
import tempfile
from pathlib import Path

HERE = Path(__file__).resolve().parent
ROOT = HERE.parent
sys.path.insert(0, str(ROOT))
sys.path.insert(0, str(ROOT / "tests"))

NOTHING = '''
from pythonfmu import Fmi2Causality, Fmi2Slave, Real


class Nothing(Fmi2Slave):
    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        self.u = 0.0
        self.y = 0.0
        self.register_variable(Real("u", causality=Fmi2Causality.input))
        self.register_variable(Real("y", causality=Fmi2Causality.output))

    def do_step(self, current_time, step_size):
        return True
'''

RUN = r'''
import ctypes, json, sys, time
from fmpy import extract, read_model_description
from fmpy.fmi2 import FMU2Slave
path, steps = sys.argv[1], int(sys.argv[2])
md = read_model_description(path)
inputs = [v.valueReference for v in md.modelVariables if v.causality == "input" and v.type == "Real"]
outputs = [v.valueReference for v in md.modelVariables if v.causality == "output" and v.type == "Real"]
fmu = FMU2Slave(guid=md.guid, unzipDirectory=extract(path), modelIdentifier=md.coSimulation.modelIdentifier, instanceName="b")
fmu.instantiate()
fmu.setupExperiment(startTime=0.0)
fmu.enterInitializationMode()
fmu.exitInitializationMode()
vi, vo = (ctypes.c_uint * len(inputs))(*inputs), (ctypes.c_uint * len(outputs))(*outputs)
xi, xo = (ctypes.c_double * len(inputs))(*[0.1] * len(inputs)), (ctypes.c_double * len(outputs))()
set_real, do_step, get_real, c = fmu.dll.fmi2SetReal, fmu.dll.fmi2DoStep, fmu.dll.fmi2GetReal, fmu.component
do_step.argtypes = [ctypes.c_void_p, ctypes.c_double, ctypes.c_double, ctypes.c_int]
h = 1e-3
start = time.perf_counter()
for k in range(steps):
    if set_real(c, vi, len(inputs), xi) > 1 or do_step(c, k * h, h, 1) > 1 or get_real(c, vo, len(outputs), xo) > 1:
        raise SystemExit(f"a call failed at step {k}")
seconds = time.perf_counter() - start
print(json.dumps({"us_per_step": 1e6 * seconds / steps}))
'''


def pythonfmu_build(script: Path, out: Path) -> Path:
    """A plain pythonfmu build (its own library), in a process of its own."""
    code = ("import sys; from pythonfmu.builder import FmuBuilder; "
            "print(FmuBuilder.build_FMU(sys.argv[1], dest=sys.argv[2]))")
    done = subprocess.run([sys.executable, "-c", code, str(script), str(out)], capture_output=True, text=True, check=True)
    return Path(done.stdout.strip().splitlines()[-1])


def per_step(fmu: Path, steps: int) -> float:
    done = subprocess.run([sys.executable, "-c", RUN, str(fmu), str(steps)], capture_output=True, text=True)
    if done.returncode != 0:
        raise SystemExit(f"{fmu.name}: {done.stderr.strip().splitlines()[-1:] or done.returncode}")
    return json.loads(done.stdout.strip().splitlines()[-1])["us_per_step"]


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeat", type=int, default=7)
    parser.add_argument("--steps", type=int, default=20000)
    args = parser.parse_args(argv)
    from fmi_helpers import on_pythonfmus_library

    from cosim.toolchain.build import build_all
    from cosim.toolchain.user import build_user_fmu

    with tempfile.TemporaryDirectory(prefix="cosim-bench-user-") as work:
        work = Path(work)
        script = work / "Nothing.py"
        script.write_text(NOTHING)
        ours_folder, theirs_folder = work / "ours", work / "theirs"
        ours_folder.mkdir()
        theirs_folder.mkdir()
        controller = next(p for p in build_all(ours_folder) if p.stem == "APIDSMController")
        variants = {
            ("nothing", "ours"): build_user_fmu(script, [], ours_folder),
            ("nothing", "pythonfmu"): pythonfmu_build(script, theirs_folder),
            ("APIDSM", "ours"): controller,
            ("APIDSM", "pythonfmu"): on_pythonfmus_library(controller, theirs_folder),
        }
        times = {key: [] for key in variants}
        for _ in range(args.repeat):
            for key, fmu in variants.items():
                times[key].append(per_step(fmu, args.steps))
    print(f"per communication step (set inputs, step, get outputs), median of {args.repeat} runs of {args.steps} steps:")
    for slave in ("nothing", "APIDSM"):
        ours, theirs = (statistics.median(times[slave, lib]) for lib in ("ours", "pythonfmu"))
        print(f"  {slave:8s} ours {ours:7.2f} us   pythonfmu's library {theirs:7.2f} us   ratio {theirs / ours:5.2f}x")
    return 0


if __name__ == "__main__":
    sys.exit(main())
