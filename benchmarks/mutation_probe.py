"""The changes a reviewer made to a copy of the code (issue 12's table), each applied again to a
fresh copy, with the test that must catch it: prints caught or SURVIVED per change, exit code =
the number that survived.

    python benchmarks/mutation_probe.py [--keep]

Each run copies the project (without .git and .venv) into a temporary folder, edits one file,
and runs the named tests there with this interpreter (the copy's own packages first on the path,
so its FMUs are built from the edited sources).  Takes a few minutes; outside CI.
"""
from __future__ import annotations

import argparse
import os
import shutil
import subprocess
import sys
import tempfile
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]

# (what the change is, file, text, replacement, tests that must fail)
CHANGES = [
    ("APIDSM dead zone '>= eps' changed to '> eps'", "fmu_src/apidsm.py", "if s_norm >= p.eps:", "if s_norm > p.eps:",
     ["tests/test_fmu_model_truth.py::test_apidsm_adapts_exactly_while_the_sliding_norm_is_at_least_eps"]),
    ("APIDSM dead-zone threshold eps replaced by zeta", "fmu_src/apidsm.py", "if s_norm >= p.eps:", "if s_norm >= p.zeta:",
     ["tests/test_fmu_model_truth.py::test_apidsm_adapts_exactly_while_the_sliding_norm_is_at_least_eps"]),
    ("the FMU state restore no longer restores the variable values", "fmu_glue/slave.py", "            self.reals[:] = reals\n", "",
     ["tests/test_fmus.py::test_the_saved_state_holds_every_variable_value"]),
    ("the master's unit-mismatch check disabled", "cosim/master/execution.py", "if src.unit and dst.unit and src.unit != dst.unit:", "if False:",
     ["tests/test_execution.py::test_the_paper_system_with_a_wrong_connection_or_override_is_refused_with_the_rule"]),
    ("cosim run ignoring --algorithm (always ordered Jacobi)", "cosim/commands/run.py", "_simulate(sysdef, algorithm,", '_simulate(sysdef, "ordered-jacobi",',
     ["tests/test_cli_run.py::test_run_honours_the_algorithm"]),
    ("cosim validate's restore-mismatch check disabled", "cosim/master/validate.py", "if first != again:", "if False:",
     ["tests/test_cli_compare.py::test_validate_finds_an_fmu_whose_state_restore_is_broken"]),
    ("the payload removed from the plant", "fmu_src/plant.py", "return self._after if t >= self.params.payload_time else self._before",
     "return self._before",
     ["tests/test_fmu_model_truth.py::test_the_plant_fmu_follows_the_lagrangian_equations_with_disturbance_payload_and_torque_limit"]),
    ("free() calling fmi2FreeInstance after fmi2Fatal", "cosim/master/component.py",
     "                if self.failed == Status.FATAL:\n                    return\n", "",
     ["tests/test_master_faults.py::test_after_fmi2Fatal_the_master_calls_nothing_more_on_that_instance"]),
    ("Coriolis sign flipped in the plant", "fmu_src/arm.py", "r1 = tau[0] + h * qdot[1]", "r1 = tau[0] - h * qdot[1]",
     ["tests/test_fmu_model_truth.py::test_the_plant_fmu_follows_the_lagrangian_equations_with_disturbance_payload_and_torque_limit"]),
    ("Coriolis sign flipped in the controllers' model", "fmu_src/arm.py", "return (-h * qdot[1] * (2.0 * qdot[0] + qdot[1])",
     "return (h * qdot[1] * (2.0 * qdot[0] + qdot[1])",
     ["tests/test_fmu_model_truth.py::test_apidsm_fmu_follows_the_papers_equations_and_adaptation",
      "tests/test_fmu_model_truth.py::test_the_comparison_law_fmus_follow_the_papers_equations"]),
]


def copy_project(target: Path) -> None:
    shutil.copytree(ROOT, target, ignore=shutil.ignore_patterns(".git", ".venv", "__pycache__", "dist", "build", "*.fmu", ".pytest_cache", "mutants"))


def probe(change, keep: bool) -> tuple[bool, str]:
    """(do the tests catch the change, the first line of the failure they report)."""
    _what, path, text, replacement, tests = change
    work = Path(tempfile.mkdtemp(prefix="cosim-probe-"))
    try:
        copy = work / "project"
        copy_project(copy)
        source = copy / path
        original = source.read_text()
        if original.count(text) != 1:
            raise SystemExit(f"{path}: the text to change is not there exactly once: {text!r}")
        source.write_text(original.replace(text, replacement))
        env = {**os.environ, "PYTHONPATH": str(copy)}
        done = subprocess.run([sys.executable, "-m", "pytest", "-q", "-x", "-p", "no:cacheprovider", *tests],
                              cwd=copy, env=env, capture_output=True, text=True)
        reason = next((line[1:].strip() for line in done.stdout.splitlines() if line.startswith("E ")), "")
        return done.returncode != 0, reason
    finally:
        if not keep:
            shutil.rmtree(work, ignore_errors=True)


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--keep", action="store_true", help="keep the edited copies (their folder is printed)")
    args = parser.parse_args()
    # first, the tests must pass on the unchanged copy: else "caught" would mean nothing
    failed, reason = probe(("unchanged", "fmu_src/apidsm.py", "if s_norm >= p.eps:", "if s_norm >= p.eps:",
                            sorted({t for change in CHANGES for t in change[4]})), args.keep)
    if failed:
        raise SystemExit(f"the probe's tests fail on an unchanged copy: {reason}")
    survived = 0
    for change in CHANGES:
        caught, reason = probe(change, args.keep)
        survived += not caught
        print(f"{'caught  ' if caught else 'SURVIVED'}  {change[0]}  <- {', '.join(t.split('::')[1] for t in change[4])}", flush=True)
        if caught:
            print(f"          because: {reason[:160]}", flush=True)
    print(f"{len(CHANGES) - survived} of {len(CHANGES)} caught")
    return survived


if __name__ == "__main__":
    sys.exit(main())
