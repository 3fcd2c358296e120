"""`cosim validate`'s checks in-process: what the FMI standard requires (errors) apart from what
we recommend (warnings), on our FMUs, on the Reference FMUs and on FMUs broken on purpose."""
import pytest
from fmi_helpers import REFERENCE_FMUS, edited_fmu
from fmpy import read_model_description

from cosim.master.validate import dynamic_errors, problems, static_errors, warnings

pytestmark = pytest.mark.slow  # starts processes of its own



@pytest.mark.parametrize("name", ["TwoLinkArm", "APIDSMController", "ITSMController", "ANFTSMController"])
def test_our_fmus_have_neither_errors_nor_warnings(fmus, name):
    assert problems(fmus[name]) == ([], [])


@pytest.mark.skipif(not REFERENCE_FMUS.is_dir(), reason=f"the Reference FMUs are not at {REFERENCE_FMUS}")
@pytest.mark.parametrize("name, warned", [("Dahlquist", ["variable 'der(x)' has no description", "variable 'k' has no description"]),
                                          ("Stair", None), ("Feedthrough", None)])
def test_the_reference_fmus_have_no_errors_only_our_recommendations(name, warned):
    errors, found = problems(REFERENCE_FMUS / f"{name}.fmu")
    assert errors == []
    if warned is not None:
        assert found == warned
    assert all(w.startswith(("variable ", "output ", "no DefaultExperiment")) for w in found)


def test_outputs_without_dependencies_a_missing_description_and_step_are_warnings(fmus, tmp_path):
    def edit(xml):
        xml = xml.replace(b' dependencies=""', b"").replace(b' description="mass of link 1 (true plant); must be &gt; 0"', b"", 1)
        start = xml.index(b"<DefaultExperiment")
        return xml[:start] + xml[xml.index(b"/>", start) + 2:]

    errors, found = problems(edited_fmu(fmus["TwoLinkArm"], tmp_path / "worse.fmu", edit))
    assert errors == []
    assert found == [f"output '{n}' declares no dependencies: importers will assume it depends on every input"
                     for n in ("q[1]", "q[2]", "qdot[1]", "qdot[2]")] + ["variable 'm1' has no description", "no DefaultExperiment with a stepSize"]


def test_an_undefined_unit_a_non_zip_and_a_non_cosimulation_fmu_are_errors(fmus, tmp_path):
    slug = edited_fmu(fmus["TwoLinkArm"], tmp_path / "slug.fmu", lambda xml: xml.replace(b'unit="kg"', b'unit="slug"', 1))
    errors, found = problems(slug)
    assert any('The unit "slug" of variable "m1"' in e for e in errors) and found == []
    (tmp_path / "junk.fmu").write_text("not a zip")
    assert problems(tmp_path / "junk.fmu") == ([f"{str(tmp_path / 'junk.fmu')!r}: not a zip archive"], [])
    me = edited_fmu(fmus["TwoLinkArm"], tmp_path / "me.fmu", lambda xml: xml.replace(b"<CoSimulation", b"<ModelExchange"))
    assert "not a co-simulation FMU" in static_errors(me) or static_errors(me)  # FMPy's schema check or ours


def test_the_dynamic_check_finds_a_broken_restore(toy_fmus):
    assert dynamic_errors(toy_fmus["Forgetful"]) == ["canGetAndSetFMUstate: stepping again from a restored state gave different outputs"]
    assert dynamic_errors(toy_fmus["Integrator"]) == []


def test_a_clean_fmu_has_no_warnings(fmus):
    assert warnings(fmus["APIDSMController"]) == []


@pytest.mark.parametrize("mode, words", [
    ("segfault", "the FMU's code killed the process running its dynamic checks (instantiate, initialize, 10 steps, a state restored) with SIGSEGV"),
    ("abort", "killed the process running its dynamic checks (instantiate, initialize, 10 steps, a state restored) with SIGABRT"),
    ("exit", "the process running its dynamic checks (instantiate, initialize, 10 steps, a state restored) ended with exit code 3 before reporting"),
    ("hang", "its dynamic checks (instantiate, initialize, 10 steps, a state restored) did not finish within 3 s: the FMU hangs"),
])
def test_the_validator_survives_an_fmu_that_takes_its_process_down(toy_fmus, tmp_path, mode, words):
    """The FMU crashes, aborts, exits or hangs in its fifth fmi2DoStep: that is one error, the
    static findings are still printed, and validate's own exit code is the count."""
    import os
    import subprocess
    import sys

    fmu = toy_fmus["Crashing"]
    env = {**os.environ, "CRASHING_MODE": mode}
    done = subprocess.run([sys.executable, "-m", "cosim", "validate", "--timeout", "3", str(fmu)], capture_output=True, text=True,
                          cwd=tmp_path, env=env, timeout=120)
    assert done.returncode == 1, done.stdout + done.stderr
    lines = done.stdout.splitlines()
    assert lines[0] == f"{fmu}: 1 error" and words in lines[1], done.stdout
    assert not [line for line in lines[2:] if "error" in line]  # the recommendations, if any, are still there
    assert sorted(p.name for p in tmp_path.iterdir()) == []


def test_the_crashing_fmu_behaves_without_its_mode_and_validate_static_runs_none_of_its_code(toy_fmus, tmp_path):
    import os
    import subprocess
    import sys

    fmu = toy_fmus["Crashing"]
    assert problems(fmu)[0] == []  # unset: it behaves
    env = {**os.environ, "CRASHING_MODE": "segfault"}
    done = subprocess.run([sys.executable, "-m", "cosim", "validate", "--static", str(fmu)], capture_output=True, text=True,
                          cwd=tmp_path, env=env, timeout=120)
    assert done.returncode == 0 and done.stdout.startswith(f"{fmu}: "), done.stdout + done.stderr


def test_validate_names_a_folder_as_a_folder(tmp_path):
    import subprocess
    import sys

    done = subprocess.run([sys.executable, "-m", "cosim", "validate", str(tmp_path)], capture_output=True, text=True, cwd=tmp_path)
    assert done.returncode == 1
    assert done.stdout.splitlines() == [f"{tmp_path}: 1 error", "  - error: is a folder, not an FMU file (give the .fmu; an extracted FMU is not validated)"]


def test_the_dynamic_checks_themselves_in_process(toy_fmus, fmus):
    """What the child process runs (validate._dynamic), run here: a good FMU has nothing, one
    whose restore is broken is named, and a step that fails is the FMU's own error."""
    from cosim.master.validate import _dynamic

    assert _dynamic(fmus["TwoLinkArm"]) == [] and _dynamic(toy_fmus["Integrator"]) == []
    assert _dynamic(toy_fmus["Forgetful"]) == ["canGetAndSetFMUstate: stepping again from a restored state gave different outputs"]


WHAT = "its dynamic checks (instantiate, initialize, 10 steps, a state restored)"


@pytest.mark.parametrize("mode, expected", [
    ("segfault", f"the FMU's code killed the process running {WHAT} with SIGSEGV"),
    ("abort", f"the FMU's code killed the process running {WHAT} with SIGABRT"),
    ("exit", f"the process running {WHAT} ended with exit code 3 before reporting; its last words: leaving now"),
    ("hang", f"{WHAT} did not finish within 2 s: the FMU hangs"),
    ("", None),
])
def test_dynamic_errors_name_how_the_child_process_ended(toy_fmus, monkeypatch, mode, expected):
    monkeypatch.setenv("CRASHING_MODE", mode)
    found = dynamic_errors(toy_fmus["Crashing"], timeout=2.0)
    assert found == ([] if expected is None else [expected])


@pytest.mark.skipif(not (REFERENCE_FMUS / "Dahlquist.fmu").is_file(), reason=f"the Reference FMUs are not at {REFERENCE_FMUS}")
def test_an_fmu_without_inputs_is_not_warned_about_its_outputs_dependencies(tmp_path):
    """Dahlquist has no input: an output without a dependencies attribute has nothing to depend on."""
    import re

    edited = edited_fmu(REFERENCE_FMUS / "Dahlquist.fmu", tmp_path / "no-dependencies.fmu",
                        lambda xml: re.sub(rb'(<Outputs>\s*<Unknown index="\d+")\s+dependencies="[^"]*"', rb"\1", xml))
    assert [u.dependencies for u in read_model_description(str(edited)).outputs] == [None]
    errors, found = problems(edited)
    assert errors == [] and not [w for w in found if "declares no dependencies" in w], found


def test_the_dynamic_checks_of_fmi3_fmus_in_process(toy_fmus3, fmus3, monkeypatch):
    """FMI 3.0's own calls (getFloat64 with its count, deserializeFMUState): a good FMU has
    nothing, a broken restore is named, a serialized state that does not restore is named too."""
    from cosim.master import component, validate

    assert validate._dynamic(fmus3["TwoLinkArm"]) == [] and validate._dynamic(toy_fmus3["Integrator"]) == []
    assert validate._dynamic(toy_fmus3["Forgetful"]) == ["canGetAndSetFMUstate: stepping again from a restored state gave different outputs"]
    original = component.Component.call

    def shifted(self, name, *args):  # a deserialized state that lands one step later, as a buggy FMU's would
        result = original(self, name, *args)
        if name == "deserializeFMUState":
            original(self, "setFMUState", result)
            original(self, "doStep", 0.005, 0.001, True)
            result = original(self, "getFMUState")
        return result

    monkeypatch.setattr(component.Component, "call", shifted)
    assert validate._dynamic(fmus3["TwoLinkArm"]) == [  # the plant offers both interfaces: the problem names which
        "co-simulation: canSerializeFMUstate: stepping again from a serialized and restored state gave different outputs"]


@pytest.mark.parametrize("standard", [2, 3])
def test_the_dynamic_check_keeps_the_standards_promises_in_every_call(fmus, fmus3, monkeypatch, standard):
    """validate._dynamic's calls, recorded: the FMU instantiated for the 10 steps of its default
    experiment from t = 0, each step from where the last one ended (or from the state set), and
    noSetFMUStatePriorToCurrentPoint true exactly where no state saved before the step's start
    is set afterwards (FMI 2.0 and 3.0: the FMU may then forget what it needs to go back)."""
    from fmpy import read_model_description

    from cosim.master import validate
    from cosim.master.component import Component

    fmu = (fmus if standard == 2 else fmus3)["TwoLinkArm"]
    md = read_model_description(str(fmu))
    h = float(md.defaultExperiment.stepSize)
    assert md.coSimulation.canGetAndSetFMUstate and md.coSimulation.canSerializeFMUstate
    calls = []
    call, instantiate = Component.call, Component.instantiate
    monkeypatch.setattr(Component, "call", lambda self, name, *args: calls.append((self.instance, name, *args)) or call(self, name, *args))
    monkeypatch.setattr(Component, "instantiate",
                        lambda self, start, stop: calls.append((self.instance, "instantiate", start, stop)) or instantiate(self, start, stop))
    assert validate._dynamic(fmu) == []
    assert calls[0] == ("TwoLinkArm", "instantiate", 0.0, 10 * h) and {c[0] for c in calls} == {"TwoLinkArm"}
    now, saved, steps, sets = 0.0, None, [], []
    for i, (_, name, *args) in enumerate(calls):
        if name == "doStep":
            t, step, promise = args
            assert t == pytest.approx(now, abs=1e-12) and step == h, (i, t, now)
            now = t + step
            steps.append((i, t, promise))
        elif name == "getFMUState":
            saved = now
        elif name == "setFMUState":
            now = saved
            sets.append(i)
    assert [round(t / h) for _, t, _ in steps] == [*range(10), *range(5, 10), *range(5, 10)] and len(sets) == 2
    assert [promise for _, _, promise in steps] == [not any(i > j for i in sets) or t <= saved + 1e-12 for j, t, _ in steps]


def test_a_step_that_fails_in_the_dynamic_check_is_named_with_its_instance_and_time(tmp_path):
    from cosim.master import validate
    from cosim.toolchain.build import build_script

    script = tmp_path / "Breaks.py"
    script.write_text('''"""Test slave: fails its fourth step."""
from fmu_glue.slave import Stateless


class Breaks(Stateless):
    description = "fails at t = 3 ms"

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        self.output("y", lambda: 0.0, "nothing")

    def _step(self, current_time, step_size):
        if current_time >= 0.003 - 1e-12:
            raise RuntimeError("broken on purpose")
''')
    fmu = build_script(script, tmp_path, canGetAndSetFMUstate=True)
    [problem] = validate._dynamic(fmu)
    assert problem.startswith("instance 'Breaks': fmi2DoStep returned fmi2Error at t = 0.003 s"), problem
    assert "broken on purpose" in problem and "\n" not in problem  # what it logged is this line: nothing beneath
