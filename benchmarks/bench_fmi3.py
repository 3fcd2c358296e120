"""The cost of FMI 3.0 against FMI 2.0: the paper's loop (APIDSM, 1 ms step) in our master on FMI
2.0 FMUs, on FMI 3.0 FMUs and on a mixed pair, with the C loop and with the Python loop.

    python benchmarks/bench_fmi3.py [--repeat 7] [--stop-time 3]

Each figure is the median of --repeat runs of ``Master.run()`` (FMUs already loaded), the
variants interleaved run by run so that they see the same machine; per communication step, and
as a ratio to FMI 2.0 with the same loop.
"""
from __future__ import annotations

import argparse
import statistics
import sys
import tempfile
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from cosim.master import Master
from cosim.master.system import System
from cosim.paper.system import paper_connections
from cosim.toolchain.build import build_all

VARIANTS = {"FMI 2.0": (2, 2), "FMI 3.0": (3, 3), "3.0 plant, 2.0 controller": (3, 2)}


def run_once(folders: dict[int, Path], plant: int, controller: int, stop: float, native: bool) -> float:
    system = System(components={"plant": str(folders[plant] / "TwoLinkArm.fmu"), "controller": str(folders[controller] / "APIDSMController.fmu")},
                    connections=paper_connections(), stop_time=stop, step=1e-3)
    with Master(system, native=native) as master:
        master.initialize()
        began = time.perf_counter()
        master.run(keep_rows=False)
        return time.perf_counter() - began


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeat", type=int, default=7)
    parser.add_argument("--stop-time", type=float, default=3.0)
    args = parser.parse_args()
    steps = round(args.stop_time / 1e-3)
    with tempfile.TemporaryDirectory(prefix="bench-fmi3-") as work:
        folders = {v: Path(work, f"fmi{v}") for v in (2, 3)}
        for version, folder in folders.items():
            build_all(folder, names=("TwoLinkArm", "APIDSMController"), fmi_version=version)
        times: dict[tuple[str, bool], list[float]] = {}
        for _ in range(args.repeat):
            for label, (plant, controller) in VARIANTS.items():
                for native in (True, False):
                    times.setdefault((label, native), []).append(run_once(folders, plant, controller, args.stop_time, native))
    print(f"the paper's loop, {steps} steps, median of {args.repeat} (us per step; ratio to FMI 2.0 with the same loop)")
    for native in (True, False):
        base = statistics.median(times[("FMI 2.0", native)])
        for label in VARIANTS:
            value = statistics.median(times[(label, native)])
            print(f"  {'C loop' if native else 'Python loop':<12} {label:<27} {1e6 * value / steps:7.2f}  {value / base:5.2f}")


if __name__ == "__main__":
    main()
