"""The speed of a sweep: eight points of the paper's loop (3 s at 1 ms each), in this process, in
two forked worker processes and in two spawned ones; and what a point costs beside its run.

    python benchmarks/bench_sweep.py [--repeat 5]

Figures are medians of --repeat, the variants interleaved.  The target (issue 24): two workers
take at most 0.7 of the time of one.  The per-point overhead is measured in one process: loading
the FMUs and instantiating them for the first point and for the later ones (the extraction and
the libraries are kept), against reusing the instances with fmi2Reset.
"""
from __future__ import annotations

import argparse
import statistics
import sys
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from cosim.master import Master
from cosim.master.component import Component
from cosim.paper.sweeps import PaperFigures
from cosim.paper.system import paper_system
from cosim.studies import distribute
from cosim.studies.points import grid, parse_vary
from cosim.studies.study import Study

VARY = ["plant.m2=1.5,1.8", "controller.k3[1]=15,20", "plant.payload_mass=2,3"]


def timed_study(system, workers: int, method: str | None) -> float:
    study = Study(system, grid([parse_vary(v) for v in VARY]), (PaperFigures(2.0),))
    chosen = distribute.start_method
    if method:
        distribute.start_method = lambda: method
    try:
        began = time.perf_counter()
        study.run(workers=workers)
        return time.perf_counter() - began
    finally:
        distribute.start_method = chosen


def overheads(system, points: int = 6) -> dict:
    """ms of load + instantiate + initialize for a fresh Master per point, the first and the later
    ones; and of fmi2Reset + initialize on instances kept between points."""
    fresh = []
    for _ in range(points):
        began = time.perf_counter()
        master = Master(system)
        master.initialize()
        fresh.append(1e3 * (time.perf_counter() - began))
        master.close()
    kept = [Component(name, path) for name, path in system.components.items()]
    for comp in kept:
        comp.instantiate(0.0, 3.0)
        comp.call("exitInitializationMode")
    reset = []
    for _ in range(points):
        began = time.perf_counter()
        for comp in kept:
            comp.call("reset")
            comp.call("setupExperiment", None, 0.0, 3.0)
            comp.call("enterInitializationMode")
            comp.call("exitInitializationMode")
        reset.append(1e3 * (time.perf_counter() - began))
    for comp in kept:
        comp.free()
    return {"first": fresh[0], "later": statistics.median(fresh[1:]), "reset": statistics.median(reset)}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeat", type=int, default=5)
    args = parser.parse_args()
    system = paper_system("apidsm")
    system.stop_time = 3.0
    variants = {"1 worker (this process)": (1, None), "2 workers, forked": (2, "fork"), "2 workers, spawned": (2, "spawn")}
    times: dict[str, list[float]] = {name: [] for name in variants}
    for _ in range(args.repeat):
        for name, (workers, method) in variants.items():
            times[name].append(timed_study(system, workers, method))
    one = statistics.median(times["1 worker (this process)"])
    print(f"eight points of 3 s (the paper's loop at 1 ms), median of {args.repeat}:")
    for name in variants:
        value = statistics.median(times[name])
        print(f"  {name:<26} {value:6.3f} s  {value / one:5.2f} of one worker")
    ratio = statistics.median(times["2 workers, forked"]) / one
    print(f"  target: 2 workers <= 0.70 of 1: {ratio:.2f} ({'met' if ratio <= 0.7 else 'NOT met'})")
    cost = overheads(system)
    run = one / 8
    print(f"per point: the run about {1e3 * run:.0f} ms; loading and instantiating: {cost['first']:.1f} ms for a process's first point, "
          f"{cost['later']:.1f} ms for the later ones (fresh instances), {cost['reset']:.1f} ms with fmi2Reset of kept instances")


if __name__ == "__main__":
    main()
