"""What a model exchange component costs a run, against the same FMU's co-simulation interface.

    python benchmarks/bench_model_exchange.py [--repeat 5] [--stop-time 10] [--step 1e-3]

The Reference FMUs (built from tests/reference_fmus with the machine's C compiler, both
interfaces in one FMU) run alone for ``--stop-time`` s at ``--step``: through their co-simulation
interface (their own fixed-step Euler in C), and through their model exchange interface
integrated by the master with each solver; each in the C loop and in the Python loop, the
variants interleaved run by run.  Prints each variant's median run() time per communication step
(µs) and its ratio to the co-simulation interface in the same loop.
"""
from __future__ import annotations

import argparse
import statistics
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path[:0] = [str(ROOT), str(ROOT / "tests")]

MODELS = ("Dahlquist", "VanDerPol", "BouncingBall")
VARIANTS = (("cs", None), ("me", "euler"), ("me", "rk4"), ("me", "cvode"))


def timed(path: str, interface: str, solver: str | None, native: bool, stop: float, step: float) -> float:
    from cosim.master import Master, System

    system = System({"m": path}, [], stop_time=stop, step=step, interfaces={"m": interface}, solvers={"m": solver} if solver else {})
    with Master(system, native=native) as master:
        master.initialize()
        began = time.perf_counter()
        master.run(keep_rows=False)
        return time.perf_counter() - began


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeat", type=int, default=5)
    parser.add_argument("--stop-time", type=float, default=10.0)
    parser.add_argument("--step", type=float, default=1e-3)
    args = parser.parse_args()

    import pytest  # reference_build skips through pytest when there is no C compiler
    import reference_build

    try:
        fmus = {model: str(reference_build.built(model, 2)) for model in MODELS}
    except pytest.skip.Exception as exc:
        print(f"cannot build the Reference FMUs: {exc}")
        return 1
    steps = round(args.stop_time / args.step)
    times: dict = {}
    for _ in range(args.repeat):
        for model in MODELS:
            for loop in ("C", "Python"):
                for interface, solver in VARIANTS:
                    key = (model, loop, interface, solver)
                    times.setdefault(key, []).append(timed(fmus[model], interface, solver, loop == "C", args.stop_time, args.step))
    print(f"{steps} communication steps of {args.step:g} s, median of {args.repeat} interleaved runs, µs per step:")
    print(f"{'model':<13}{'loop':<8}{'interface':<18}{'µs/step':>9}{'÷ cs':>8}")
    for model in MODELS:
        for loop in ("C", "Python"):
            base = statistics.median(times[(model, loop, "cs", None)])
            for interface, solver in VARIANTS:
                median = statistics.median(times[(model, loop, interface, solver)])
                label = "co-simulation" if interface == "cs" else f"me, {solver}"
                print(f"{model:<13}{loop:<8}{label:<18}{median / steps * 1e6:>9.2f}{median / base:>8.1f}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
