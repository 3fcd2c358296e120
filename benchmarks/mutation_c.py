"""The mutation score of the C sources: the FMUs' front and slave libraries (cosim/runtime/shim/)
and the master's C loop (cosim/master/native/loop.c).  mutmut mutates Python only and mull needs an
LLVM toolchain of its own, so this is a small mutation runner of ours over the C text.

    python benchmarks/mutation_c.py [--sample N] [--seed S] [--only FILE] [--match TEXT] [--jobs J]
    python benchmarks/mutation_c.py --list [--only FILE]     # the mutants, without running them
    python benchmarks/mutation_c.py --report [--diffs]       # the last run's figures again

Each mutant is one change at one place of one source, outside comments, strings and preprocessor
lines:
  relational    ==  !=  <  <=  >  >=  each to its neighbour (== and != to each other)
  logical       && to ||, || to &&, a ! removed
  arithmetic    a binary + to -, - to +
  returns       return 0 <-> return 1, return -1 -> return 0, true <-> false
  statuses      an FMI status to the next one (fmi2OK -> fmi2Warning, fmi2Error -> fmi2Discard, ...)
  statements    a call statement, or an assignment to a variable or a field, removed
It is built into this platform's libraries (x86_64 Linux, the pinned zig, -Werror: a mutant that
does not compile is counted apart, not as killed) in a copy of the tracked files, and the copy's
tests that load those libraries run against it, the fastest first, stopping at the first failure
(a mutant that makes them hang past --timeout counts as killed).  A mutant whose build is
byte for byte the unmutated one (trivial compiler equivalence: a va_end on x86_64, code for
Windows only) is counted apart as equivalent, untested: no test on this machine can see it.  The tests build their FMUs from
the copy's libraries, so they run the mutant exactly as a user's host would.

With --sample N, N mutants drawn at random (of --seed) from all those chosen, so each source in
proportion to its mutants: the score is then an estimate, printed with its 95 % interval (Wilson).
--match keeps the mutants whose name (source:line:column:kind) holds the text.  Results go to build/mutation-c/results.json.
Outside CI: a killed mutant takes about 10 s, a survivor a few minutes (both stages).
"""
from __future__ import annotations

import argparse
import concurrent.futures
import json
import math
import os
import random
import re
import subprocess
import sys
import time
from dataclasses import asdict, dataclass
from pathlib import Path

from mutation_score import copy_tracked  # this folder's: the same copy of the tracked files

ROOT = Path(__file__).resolve().parents[1]
WORK = ROOT / "build" / "mutation-c"
SOURCES = ("cosim/runtime/shim/fmi2_front.c", "cosim/runtime/shim/fmi3_front.c", "cosim/runtime/shim/python_host.inc",
           "cosim/runtime/shim/python_find_posix.inc", "cosim/runtime/shim/python_slave.c",
           "cosim/runtime/shim/python_slave_states.inc", "cosim/master/native/loop.c", "cosim/master/native/csv_rows.c")
# the tests that load the libraries in this process or in a native host, in two stages: a mutant
# that the first (about 40 s) lets through meets the second (other machines, other tools, other
# Pythons: about 70 s for the libraries, 30 s for the loop)
TESTS = {
    "shim": [["tests/test_front_logging.py", "tests/test_leaks.py", "tests/test_fmi3_states.py", "tests/test_fmus.py",
              "tests/test_fmu_errors.py", "tests/test_fmi3.py",
              "tests/test_unpacked.py",
              "tests/test_fmu_model_truth.py", "tests/test_native_host.py"],
             ["tests/test_other_machines.py", "tests/test_fmusim.py", "tests/test_fmpy_only.py", "tests/test_build_fmu.py",
              "tests/test_faults.py", "tests/test_sanitizers.py"]],
    "loop": [["tests/test_native_loop.py", "tests/test_execution.py", "tests/test_master_faults.py", "tests/test_fmi3_master.py",
              "tests/test_recording.py"],
             ["tests/test_interruptions.py", "tests/test_cli_run.py", "tests/test_sanitizers.py"]],
}

STATUS_NEXT = {f"fmi{v}{a}": f"fmi{v}{b}" for v in (2, 3) for a, b in
               (("OK", "Warning"), ("Warning", "OK"), ("Discard", "Error"), ("Error", "Discard"), ("Fatal", "Error"))}
TOKENS = [  # (pattern, replacement, operator); patterns match code with comments and strings masked
    (r"==", "!=", "relational"), (r"!=", "==", "relational"),
    (r"<=", "<", "relational"), (r">=", ">", "relational"),
    (r"(?<![<\-])<(?![<=])", "<=", "relational"), (r"(?<![>\-])>(?![>=])", ">=", "relational"),
    (r"&&", "||", "logical"), (r"\|\|", "&&", "logical"), (r"!(?!=)", "", "logical"),
    (r"(?<=\w|\)|\]) \+ (?=[\w(])", " - ", "arithmetic"), (r"(?<=\w|\)|\]) - (?=[\w(])", " + ", "arithmetic"),
    (r"\breturn 0;", "return 1;", "returns"), (r"\breturn 1;", "return 0;", "returns"), (r"\breturn -1;", "return 0;", "returns"),
    (r"\btrue\b", "false", "returns"), (r"\bfalse\b", "true", "returns"),
    (r"\bfmi[23](?:OK|Warning|Discard|Error|Fatal)\b", None, "statuses"),
]
CALL = re.compile(r"^\s*(?:\(void\)\s*)?[A-Za-z_][\w.\->\[\]]*\s*\([^;]*\);\s*$")
ASSIGNMENT = re.compile(r"^\s*\*?[A-Za-z_]\w*(?:\s*(?:\.|->)\s*\w+|\[[^\]]*\])*\s*(?:=|\+=|-=|\|=|&=)\s*[^=].*;\s*$")
NOT_A_STATEMENT = re.compile(r"^\s*(?:return|if|for|while|switch|case|else|do|goto|break|continue)\b")


@dataclass
class Mutant:
    source: str
    line: int  # 1-based
    column: int
    operator: str
    before: str
    after: str
    status: str = ""  # killed, survived, timeout, invalid, equivalent
    detail: str = ""

    @property
    def name(self) -> str:
        return f"{self.source}:{self.line}:{self.column}:{self.operator}"


def masked(lines: list[str]) -> list[str]:
    """Each line with its comments, string and character literals blanked (the same length), and
    preprocessor lines blanked whole."""
    out, in_block = [], False
    for line in lines:
        chars, i, quote = list(line), 0, None
        if not in_block and line.lstrip().startswith("#"):
            out.append(" " * len(line))
            continue
        while i < len(chars):
            c, pair = chars[i], line[i:i + 2]
            if in_block:
                if pair == "*/":
                    chars[i] = chars[i + 1] = " "
                    in_block = False
                    i += 2
                    continue
                chars[i] = " "
            elif quote:
                if c == "\\":
                    chars[i:i + 2] = "  "[:len(chars[i:i + 2])]
                    i += 2
                    continue
                if c == quote:
                    quote = None
                chars[i] = " "
            elif pair == "/*":
                in_block = True
                chars[i] = chars[i + 1] = " "
                i += 2
                continue
            elif pair == "//":
                chars[i:] = " " * (len(chars) - i)
                break
            elif c in "\"'":
                quote = c
                chars[i] = " "
            i += 1
        out.append("".join(chars))
    return out


def mutants_of(source: str) -> list[Mutant]:
    lines = (ROOT / source).read_text().splitlines()
    code = masked(lines)
    found = []
    for number, (line, text) in enumerate(zip(lines, code), start=1):
        if not text.strip():
            continue
        for pattern, replacement, operator in TOKENS:
            for match in re.finditer(pattern, text):
                new = STATUS_NEXT[match.group(0)] if replacement is None else replacement
                after = line[:match.start()] + new + line[match.end():]
                found.append(Mutant(source, number, match.start() + 1, operator, line, after))
        whole = text.rstrip()
        if (CALL.match(whole) or ASSIGNMENT.match(whole)) and not NOT_A_STATEMENT.match(whole) and whole.count("(") == whole.count(")"):
            indent = line[:len(line) - len(line.lstrip())]
            found.append(Mutant(source, number, len(indent) + 1, "statements", line, indent + ";"))
    return found


def environment(copy: Path) -> dict:
    env = {k: v for k, v in os.environ.items() if not k.startswith(("COSIM_TEST_PREBUILT", "PYTEST_"))}
    env.update(PYTHONPATH=str(copy), XDG_CACHE_HOME=str(copy / ".cache"), PYTHONDONTWRITEBYTECODE="1")
    return env


def build_libraries(copy: Path) -> str | None:
    """The copy's x86_64 Linux libraries built from its sources; the compiler's complaint if not."""
    code = ("import sys; from pathlib import Path; from cosim.toolchain import prebuilt; "
            "prebuilt.build(Path(sys.argv[1]), ('x86_64-linux',))")
    done = subprocess.run([sys.executable, "-c", code, str(copy / "cosim")], cwd=copy, env=environment(copy), capture_output=True, text=True)
    return None if done.returncode == 0 else (done.stderr.strip().splitlines() or ["failed"])[-1]


def built(copy: Path) -> str:
    """A digest of the copy's x86_64 Linux libraries, the ones its tests load."""
    import hashlib

    digest = hashlib.sha256()
    for library in sorted((copy / "cosim").rglob("lib/x86_64-linux/*.so")):
        digest.update(library.name.encode() + b"\0" + library.read_bytes())
    return digest.hexdigest()


def run_tests(copy: Path, tests: list[str], timeout: float, whole: bool = False) -> tuple[str, str]:
    """("passed" | "failed" | "timeout", the first failure's line, or with ``whole`` the report's end)."""
    argv = [sys.executable, "-m", "pytest", "-x", "-q", "-p", "no:cacheprovider", "-W", "ignore",
            "--basetemp", str(copy / ".pytest-tmp"), *tests]  # its own: two runs' cleanups would remove each other's
    env = {**environment(copy), "COSIM_TOOLS": os.environ.get("COSIM_TOOLS", str(ROOT.parent / "shared" / "tools"))}
    try:
        done = subprocess.run(argv, cwd=copy, env=env, capture_output=True, text=True, timeout=timeout)
    except subprocess.TimeoutExpired:
        return "timeout", f"the tests ran past {timeout:.0f} s"
    if done.returncode == 0:
        return "passed", ""
    if whole:
        return "failed", "\n".join(done.stdout.strip().splitlines()[-60:])
    failed = [line for line in done.stdout.splitlines() if line.startswith(("FAILED", "ERROR"))]
    last = (done.stdout.strip().splitlines() or [f"the tests' process ended with {done.returncode} and said nothing"])[-1]
    return "failed", failed[0] if failed else last


def tests_for(mutant: Mutant) -> list[list[str]]:
    return TESTS["loop"] if mutant.source.startswith("cosim/master/") else TESTS["shim"]


def try_mutant(mutant: Mutant, copy: Path, timeout: float, baseline: str) -> Mutant:
    path = copy / mutant.source
    original = path.read_text()
    lines = original.splitlines(keepends=True)
    ending = lines[mutant.line - 1][len(lines[mutant.line - 1].rstrip("\r\n")):]
    lines[mutant.line - 1] = mutant.after + ending
    path.write_text("".join(lines))
    try:
        complaint = build_libraries(copy)
        if complaint is not None:
            mutant.status, mutant.detail = "invalid", complaint
            return mutant
        if built(copy) == baseline:  # trivial compiler equivalence: no test here can tell it from the original
            mutant.status, mutant.detail = "equivalent", "its x86_64 Linux libraries are the unmutated ones, byte for byte"
            return mutant
        for stage in tests_for(mutant):
            outcome, detail = run_tests(copy, stage, timeout)
            mutant.status, mutant.detail = {"passed": "survived", "failed": "killed", "timeout": "timeout"}[outcome], detail
            if outcome != "passed":
                break
        return mutant
    finally:
        path.write_text(original)


def wilson(killed: int, tested: int) -> tuple[float, float]:
    if tested == 0:
        return 0.0, 1.0
    z, p = 1.96, killed / tested
    centre = (p + z * z / (2 * tested)) / (1 + z * z / tested)
    half = z * math.sqrt(p * (1 - p) / tested + z * z / (4 * tested * tested)) / (1 + z * z / tested)
    return centre - half, centre + half


def report(mutants: list[Mutant], diffs: bool, total: dict[str, int]) -> None:
    print(f"{'source':<44} {'mutants':>7} {'run':>5} {'killed':>6} {'surv.':>5} {'inval.':>6} {'equiv.':>6} {'score':>7}  95 % interval")
    all_killed = all_tested = 0
    for source in dict.fromkeys([*SOURCES, *(m.source for m in mutants)]):  # a run's sources, also those since renamed
        mine = [m for m in mutants if m.source == source]
        if not mine:
            continue
        killed = sum(m.status in ("killed", "timeout") for m in mine)
        survived = sum(m.status == "survived" for m in mine)
        invalid = sum(m.status == "invalid" for m in mine)
        equivalent = sum(m.status == "equivalent" for m in mine)
        all_killed, all_tested = all_killed + killed, all_tested + killed + survived
        low, high = wilson(killed, killed + survived)
        print(f"{source:<44} {total.get(source, len(mine)):>7} {len(mine):>5} {killed:>6} {survived:>5} {invalid:>6} {equivalent:>6} "
              f"{100 * killed / max(1, killed + survived):>6.1f}%  {100 * low:.0f}-{100 * high:.0f} %")
    low, high = wilson(all_killed, all_tested)
    print(f"{'all':<44} {sum(total.values()) or len(mutants):>7} {len(mutants):>5} {all_killed:>6} {all_tested - all_killed:>5} "
          f"{sum(m.status == 'invalid' for m in mutants):>6} {sum(m.status == 'equivalent' for m in mutants):>6} "
          f"{100 * all_killed / max(1, all_tested):>6.1f}%  {100 * low:.0f}-{100 * high:.0f} %")
    survivors = [m for m in mutants if m.status == "survived"]
    print(f"\n{len(survivors)} survivors:")
    for m in survivors:
        print(f"  {m.name}")
        if diffs:
            print(f"    - {m.before.strip()}\n    + {m.after.strip()}")


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--sample", type=int, help="this many mutants of all, drawn at random (each source in proportion)")
    parser.add_argument("--match", action="append", help="only the mutants whose name holds this text (repeatable), e.g. fmi3_front.c:198:")
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--only", action="append", help="a source (repeatable), as in SOURCES")
    parser.add_argument("--jobs", type=int, default=os.cpu_count() or 1)
    parser.add_argument("--timeout", type=float, default=600.0, help="s a mutant's tests may take")
    parser.add_argument("--list", action="store_true", help="print the mutants and stop")
    parser.add_argument("--report", action="store_true", help="the last run's figures")
    parser.add_argument("--diffs", action="store_true", help="with the survivors' changes")
    parser.add_argument("--resume", action="store_true", help="keep the last run's results and run only the mutants it did not")
    args = parser.parse_args(argv)
    results = WORK / "results.json"
    if args.report:
        saved = json.loads(results.read_text())
        report([Mutant(**m) for m in saved["mutants"]], args.diffs, saved["total"])
        return 0
    sources = [s for s in SOURCES if not args.only or s in args.only]
    every = {s: mutants_of(s) for s in sources}
    total = {s: len(m) for s, m in every.items()}
    chosen = [m for found in every.values() for m in found if not args.match or any(text in m.name for text in args.match)]
    if args.sample:
        chosen = random.Random(args.seed).sample(chosen, min(args.sample, len(chosen)))
        chosen.sort(key=lambda m: (SOURCES.index(m.source), m.line, m.column))
    if args.list:
        for m in chosen:
            print(f"{m.name}\n    - {m.before.strip()}\n    + {m.after.strip()}")
        print(f"{len(chosen)} of {sum(total.values())} mutants")
        return 0
    WORK.mkdir(parents=True, exist_ok=True)
    done = []
    if args.resume and results.is_file():
        done = [Mutant(**m) for m in json.loads(results.read_text())["mutants"]]
        finished = {m.name for m in done}
        chosen = [m for m in chosen if m.name not in finished]
    copies = [WORK / f"copy{j}" for j in range(max(1, args.jobs))]
    for copy in copies:
        copy_tracked(copy)
        complaint = build_libraries(copy)
        if complaint is not None:
            raise SystemExit(f"the unmutated sources do not build: {complaint}")
    baseline = built(copies[0])
    for stage in sorted({tuple(stage) for m in chosen for stage in tests_for(m)}):
        outcome, detail = run_tests(copies[0], list(stage), args.timeout, whole=True)
        if outcome != "passed":
            raise SystemExit(f"the unmutated tests do not pass ({', '.join(stage)}): {detail}")
    began = time.perf_counter()
    free = list(copies)
    with concurrent.futures.ThreadPoolExecutor(max_workers=len(copies)) as pool:
        pending = {}
        queue = list(chosen)
        while queue or pending:
            while queue and free:
                copy = free.pop()
                pending[pool.submit(try_mutant, queue.pop(0), copy, args.timeout, baseline)] = copy
            finished, _ = concurrent.futures.wait(pending, return_when=concurrent.futures.FIRST_COMPLETED)
            for future in finished:
                free.append(pending.pop(future))
                mutant = future.result()
                done.append(mutant)
                print(f"[{len(done)} {time.perf_counter() - began:.0f} s] {mutant.status:<8} {mutant.name}", flush=True)
                results.write_text(json.dumps({"total": total, "mutants": [asdict(m) for m in done]}, indent=1))
    done.sort(key=lambda m: (SOURCES.index(m.source), m.line, m.column))
    results.write_text(json.dumps({"total": total, "mutants": [asdict(m) for m in done]}, indent=1))
    report(done, args.diffs, total)
    return 0


if __name__ == "__main__":
    sys.exit(main())
