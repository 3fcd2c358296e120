"""A pythonfmu model declares what its outputs depend on (``output_dependencies``, a class or
instance attribute pythonfmu's own build ignores), `cosim build-fmu` writes it into the
ModelStructure of both standards (cosim/toolchain/structure.py), and frank's feedback loop of two users' FMUs (a DC motor, whose
outputs are states, and a PI speed controller with direct feedthrough) then exports and runs with
ordered Jacobi, equal to the loop written by hand with his classes.  Without the declaration the
loop is an algebraic loop whose error names the ways out, and it exports and runs with Jacobi,
which the archive carries."""
import importlib.util
import zipfile
from pathlib import Path

import pytest
from fmpy import read_model_description
from fmpy.validation import validate_fmu

from cosim.cli import main as cosim
from cosim.master import simulate
from cosim.master.errors import AlgebraicLoopError, UsageError
from cosim.master.ssp import open_system, write_ssp
from cosim.master.system import Connection, System
from cosim.toolchain.user import build_user_fmu

FRANK = Path(__file__).parent / "users" / "frank"
H, STEPS = 1e-3, 400
LOOP = ["--connect", "motor.omega=pi.omega", "--connect", "pi.V=motor.V"]


def undeclared(folder: Path) -> dict[str, Path]:
    """frank's scripts without their output_dependencies, in ``folder``."""
    folder.mkdir()
    out = {}
    for name in ("DCMotor", "SpeedPI"):
        text = (FRANK / f"{name}.py").read_text()
        out[name] = folder / f"{name}.py"
        out[name].write_text("\n".join(line for line in text.splitlines() if "output_dependencies =" not in line) + "\n")
    return out


@pytest.fixture(scope="module")
def frank(tmp_path_factory):
    """{(model, declared, FMI version): its FMU}."""
    out = tmp_path_factory.mktemp("frank")
    plain = undeclared(out / "undeclared")
    fmus = {}
    for name in ("DCMotor", "SpeedPI"):
        for version in (2, 3):
            fmus[name, True, version] = build_user_fmu(FRANK / f"{name}.py", [], out / f"declared{version}", fmi_version=version)
        fmus[name, False, 2] = build_user_fmu(plain[name], [], out / "undeclared")
    return fmus


def loop(frank, declared=True, version=2, algorithm=None) -> System:
    return System(components={"motor": str(frank["DCMotor", declared, version]), "pi": str(frank["SpeedPI", declared, version])},
                  connections=[Connection("motor.omega", "pi.omega"), Connection("pi.V", "motor.V")],
                  stop_time=STEPS * H, step=H, algorithm=algorithm)


def franks_classes():
    classes = {}
    for name in ("DCMotor", "SpeedPI"):
        spec = importlib.util.spec_from_file_location(f"frank_{name}", FRANK / f"{name}.py")
        module = importlib.util.module_from_spec(spec)
        spec.loader.exec_module(module)
        classes[name] = getattr(module, name)
    return classes


def by_hand(jacobi: bool) -> tuple[list[float], list[float]]:
    """omega and V at every communication point, frank's classes driven by a loop of a few lines:
    ordered Jacobi hands omega to the controller and then its V to the motor, Jacobi reads both
    before setting either."""
    classes = franks_classes()
    motor, pi = classes["DCMotor"](instance_name="motor"), classes["SpeedPI"](instance_name="pi")
    omega, volts = [], []
    for k in range(STEPS + 1):
        if jacobi:
            w, v = motor.omega, pi.voltage()
            pi.omega, motor.V = w, v
        else:
            pi.omega = motor.omega
            motor.V = pi.voltage()
        omega.append(motor.omega)
        volts.append(pi.voltage())
        if k < STEPS:
            motor.do_step(k * H, H)
            pi.do_step(k * H, H)
    return omega, volts


def test_declared_dependencies_are_the_model_structure_of_both_standards(frank):
    for version in (2, 3):
        motor, pi = (read_model_description(str(frank[name, True, version])) for name in ("DCMotor", "SpeedPI"))
        assert {u.variable.name: [d.name for d in u.dependencies] for u in motor.outputs} == {"i": [], "omega": []}
        assert {u.variable.name: [d.name for d in u.dependencies] for u in pi.outputs} == {"V": ["omega_ref", "omega"]}
        if version == 2:  # in initialization: its inputs and every parameter (FMI 3.0: the same, by value reference)
            assert {u.variable.name: [d.name for d in u.dependencies] for u in pi.initialUnknowns} == {"V": ["kp", "ki", "omega_ref", "omega"]}
        assert validate_fmu(str(frank["DCMotor", True, version])) == []
    three = zipfile.ZipFile(frank["SpeedPI", True, 3]).read("modelDescription.xml").decode()
    assert '<Output valueReference="4" dependencies="2 3"' in three and '<InitialUnknown valueReference="4" dependencies="0 1 2 3"' in three
    plain = read_model_description(str(frank["SpeedPI", False, 2]))
    assert [u.dependencies for u in plain.outputs] == [None]  # unsaid: every input, as pythonfmu's build has it


def test_the_declared_loop_runs_with_ordered_jacobi_as_the_loop_by_hand_in_both_standards(frank):
    omega, volts = by_hand(jacobi=False)
    for version in (2, 3):
        r = simulate(loop(frank, version=version), progress=False)
        assert list(r["motor.omega"]) == omega and list(r["pi.V"]) == volts
    assert 0.05 < omega[-1] < 1.2 and omega[-1] != by_hand(jacobi=True)[0][-1]  # it moves, and Jacobi's one-step delay shows


def test_the_declared_loop_exports_and_its_archive_runs_it(frank, tmp_path, capsys):
    archive = tmp_path / "loop.ssp"
    assert cosim(["export", "--fmu", f"motor={frank['DCMotor', True, 2]}", "--fmu", f"pi={frank['SpeedPI', True, 2]}", *LOOP,
                  "--step", str(H), "--stop-time", str(STEPS * H), "--out", str(archive)]) == 0
    assert list(simulate(archive, progress=False)["motor.omega"]) == by_hand(jacobi=False)[0]


def test_an_undeclared_loop_is_refused_naming_the_ways_out_and_exports_and_runs_with_jacobi(frank, tmp_path, capsys):
    with pytest.raises(AlgebraicLoopError) as info:
        simulate(loop(frank, declared=False), progress=False)
    said = str(info.value)
    assert said.startswith("algebraic loop (a cycle of direct feedthrough) through motor.V -> motor.omega -> pi.omega -> pi.V")
    assert "motor.omega, pi.V declare no dependencies" in said and "output_dependencies" in said and "--algorithm jacobi" in said

    fmus = ["--fmu", f"motor={frank['DCMotor', False, 2]}", "--fmu", f"pi={frank['SpeedPI', False, 2]}", *LOOP,
            "--step", str(H), "--stop-time", str(STEPS * H)]
    capsys.readouterr()
    assert cosim(["export", *fmus, "--out", str(tmp_path / "refused.ssp")]) == 1
    assert "--algorithm jacobi" in capsys.readouterr().err and not (tmp_path / "refused.ssp").exists()
    archive = tmp_path / "loop.ssp"
    assert cosim(["export", *fmus, "--algorithm", "jacobi", "--out", str(archive)]) == 0
    with open_system(archive) as system:
        assert system.algorithm == "jacobi"
    omega = by_hand(jacobi=True)[0]
    assert list(simulate(archive, progress=False)["motor.omega"]) == omega
    capsys.readouterr()
    assert cosim(["run", str(archive)]) == 0
    said = capsys.readouterr().out
    assert f"ran {STEPS} steps to t = {STEPS * H:g} s with jacobi (the system's algorithm)" in said
    assert f"motor.omega  {omega[-1]!r}" in said
    with pytest.raises(AlgebraicLoopError):  # asked for, ordered Jacobi refuses the loop still
        simulate(archive, algorithm="ordered-jacobi", progress=False)


def test_an_archives_algorithm_survives_its_round_trip_and_a_wrong_one_is_refused(frank, tmp_path):
    archive = write_ssp(loop(frank, algorithm="jacobi"), tmp_path / "loop.ssp")
    with open_system(archive) as system:
        assert system.algorithm == "jacobi"
    with open_system(write_ssp(loop(frank), tmp_path / "plain.ssp")) as system:
        assert system.algorithm is None
    with zipfile.ZipFile(archive) as z:
        ssd = z.read("SystemStructure.ssd").decode().replace('name="jacobi"', 'name="euler"')
    (tmp_path / "SystemStructure.ssd").write_text(ssd)
    (tmp_path / "resources").mkdir()
    with zipfile.ZipFile(archive) as z:
        z.extractall(tmp_path, [n for n in z.namelist() if n.startswith("resources/")])
    with pytest.raises(UsageError, match=r"SystemStructure.ssd: the org.apidsm-cosim annotation's Algorithm name 'euler' is not "
                                         r"one of ordered-jacobi, gauss-seidel, jacobi"):
        with open_system(tmp_path / "SystemStructure.ssd"):
            pass


WRONG = {  # the attribute as written -> what the build says
    '["V"]': "output_dependencies is ['V']: output_dependencies maps an output's name to the names of the inputs it depends on",
    '{"W": ()}': "output_dependencies names 'W', which is not an output of the model (its outputs: V)",
    '{"V": "omega"}': "output_dependencies['V'] is 'omega': output_dependencies maps",
    '{"V": ("theta",)}': "output_dependencies['V'] names 'theta', which is not an input of the model (its inputs: omega_ref, omega)",
}


@pytest.mark.parametrize("written", WRONG)
def test_a_wrong_declaration_is_refused_naming_the_entry_and_the_rule(written, tmp_path):
    script = tmp_path / "SpeedPI.py"
    script.write_text((FRANK / "SpeedPI.py").read_text().replace('{"V": ("omega_ref", "omega")}', written))
    with pytest.raises(UsageError) as info:
        build_user_fmu(script, [], tmp_path / "out")
    assert str(info.value).startswith(f"{str(script)!r}: {WRONG[written]}"), info.value
    assert list((tmp_path / "out").iterdir()) == []  # no FMU left


def test_an_instance_attribute_declares_as_a_class_attribute_does(tmp_path):
    """pythonfmu reads its own attributes (description, default_experiment) from the class or the
    instance; so does the build for output_dependencies."""
    script = tmp_path / "SpeedPI.py"
    text = (FRANK / "SpeedPI.py").read_text().replace('    output_dependencies = {"V": ("omega_ref", "omega")}\n', "")
    script.write_text(text.replace("        super().__init__(**kwargs)\n",
                                   '        super().__init__(**kwargs)\n        self.output_dependencies = {"V": {"omega"}}\n'))
    md = read_model_description(str(build_user_fmu(script, [], tmp_path / "out")))
    assert [[d.name for d in u.dependencies] for u in md.outputs] == [["omega"]]


def test_the_declaring_script_is_still_a_model_pythonfmus_own_build_takes(tmp_path):
    """pythonfmu's builder, as `pythonfmu build` runs it, ignores the attribute: the script stays
    a valid model for it (and gets its usual description, outputs on every input)."""
    import subprocess
    import sys

    done = subprocess.run([sys.executable, "-m", "pythonfmu", "build", "-f", str(FRANK / "SpeedPI.py"), "-d", str(tmp_path)],
                          capture_output=True, text=True, cwd=tmp_path)
    assert done.returncode == 0, done.stderr
    assert [u.dependencies for u in read_model_description(str(tmp_path / "SpeedPI.fmu")).outputs] == [None]


def test_a_pythonfmu3_model_declares_the_same_way(tmp_path):
    """erin's thermostat (PythonFMU3's Fmi3Slave): its heat follows the temperature at once, its
    step count does not."""
    erin = Path(__file__).parent / "users" / "erin"
    script = tmp_path / "Thermostat3.py"
    script.write_text((erin / "Thermostat3.py").read_text().replace(
        '    description = "a proportional thermostat"\n',
        '    description = "a proportional thermostat"\n    output_dependencies = {"heat": ("temperature",), "steps": ()}\n'))
    md = read_model_description(str(build_user_fmu(script, [erin / "control.py"], tmp_path / "out", fmi_version=3)))
    assert {u.variable.name: None if u.dependencies is None else [d.name for d in u.dependencies] for u in md.outputs} == \
        {"heat": ["temperature"], "heating": None, "steps": []}
