"""Peak resident memory of a long `cosim run` against a short one: the rows stream to the CSV, so
memory must stay flat in the stop time (target: a 2-hour simulated run under 150 MB); and of the
Python API, whose result is in memory (target: ``simulate(paper, stop_time=300)`` peaks at most
twice its result plus 40 MB above where it started).

    python benchmarks/bench_memory.py                  # 720 s and 7200 s of the paper's loop, --output-interval 1
    python benchmarks/bench_memory.py --stops 100 1000 --api-stop 300

Each run is a separate process; its peak RSS comes from wait4's rusage (ru_maxrss, KiB on Linux),
the API's start from /proc/self/statm once the FMUs are loaded and built.
"""
from __future__ import annotations

import argparse
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

TARGET_MB = 150.0
API = r"""
import resource, sys
import cosim
system = cosim.paper_system("apidsm")
cosim.simulate(system, stop_time=0.01)  # the FMUs built and extracted, NumPy and FMPy imported
page = resource.getpagesize()
start = int(open("/proc/self/statm").read().split()[1]) * page
result = cosim.simulate(system, stop_time=float(sys.argv[1]))
peak = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss * 1024
print(start, peak, result.nbytes, len(result))
"""


def peak_rss_mb(args: list[str], cwd: str) -> tuple[float, float, int]:
    """(peak RSS in MB, wall time in s, exit code) of one `cosim` process."""
    began = time.perf_counter()
    proc = subprocess.Popen([sys.executable, "-m", "cosim", *args], cwd=cwd, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE)
    _, status, usage = os.wait4(proc.pid, 0)
    return usage.ru_maxrss / 1024.0, time.perf_counter() - began, os.waitstatus_to_exitcode(status)


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--stops", type=float, nargs="+", default=[720.0, 7200.0], help="stop times to run, s")
    parser.add_argument("--fmu-dir", help="where the FMUs are (default: the per-user cache)")
    parser.add_argument("--api-stop", type=float, default=300.0, help="stop time of the API's run, s")
    args = parser.parse_args()
    extra = ["--fmu-dir", str(Path(args.fmu_dir).absolute())] if args.fmu_dir else []
    subprocess.run([sys.executable, "-m", "cosim", "run", "--stop-time", "0.01", "--quiet", *extra], check=True, capture_output=True)
    print(f"{'stop time [s]':>14} {'rows in CSV':>12} {'peak RSS [MB]':>14} {'wall [s]':>9}")
    peaks = []
    with tempfile.TemporaryDirectory() as work:
        for stop in args.stops:
            rss, wall, code = peak_rss_mb(["run", "--stop-time", f"{stop:g}", "--output-interval", "1", "--output", "out.csv",
                                           "--quiet", *extra], work)
            if code != 0:
                print(f"cosim run --stop-time {stop:g} failed with exit code {code}", file=sys.stderr)
                return 1
            rows = sum(1 for _ in open(Path(work) / "out.csv")) - 1
            peaks.append(rss)
            print(f"{stop:>14g} {rows:>12d} {rss:>14.1f} {wall:>9.1f}")
    print(f"longest run: {peaks[-1]:.1f} MB (target < {TARGET_MB:g} MB: {'met' if peaks[-1] < TARGET_MB else 'NOT met'}); "
          f"longest/shortest: {peaks[-1] / peaks[0]:.2f}")
    done = subprocess.run([sys.executable, "-c", API, repr(args.api_stop)], capture_output=True, text=True, check=True)
    start, peak, result, rows = map(int, done.stdout.split())
    above, target = (peak - start) / 1e6, (2 * result) / 1e6 + 40.0
    print(f"API, simulate(paper, stop_time={args.api_stop:g}): {rows} rows, result {result / 1e6:.1f} MB, peak {above:.1f} MB above "
          f"its start (target <= 2 x result + 40 MB = {target:.1f} MB: {'met' if above <= target else 'NOT met'})")
    return 0


if __name__ == "__main__":
    sys.exit(main())
