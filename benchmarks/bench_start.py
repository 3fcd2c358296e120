"""What a user's first call costs, default FMUs against self-contained ones, and what each weighs.

    python benchmarks/bench_start.py [--repeat 7] [--json FILE]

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


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeat", type=int, default=7)
    parser.add_argument("--json", help="write the figures here too")
    args = parser.parse_args(argv)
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
        for _ in range(args.repeat):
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
    print(f"first instantiation of TwoLinkArm.fmu in a native host, whole process, median of {args.repeat}:")
    for name, seconds in figures["first instantiation, s (median)"].items():
        print(f"  {name:28s} {seconds * 1e3:7.1f} ms   {seconds / base:5.2f}x default")
    if imitated:
        print(f"  (an imitated machine's own cost, unshare and mounts around `true`: {statistics.median(overhead) * 1e3:.1f} ms)")
    else:
        print("  (the imitated machines need root, unshare and pyenv's CPython 3.12: not measured)")
    print("size of each FMU (zipped), and the glibc its Linux binaries need (target: self-contained <= 16 MB):")
    for name, row in sizes.items():
        print(f"  {name:36s} {row['MB']:6.2f} MB   glibc {row['glibc']}")
    if args.json:
        Path(args.json).write_text(json.dumps(figures, indent=2))
    return 0


if __name__ == "__main__":
    sys.exit(main())
