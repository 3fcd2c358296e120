"""The mutation score of fmu_src (mutmut 3, configured in pyproject.toml's [tool.mutmut]): how many
small changes to the mathematics the in-process tests catch, per module, and which survive.

    pip install -e ".[test,mutation]"
    python benchmarks/mutation_score.py            # runs mutmut (about 30 min on 2 cores), then reports
    python benchmarks/mutation_score.py --report   # reports the last run (mutants/ holds it)

mutmut was chosen over cosmic-ray because it needs no session database or worker setup, runs each
mutant only against the tests that execute the mutated function (its stats pass), and keeps all
mutants in one copy of the tree switched by an environment variable, which makes 1600 mutants a
half-hour job here.  The FMU tests are not in its selection: the FMUs run their own renamed copy
of fmu_src, which mutmut cannot switch; benchmarks/mutation_probe.py covers the FMUs, the master
and the command line with the reviewer's changes instead.  Outside CI (too long for its budget).
"""
from __future__ import annotations

import argparse
import collections
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


def results() -> dict[str, str]:
    """{mutant name: status} from `mutmut results --all true`."""
    done = subprocess.run([sys.executable, "-m", "mutmut", "results", "--all", "true"], cwd=ROOT, capture_output=True, text=True, check=True)
    statuses = {}
    for line in done.stdout.splitlines():
        name, sep, status = line.strip().rpartition(": ")
        if sep:
            statuses[name] = status
    return statuses


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--report", action="store_true", help="only report the last run")
    parser.add_argument("--diffs", action="store_true", help="print the diff of every survivor")
    args = parser.parse_args()
    if not args.report:
        subprocess.run([sys.executable, "-m", "mutmut", "run"], cwd=ROOT, check=False)
    statuses = results()
    by_module: dict[str, collections.Counter] = collections.defaultdict(collections.Counter)
    for name, status in statuses.items():
        by_module[name.split(".x")[0].split(".x\u01c1")[0]][status] += 1
    killed_total = tested_total = 0
    print(f"{'module':<24} {'killed':>7} {'survived':>9} {'other':>6} {'score':>7}")
    for module, counts in sorted(by_module.items()):
        killed = counts["killed"] + counts["timeout"]
        tested = killed + counts["survived"]
        killed_total, tested_total = killed_total + killed, tested_total + tested
        other = sum(counts.values()) - tested
        print(f"{module:<24} {killed:>7} {counts['survived']:>9} {other:>6} {100 * killed / max(tested, 1):>6.1f}%")
    print(f"{'all':<24} {killed_total:>7} {tested_total - killed_total:>9} {'':>6} {100 * killed_total / max(tested_total, 1):>6.1f}%")
    survivors = sorted(n for n, s in statuses.items() if s == "survived")
    print(f"\n{len(survivors)} survivors:")
    for name in survivors:
        print(f"  {name}")
        if args.diffs:
            shown = subprocess.run([sys.executable, "-m", "mutmut", "show", name], cwd=ROOT, capture_output=True, text=True)
            print("    " + "\n    ".join(line for line in shown.stdout.splitlines() if line.startswith(("+", "-")) and not line.startswith(("+++", "---"))))
    return 0


if __name__ == "__main__":
    sys.exit(main())
