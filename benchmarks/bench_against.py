"""This tree's master against another commit's, on the paper's scenario, interleaved run by run.

    python benchmarks/bench_against.py REF [--repeat 9] [--stop-time 10]

REF is any commit (a hash, a tag, HEAD~3).  Its tree is checked out in a temporary folder (git
worktree) and each variant's run() of the paper's loop (APIDSM, 1 ms) is timed in a process of
its own, with the C loop and with the Python loop, the two trees alternating so that they see the
same machine; prints the medians and the ratio this / REF (below 1: this tree is faster), and the
fastest runs' (a noisy machine slows some runs by half: the fastest are what each tree can do).  The
FMUs are each tree's own build, from its own sources.
"""
from __future__ import annotations

import argparse
import json
import os
import shutil
import statistics
import subprocess
import sys
import tempfile
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]

TIMING = r"""
import json, sys, time
from cosim.master import Master
from cosim.paper.system import paper_system
stop, native = float(sys.argv[1]), sys.argv[2] == "c"
system = paper_system("apidsm").override(stop_time=stop)
with Master(system, native=native) as master:
    master.initialize()
    began = time.perf_counter()
    result = master.run()
    elapsed = time.perf_counter() - began
print(json.dumps({"seconds": elapsed, "rows": len(result.rows), "last": list(result.rows[-1])}))
"""


def timed(tree: Path, cache: Path, stop: float, loop: str) -> dict:
    env = {**os.environ, "PYTHONPATH": str(tree), "XDG_CACHE_HOME": str(cache)}
    env.pop("PYTHONDONTWRITEBYTECODE", None)
    done = subprocess.run([sys.executable, "-c", TIMING, str(stop), loop], cwd=tree, env=env, capture_output=True, text=True, check=True)
    return json.loads(done.stdout.strip().splitlines()[-1])


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("ref")
    parser.add_argument("--repeat", type=int, default=9)
    parser.add_argument("--stop-time", type=float, default=10.0)
    args = parser.parse_args()
    work = Path(tempfile.mkdtemp(prefix="cosim-against-"))
    other = work / "tree"
    subprocess.run(["git", "worktree", "add", "--detach", str(other), args.ref], cwd=ROOT, check=True, capture_output=True)
    try:
        trees = {"this": (ROOT, work / "cache-this"), args.ref: (other, work / "cache-ref")}
        times = {(name, loop): [] for name in trees for loop in ("c", "python")}
        ends = {}
        for name, (tree, cache) in trees.items():  # each tree builds its FMUs once, untimed
            ends[name] = timed(tree, cache, 0.01, "python")
        for _ in range(args.repeat):
            for loop in ("c", "python"):
                for name, (tree, cache) in trees.items():
                    run = timed(tree, cache, args.stop_time, loop)
                    times[(name, loop)].append(run["seconds"])
                    ends[(name, loop)] = run["last"]
        for loop in ("c", "python"):
            this, ref = (statistics.median(times[(name, loop)]) for name in trees)
            fastest = [min(times[(name, loop)]) for name in trees]
            same = ends[("this", loop)] == ends[(args.ref, loop)]
            print(f"{loop:>6} loop: this {this:.3f} s, {args.ref} {ref:.3f} s, ratio {this / ref:.3f} "
                  f"(medians of {args.repeat}, interleaved; the fastest runs {fastest[0]:.3f} and {fastest[1]:.3f} s, "
                  f"ratio {fastest[0] / fastest[1]:.3f}; last rows {'equal' if same else 'DIFFER'})")
    finally:
        subprocess.run(["git", "worktree", "remove", "--force", str(other)], cwd=ROOT, capture_output=True)
        shutil.rmtree(work, ignore_errors=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
