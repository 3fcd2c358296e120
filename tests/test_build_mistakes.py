"""The everyday mistakes of a modeller, caught when `cosim build-fmu` runs (cosim/toolchain/model_checks.py), each as one line naming
the file, the line and the fix (exit 1, no traceback, no FMU left): where they built an FMU that
failed on every host, or ended in a traceback.  And what is no mistake still builds: an import
the model guards with ``try``, an installed package taken with --site-packages."""
import shutil
from pathlib import Path

import pytest

from cosim.cli import main as cosim
from cosim.master.errors import UsageError
from cosim.toolchain.user import build_user_fmu

USERS = Path(__file__).parent / "users"
ALICE, DAVE = USERS / "alice", USERS / "dave"


def copy_of(folder: Path, target: Path) -> Path:
    shutil.copytree(folder, target)
    return target


def said_by_the_command(capsys, *arguments) -> str:
    """What `cosim build-fmu ARGUMENTS` says on stderr when it fails: one line."""
    capsys.readouterr()
    assert cosim(["build-fmu", *map(str, arguments)]) == 1
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and err.startswith("cosim: error: ") and "Traceback" not in err, err
    return err[len("cosim: error: "):].strip()


def test_a_helper_module_the_script_imports_and_the_command_does_not_name_is_named_with_the_fix(tmp_path, capsys):
    alice = copy_of(ALICE, tmp_path / "alice")
    said = said_by_the_command(capsys, alice / "Scaler.py", alice / "offset.txt", "--out", tmp_path / "out")
    assert said == (f"{str(alice / 'Scaler.py')!r}, line 5, imports 'model' (model.py beside it), which the FMU would not carry: "
                    "name it after the script (cosim build-fmu Scaler.py ... model.py), as every module the model imports")
    assert not (tmp_path / "out").exists() or list((tmp_path / "out").iterdir()) == []


def test_a_helper_of_a_helper_and_an_import_inside_a_function_are_read_too(tmp_path):
    alice = copy_of(ALICE, tmp_path / "alice")
    (alice / "model.py").write_text("def gain(u):\n    from scaling import FACTOR\n    return FACTOR * u\n")
    (alice / "scaling.py").write_text("FACTOR = 3.0\n")
    with pytest.raises(UsageError, match=r"model\.py', line 2, imports 'scaling' \(scaling\.py beside it\)"):
        build_user_fmu(alice / "Scaler.py", [alice / "model.py", alice / "offset.txt"], tmp_path / "out")
    path = build_user_fmu(alice / "Scaler.py", [alice / "model.py", alice / "scaling.py", alice / "offset.txt"], tmp_path / "out")
    assert path.is_file()


def test_numpy_in_a_default_build_is_refused_naming_the_ways_to_carry_it(tmp_path, capsys):
    pytest.importorskip("numpy")
    said = said_by_the_command(capsys, DAVE / "Norm.py", "--out", tmp_path)
    assert said.startswith(f"{str(DAVE / 'Norm.py')!r}, line ")
    assert ("imports 'numpy', which the FMU would not carry: it runs in whichever CPython 3.10+ its host has, where 'numpy' may "
            "be missing. Carry it: name 'numpy' in a --requirements file (a package with compiled code, such as NumPy, with "
            "--self-contained), or take this machine's packages where the FMU runs here with --site-packages") in said


def test_numpy_in_a_self_contained_build_without_requirements_is_refused_naming_them(tmp_path, capsys):
    pytest.importorskip("numpy")
    said = said_by_the_command(capsys, DAVE / "Norm.py", "--self-contained", "--out", tmp_path)
    assert said.endswith("imports 'numpy', which the FMU would not carry: a self-contained FMU runs only what it carries; name "
                         "'numpy' in a --requirements file")


def test_a_module_that_is_nowhere_is_named(tmp_path):
    script = tmp_path / "Scaler.py"
    script.write_text((ALICE / "Scaler.py").read_text().replace("from model import gain", "from nosuchmodule import gain"))
    with pytest.raises(UsageError, match=r"line 5, imports 'nosuchmodule', which is neither among the files given, nor in the "
                                         r"standard library, nor installed here"):
        build_user_fmu(script, [ALICE / "offset.txt"], tmp_path / "out")


def test_what_is_no_mistake_builds(tmp_path):
    """An import guarded by try (the model's own fallback), a helper module named from another
    folder than the script's (pythonfmu's builder imports the script before it copies the files:
    PythonFMU #169), and numpy with --site-packages."""
    pytest.importorskip("numpy")
    script = tmp_path / "Scaler.py"
    script.write_text((ALICE / "Scaler.py").read_text().replace(
        "from model import gain", "from model import gain\n\ntry:\n    import nosuchmodule\nexcept ImportError:\n    nosuchmodule = None"))
    assert build_user_fmu(script, [ALICE / "model.py", ALICE / "offset.txt"], tmp_path / "out").is_file()
    norm = tmp_path / "Norm.py"
    norm.write_text((DAVE / "Norm.py").read_text().replace("from tinyunits import MILLI", "MILLI = 1e-3"))
    assert build_user_fmu(norm, [], tmp_path / "out", site_packages=True).is_file()


@pytest.mark.parametrize("where", ["script", "helper"])
def test_a_syntax_error_anywhere_is_one_line_with_its_file_and_line(tmp_path, capsys, where):
    alice = copy_of(ALICE, tmp_path / "alice")
    broken = alice / ("Scaler.py" if where == "script" else "model.py")
    lines = broken.read_text().splitlines()
    line = next(k for k, text in enumerate(lines, start=1) if text.strip().startswith("return"))
    lines[line - 1] = lines[line - 1].replace("return", "return return")
    broken.write_text("\n".join(lines) + "\n")
    said = said_by_the_command(capsys, alice / "Scaler.py", alice / "model.py", alice / "offset.txt", "--out", tmp_path / "out")
    assert said == f"{str(broken)!r}, line {line}: SyntaxError: invalid syntax: {lines[line - 1].strip()!r}"


DO_STEPS = {  # the do_step's body -> how the build says it ends
    "        self.y = gain(self.u) + self.offset\n": "can end without a return (line 23)",
    "        self.y = gain(self.u) + self.offset\n        if self.u > 0:\n            return True\n": "can end without a return (line 25)",
    "        self.y = gain(self.u) + self.offset\n        return\n": "returns None at line 24",
}


@pytest.mark.parametrize("body", DO_STEPS, ids=["no-return", "one-branch", "bare-return"])
def test_a_do_step_that_can_end_without_a_value_is_refused_at_build(tmp_path, body):
    script = tmp_path / "Scaler.py"
    text = (ALICE / "Scaler.py").read_text()
    script.write_text(text.replace("        self.y = gain(self.u) + self.offset\n        return True\n", body))
    line = next(k for k, text in enumerate(script.read_text().splitlines(), start=1) if "def do_step" in text)
    with pytest.raises(UsageError) as info:
        build_user_fmu(script, [ALICE / "model.py", ALICE / "offset.txt"], tmp_path / "out")
    assert str(info.value) == (f"{str(script)!r}, line {line}: Scaler.do_step {DO_STEPS[body]}, which refuses the step (fmi2Discard) "
                               "each time, as pythonfmu has it: return True for a step taken (False to refuse it)")


def test_a_do_step_whose_none_the_build_cannot_see_is_a_discarded_step_with_one_line_naming_the_return(tmp_path):
    """``return self.checked()`` of a method that returns None: the build cannot know; the step is
    then fmi2Discard (pythonfmu's answer) with one message saying why."""
    from fmi_helpers import Instance
    from fmpy.fmi1 import FMICallException

    script = tmp_path / "Scaler.py"
    text = (ALICE / "Scaler.py").read_text().replace("        self.y = gain(self.u) + self.offset\n        return True\n",
                                                     "        self.y = gain(self.u) + self.offset\n        return self.checked()\n\n"
                                                     "    def checked(self):\n        pass\n")
    script.write_text(text)
    instance = Instance(build_user_fmu(script, [ALICE / "model.py", ALICE / "offset.txt"], tmp_path / "out"), logging_on=False).initialize()
    try:
        with pytest.raises(FMICallException) as refused:
            instance.fmu.doStep(0.0, 0.1)
        assert refused.value.status == 2  # fmi2Discard
        assert instance.log == [(2, "fmi2DoStep at t = 0 s: do_step returned None, which refuses the step (fmi2Discard): a do_step "
                                    "returns True for a step taken")]
    finally:
        instance.free()
