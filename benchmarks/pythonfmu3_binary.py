"""What PythonFMU3's own binary (pythonfmu3 on the package index) does against the guarantees our
FMI 3.0 FMUs give: measured, one line each.  Run: python benchmarks/pythonfmu3_binary.py

Each check builds a small PythonFMU3 slave with PythonFMU3's builder (so with its binary) and
runs it where our FMUs run: a native host started with nothing set (fmusim under ``env -i``),
the same host given a libpython by hand (LD_PRELOAD), FMPy in a process of its own, a slave
raising in its step with the instance freed afterwards, refused input.
"""
from __future__ import annotations

import subprocess
import sys
import sysconfig
import tempfile
import textwrap
from pathlib import Path

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE.parent / "tests"))

from fmi_helpers import shared_tool  # noqa: E402

RAISING = textwrap.dedent('''
    from pythonfmu3 import Fmi3Causality, Fmi3Slave, Fmi3Variability, Float64

    class Raising3(Fmi3Slave):
        def __init__(self, **kwargs):
            super().__init__(**kwargs)
            self.time = 0.0
            self.x = 0.0
            self.register_variable(Float64("time", causality=Fmi3Causality.independent, variability=Fmi3Variability.continuous))
            self.register_variable(Float64("x", causality=Fmi3Causality.input, variability=Fmi3Variability.continuous, start=0.0))

        def do_step(self, current_time, step_size):
            raise RuntimeError("a bug in the slave")
''')

IN_PROCESS = textwrap.dedent('''
    import gc, sys, math
    from fmpy import read_model_description, extract
    from fmpy.fmi1 import FMICallException
    from fmpy.fmi3 import FMU3Slave
    path = sys.argv[1]
    md = read_model_description(path)
    fmu = FMU3Slave(guid=md.guid, unzipDirectory=extract(path), modelIdentifier=md.coSimulation.modelIdentifier, instanceName="i")
    said = []
    fmu.instantiate(loggingOn=True, logMessage=lambda e, s, c, m: said.append((s, m.decode())))
    fmu.enterInitializationMode(startTime=0.0); fmu.exitInitializationMode()
    if sys.argv[2] == "nan":
        fmu.setFloat64([md.modelVariables[1].valueReference], [math.nan])
        print("setFloat64(NaN) returned fmi3OK: the input is taken")
    else:
        try:
            fmu.doStep(0.0, 0.1)
        except FMICallException as exc:
            print(f"the exception became status {exc.status} ({['OK','Warning','Discard','Error','Fatal'][exc.status]}): {said[-1][1][:60]!r}")
        fmu.freeInstance()
        gc.collect()
        [dict(a=list(range(10))) for _ in range(10_000)]
        gc.collect()
        print("freeing the instance afterwards: the process lives on")
''')


def line(label: str, done: subprocess.CompletedProcess) -> str:
    said = [s[:160] for s in (done.stdout + done.stderr).strip().splitlines()]
    return f"{label}: exit {done.returncode}; {'; '.join(said[-2:]) if said else '(nothing said)'}"


def main() -> None:
    from pythonfmu3 import __version__
    from pythonfmu3.builder import FmuBuilder

    fmusim = shared_tool("fmusim")
    print(f"PythonFMU3 {__version__}, its binary, on CPython {sys.version.split()[0]}")
    with tempfile.TemporaryDirectory(prefix="pythonfmu3-") as work:
        work = Path(work)
        mirror = Path(FmuBuilder.build_FMU(HERE.parent / "tests" / "slaves3" / "Mirror3.py", dest=work))
        (work / "Raising3.py").write_text(RAISING)
        raising = Path(FmuBuilder.build_FMU(work / "Raising3.py", dest=work))
        if fmusim.exists():
            argv = [str(fmusim), "--interface-type", "cs", "--stop-time", "0.3", "--output-file", "out.csv", str(mirror)]
            # TMPDIR only, so that fmusim's own extraction folder (left behind when it fails) goes with ours
            bare = ["env", "-i", f"TMPDIR={work}"]
            print(line("fmusim, nothing set (env -i)", subprocess.run([*bare, *argv], cwd=work, capture_output=True, text=True)))
            libpython = Path(sysconfig.get_config_var("LIBDIR")) / sysconfig.get_config_var("INSTSONAME")
            preload = subprocess.run([*bare, f"LD_PRELOAD={libpython}", *argv], cwd=work, capture_output=True, text=True)
            print(line(f"fmusim given {libpython.name} by LD_PRELOAD", preload))
        else:
            print(f"fmusim: not here ({fmusim})")
        for label, fmu, mode in (("FMPy, a slave that raises in do_step", raising, "raise"), ("FMPy, a NaN input", mirror, "nan")):
            print(line(label, subprocess.run([sys.executable, "-c", IN_PROCESS, str(fmu), mode], capture_output=True, text=True)))
        names = sorted({n.split("/")[1] for n in __import__("zipfile").ZipFile(mirror).namelist() if n.startswith("resources/")
                        and n.count("/") > 1})
        print(f"packages the FMU bundles under their plain names: {', '.join(names)} (a second FMU of another PythonFMU3 "
              "version in the process runs the first one's)")


if __name__ == "__main__":
    main()
