"""What a user's first call costs: the command line's start against FMPy's import, default FMUs
against self-contained ones in a native host, and what each FMU weighs.

    python benchmarks/bench_start.py [--repeat 7] [--pairs 21] [--only cli|fmus] [--json FILE]

command line          `cosim run --stop-time 0.001` (the console script, the paper's system from the
                      per-user cache, one step) against `python -c "import fmpy"`, the floor of any
                      FMPy-based start; --pairs pairs run one after the other, the medians and their
                      ratio (target, issue 30: at most 1.3).  Run as an installation runs them, with
                      bytecode written (PYTHONDONTWRITEBYTECODE removed) and warmed once.  Then
                      where the command's time goes, in process: the imports, the parser, the
                      paper's system, the run itself; and the same run ended by the interpreter's
                      teardown of its modules rather than cosim.cli.run's quick exit

first instantiation   the whole process of a native host (tests/native/fmi_host.c, started with
                      nothing set) that loads the plant FMU, instantiates it, initializes it and
                      reads its outputs once: loading the FMU's library, finding and starting a
                      Python, importing the slave.  Median over --repeat runs, the variants
                      interleaved run by run:
                        default         this machine's CPython (the build's)
                        default 3.12    a machine whose only CPython is 3.12 (/usr/local)
                        self-contained  this machine, the FMU's own CPython
                        self-contained, no CPython   a machine without any CPython
                      (the imitated machines need root: tests/machines.py; their own cost,
                      unshare and the mounts, is measured around `true` and printed)
size                  each FMU's archive, and the glibc its Linux binaries need

Target (issue 20): a self-contained FMU at most 16 MB.
"""
from __future__ import annotations

import argparse
import json
import os
import statistics
import subprocess
import sys
import tempfile
import time
import zipfile
from pathlib import Path

HERE = Path(__file__).resolve().parent
ROOT = HERE.parent
sys.path.insert(0, str(ROOT))
sys.path.insert(0, str(ROOT / "tests"))

import machines  # noqa: E402
from fmpy import extract, read_model_description  # noqa: E402
from native_hosts import compile_host  # noqa: E402

from cosim.toolchain.build import build_all  # noqa: E402
from cosim.toolchain.hostenv import glibc_floor  # noqa: E402


def first_instantiation(host: Path, unzipped: str, md, machine: dict | None) -> float:
    argv = [str(host), unzipped, md.coSimulation.modelIdentifier, md.guid, "0", "0.001", "o:0"]
    if machine is not None:
        argv = machines.command(argv, **machine)
    start = time.perf_counter()
    subprocess.run(argv, env={} if machine is None else None, check=True, capture_output=True, cwd=unzipped)
    return time.perf_counter() - start


PHASES = """
import time; began = time.perf_counter()
import contextlib, io, sys
marks = []
import fmpy; marks.append(("import fmpy", time.perf_counter()))
import cosim.cli; marks.append(("import cosim.cli", time.perf_counter()))
args = vars(cosim.cli.build_parser(["run"]).parse_args(["run", "--stop-time", "0.001"])); marks.append(("the parser", time.perf_counter()))
from cosim.master.ssp import open_system; from cosim.paper.report import comparison_table
from cosim.commands.common import configure, paper_system_in, supervised_run; marks.append(("the run's imports", time.perf_counter()))
system = paper_system_in("apidsm", None); marks.append(("the paper's system (the cache's FMUs)", time.perf_counter()))
system = configure(system, 0.001, None, [])
with contextlib.redirect_stdout(io.StringIO()):
    supervised_run(system, "ordered-jacobi", None, True, None, 1, None, keep_rows=False)
marks.append(("loading, instantiating, one step, freeing", time.perf_counter()))
print(" ".join(f"{(t - t0) * 1e3:.3f}" for t0, t in zip([began] + [t for _, t in marks], [t for _, t in marks])))
print("|".join(name for name, _ in marks))
"""


def command_line_start(pairs: int) -> dict:
    env = {k: v for k, v in os.environ.items() if k != "PYTHONDONTWRITEBYTECODE"}
    cosim = Path(sys.executable).with_name("cosim")
    ours, fmpy_import = [cosim, "run", "--stop-time", "0.001"], [sys.executable, "-c", "import fmpy"]
    teardown = [sys.executable, "-c", "import sys; from cosim.cli import main; sys.exit(main(['run', '--stop-time', '0.001']))"]
    with tempfile.TemporaryDirectory(prefix="bench-start-cli-") as work:
        for argv in (ours, fmpy_import, teardown):  # bytecode written, the FMUs in the cache
            subprocess.run(argv, check=True, capture_output=True, cwd=work, env=env)
        times = {"cosim run --stop-time 0.001": [], 'python -c "import fmpy"': [], "the same run, with the interpreter's teardown": []}
        for _ in range(pairs):
            for name, argv in zip(times, (ours, fmpy_import, teardown)):
                start = time.perf_counter()
                subprocess.run(argv, check=True, capture_output=True, cwd=work, env=env)
                times[name].append(time.perf_counter() - start)
        phases = []
        for _ in range(pairs):
            out = subprocess.run([sys.executable, "-c", PHASES], check=True, capture_output=True, text=True, cwd=work, env=env).stdout
            values, names = out.splitlines()
            phases.append([float(v) for v in values.split()])
    ours_s, theirs_s, _ = (statistics.median(t) for t in times.values())
    return {"whole process, s (median)": {name: statistics.median(t) for name, t in times.items()},
            "ratio of the medians": ours_s / theirs_s,
            "median of the ratios of the pairs": statistics.median(a / b for a, b in zip(*list(times.values())[:2])),
            "in process, ms (median)": dict(zip(names.split("|"), (statistics.median(p[i] for p in phases) for i in range(len(phases[0])))))}


def print_command_line(figures: dict, pairs: int) -> None:
    print(f"the command line's start, whole processes, {pairs} interleaved pairs (medians):")
    for name, seconds in figures["whole process, s (median)"].items():
        print(f"  {name:46s} {seconds * 1e3:7.1f} ms")
    print(f"  ratio {figures['ratio of the medians']:.2f} (median of the pairs' ratios {figures['median of the ratios of the pairs']:.2f}; "
          "target <= 1.3)")
    print("  in process (medians), each after the one before:")
    for name, ms in figures["in process, ms (median)"].items():
        print(f"    {name:44s} {ms:6.1f} ms")


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeat", type=int, default=7)
    parser.add_argument("--pairs", type=int, default=21, help="interleaved pairs of the command line's start")
    parser.add_argument("--only", choices=("cli", "fmus"), help="only the command line's start, or only the FMUs' first instantiation")
    parser.add_argument("--json", help="write the figures here too")
    args = parser.parse_args(argv)
    figures = {}
    if args.only != "fmus":
        figures["command line"] = command_line_start(args.pairs)
        print_command_line(figures["command line"], args.pairs)
    if args.only != "cli":
        figures.update(fmus_start(args.repeat))
    if args.json:
        Path(args.json).write_text(json.dumps(figures, indent=2))
    return 0


def fmus_start(repeat: int) -> dict:
    with tempfile.TemporaryDirectory(prefix="bench-start-") as work:
        work = Path(work)
        default = {p.stem: p for p in build_all(work / "default")}
        carried = {p.stem: p for p in build_all(work / "self-contained", self_contained=True)}
        host = compile_host(work, "fmi_host")
        imitated = machines.why_not() is None and machines.python_prefix("3.12") is not None
        variants = {"default": (default, None), "self-contained": (carried, None)}
        if imitated:
            variants["default 3.12"] = (default, {"keep": "3.12", "way": "usr-local"})
            variants["self-contained, no CPython"] = (carried, {"keep": None})
        unzipped = {name: (extract(str(fmus["TwoLinkArm"]), unzipdir=str(work / name.replace(" ", "_").replace(",", ""))),
                           read_model_description(str(fmus["TwoLinkArm"]))) for name, (fmus, _) in variants.items()}
        times = {name: [] for name in variants}
        overhead = []
        for _ in range(repeat):
            for name, (_, machine) in variants.items():
                times[name].append(first_instantiation(host, *unzipped[name], machine))
            if imitated:
                start = time.perf_counter()
                subprocess.run(machines.command(["true"]), check=True)
                overhead.append(time.perf_counter() - start)
        figures = {"first instantiation, s (median)": {name: statistics.median(t) for name, t in times.items()}}
        sizes = {}
        for kind, fmus in (("default", default), ("self-contained", carried)):
            for name, path in fmus.items():
                with zipfile.ZipFile(path) as z:
                    floor = glibc_floor({n: z.read(n) for n in z.namelist() if n.startswith("binaries/linux64/")})
                sizes[f"{kind} {name}"] = {"MB": path.stat().st_size / 1e6, "glibc": floor}
        figures["size"] = sizes
    base = figures["first instantiation, s (median)"]["default"]
    print(f"first instantiation of TwoLinkArm.fmu in a native host, whole process, median of {repeat}:")
    for name, seconds in figures["first instantiation, s (median)"].items():
        print(f"  {name:28s} {seconds * 1e3:7.1f} ms   {seconds / base:5.2f}x default")
    if imitated:
        print(f"  (an imitated machine's own cost, unshare and mounts around `true`: {statistics.median(overhead) * 1e3:.1f} ms)")
    else:
        print("  (the imitated machines need root, unshare and pyenv's CPython 3.12: not measured)")
    print("size of each FMU (zipped), and the glibc its Linux binaries need (target: self-contained <= 16 MB):")
    for name, row in sizes.items():
        print(f"  {name:36s} {row['MB']:6.2f} MB   glibc {row['glibc']}")
    return figures


if __name__ == "__main__":
    sys.exit(main())
