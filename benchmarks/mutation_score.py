"""The mutation score (mutmut 3): how many small changes to the code the in-process tests catch,
per module, and which survive.  Three targets (the C sources have benchmarks/mutation_c.py):

  fmu_src  the mathematics (plant, laws, metrics), configured in pyproject.toml's [tool.mutmut];
           run in the project folder (mutants/ holds it);
  master   the co-simulation master library (cosim/master/), configured in
           [tool.mutation-master]; run in a copy of the tracked files
           under build/mutation-master/, with the FMUs built once beforehand from the unmutated
           sources (each mutant runs its tests in a new process: building there would take most of
           the run).
  studies  the study engine (cosim/studies/ and the sweep function, cosim/studies/sweep.py, with the paper's defaults from cosim/paper/sweeps.py),
           configured in [tool.mutation-studies], run as the master is in build/mutation-studies/.

    pip install -e ".[test,mutation]"
    python benchmarks/mutation_score.py                    # fmu_src: about 30 min on 2 cores
    python benchmarks/mutation_score.py --target master    # the master: about 50 min
    python benchmarks/mutation_score.py --target studies   # the study engine
    python benchmarks/mutation_score.py --target master --only 'cosim/master/native/*'   # a part of it
    python benchmarks/mutation_score.py --report [--target master] [--diffs]   # the last run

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
import os
import re
import shutil
import subprocess
import sys
from pathlib import Path

import tomllib

ROOT = Path(__file__).resolve().parents[1]


def copy_tracked(folder: Path) -> None:
    """The project's tracked files, as they are in the work tree, copied into ``folder`` (made anew)."""
    if folder.exists():
        shutil.rmtree(folder)
    tracked = subprocess.run(["git", "ls-files"], cwd=ROOT, capture_output=True, text=True, check=True).stdout.split()
    for name in tracked:
        (folder / name).parent.mkdir(parents=True, exist_ok=True)
        shutil.copy2(ROOT / name, folder / name)


def copy_of(target: str) -> Path:
    return ROOT / "build" / f"mutation-{target}"


def prepare_copy(target: str, only: list[str] | None = None) -> dict:
    """The tracked files copied to copy_of(target) with [tool.mutation-<target>] as its mutmut
    configuration (``only``, when given, in place of its only_mutate), and the FMUs built there
    once; the environment the tests need."""
    copy = copy_of(target)
    copy_tracked(copy)
    pyproject = (ROOT / "pyproject.toml").read_text()
    config = tomllib.loads(pyproject)["tool"][f"mutation-{target}"]
    if only:
        config["only_mutate"] = only
    lines = [f"{key} = [{', '.join(repr(v).replace(chr(39), chr(34)) for v in values)}]" for key, values in config.items()]
    section = re.compile(r"^\[tool\.mutmut\].*?(?=^\[)", re.S | re.M)
    (copy / "pyproject.toml").write_text(section.sub("[tool.mutmut]\n" + "\n".join(lines) + "\n\n", pyproject, count=1))
    prebuilt = copy / "prebuilt"
    subprocess.run([sys.executable, "-c", PREBUILD, str(prebuilt)], cwd=ROOT, check=True)
    return {**os.environ, "COSIM_TEST_PREBUILT_FMUS": str(prebuilt)}


PREBUILD = """
import sys
from pathlib import Path
from cosim.toolchain.build import build_all, build_script, targets
out = Path(sys.argv[1])
(out / "toys").mkdir(parents=True, exist_ok=True)
build_all(out / "fmus")
build_all(out / "fmi3", fmi_version=3)
sys.path.insert(0, "tests")
from fmi_helpers import TOY_FMUS
for name in TOY_FMUS:
    build_script(Path("tests/slaves") / f"{name}.py", out / "toys", canGetAndSetFMUstate=True)
(out / "toys3").mkdir(parents=True, exist_ok=True)
for name in TOY_FMUS:
    build_script(Path("tests/slaves") / f"{name}.py", out / "toys3", targets(3), canGetAndSetFMUstate=True)
from fmi3_fmus import build_mirror3, build_types3
build_types3(out / "foreign3")
build_mirror3(out / "foreign3")
"""


def results(cwd: Path) -> dict[str, str]:
    """{mutant name: status} from `mutmut results --all true`."""
    done = subprocess.run([sys.executable, "-m", "mutmut", "results", "--all", "true"], cwd=cwd, capture_output=True, text=True, check=True)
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
    parser.add_argument("--target", choices=("fmu_src", "master", "studies"), default="fmu_src", help="what to mutate (default fmu_src)")
    parser.add_argument("--only", action="append", metavar="PATTERN",
                        help="with --target master or studies: mutate only the files matching PATTERN (repeatable), "
                             "e.g. 'cosim/master/native/*'")
    args = parser.parse_args()
    cwd = ROOT if args.target == "fmu_src" else copy_of(args.target)
    if not args.report:
        env = None if args.target == "fmu_src" else prepare_copy(args.target, args.only)
        subprocess.run([sys.executable, "-m", "mutmut", "run"], cwd=cwd, env=env, check=False)
    statuses = results(cwd)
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
