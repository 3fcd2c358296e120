"""Our FMUs on Windows under Wine (tests/wine.py): how close to Linux, what a first call costs,
what the self-contained FMUs weigh.

    python benchmarks/bench_windows.py [--repeat 7] [--json FILE]   (the Wine machines made)

windows vs linux       the paper's closed loop over 10 s in tests/native/loop_host.c built for
                       Windows, on the machine whose only CPython is 3.13, against FMPy on Linux:
                       the largest difference of q and of tau, and the rows equal to the bit
first instantiation    the whole process of tests/native/fmi_host.c built for Windows, started
                       with nothing set, that loads the plant FMU, instantiates and initializes it
                       and reads its outputs once; medians over --repeat runs (after one round
                       not counted), interleaved, each machine's Wine server kept up; Wine's
                       own start is measured around the same program given no FMU (it prints its
                       usage and ends) and printed beside
size                   the default and the self-contained FMUs, zipped
"""
from __future__ import annotations

import argparse
import json
import shutil
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

HERE = Path(__file__).resolve().parent
ROOT = HERE.parent
sys.path.insert(0, str(ROOT))
sys.path.insert(0, str(ROOT / "tests"))

import numpy as np  # noqa: E402
import wine  # noqa: E402
from fmpy import extract, read_model_description  # noqa: E402
from native_hosts import compile_host, fmpy_loop, native_loop  # noqa: E402

from cosim.toolchain.build import build_all  # noqa: E402


def timed(machine: str, argv: list) -> float:
    """One whole process, its output to /dev/null: Wine's services, which stay up with the kept
    server, inherit a pipe and would hold it open."""
    command = [wine.wine(), str(argv[0]), *(wine.windows_path(a) if str(a).startswith("/") else str(a) for a in argv[1:])]
    start = time.perf_counter()
    subprocess.run(command, env=wine.environment(machine), stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, check=False)
    return time.perf_counter() - start


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeat", type=int, default=7)
    parser.add_argument("--json", help="write the figures here too")
    args = parser.parse_args(argv)
    for machine in ("py313", "py311", "none"):
        reason = wine.why_not(machine)
        if reason:
            raise SystemExit(reason)
    figures = {}
    with tempfile.TemporaryDirectory(prefix="bench-windows-") as work:
        work = Path(work)
        hosts = {name: compile_host(work, name, "windows") for name in ("fmi_host", "loop_host")}
        default = {p.stem: p for p in build_all(work / "default", names=("TwoLinkArm", "APIDSMController"))}
        carried = {p.stem: p for p in build_all(work / "self-contained", names=("TwoLinkArm", "APIDSMController"), self_contained=True)}
        rows, done = native_loop(hosts["loop_host"], default["TwoLinkArm"], default["APIDSMController"], steps=10_000,
                                 runner=lambda a, cwd, folders: wine.run("py313", a, cwd=cwd))
        if done.returncode != 0:
            raise RuntimeError(done.stderr[-2000:])
        ours, reference = np.array(rows[0]), np.array(fmpy_loop(default["TwoLinkArm"], default["APIDSMController"], steps=10_000))
        figures["windows vs linux over 10 s: largest |q difference| [rad]"] = float(np.max(np.abs(ours[:, 1:3] - reference[:, 1:3])))
        figures["windows vs linux over 10 s: largest |tau difference| [N m]"] = float(np.max(np.abs(ours[:, 5:] - reference[:, 5:])))
        figures["rows equal to the bit [of 10001]"] = float(np.sum(np.all(ours == reference, axis=1)))
        unzipped = {kind: extract(str(fmus["TwoLinkArm"])) for kind, fmus in (("default", default), ("self-contained", carried))}
        md = read_model_description(str(default["TwoLinkArm"]))

        def start(kind):
            return [hosts["fmi_host"], unzipped[kind], "TwoLinkArm", md.guid, "0", "0.001", "o:0"]

        variants = {"Wine's own start (the host, no FMU) [ms]": ("py313", [hosts["fmi_host"]]),
                    "default, only CPython 3.13 (registered) [ms]": ("py313", start("default")),
                    "default, only CPython 3.11 (user folder) [ms]": ("py311", start("default")),
                    "self-contained, no CPython [ms]": ("none", start("self-contained"))}
        times = {name: [] for name in variants}
        machines = {machine for machine, _ in variants.values()}
        for machine in machines:  # each machine's Wine server stays up, as on Windows the system does
            wine.server(machine, keep=True)
        try:
            for _ in range(args.repeat + 1):
                for name, (machine, command) in variants.items():
                    times[name].append(timed(machine, command) * 1e3)
        finally:
            for machine in machines:
                wine.server(machine, keep=False)
        times = {name: t[1:] for name, t in times.items()}  # the first round warms Wine's caches
        figures.update({name: statistics.median(t) for name, t in times.items()})
        for kind, fmus in (("default", default), ("self-contained", carried)):
            for name, path in fmus.items():
                figures[f"size, {kind} {name} [MB]"] = path.stat().st_size / 1e6
        for folder in unzipped.values():
            shutil.rmtree(folder, ignore_errors=True)
    width = max(map(len, figures))
    for name, value in figures.items():
        print(f"{name:<{width}}  {value:.4g}")
    if args.json:
        Path(args.json).write_text(json.dumps(figures, indent=2) + "\n")
    return 0


if __name__ == "__main__":
    sys.exit(main())
