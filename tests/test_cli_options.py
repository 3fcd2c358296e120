"""Documented options of the command line, each exercised end to end in a subprocess, with
expectations computed apart from the code path under test (the master's Python API, the CSV
itself, the model description)."""
import zipfile

import numpy as np
import pytest
from fmi_helpers import REFERENCE_FMUS, edited_fmu
from fmpy import read_model_description
from fmpy.util import read_csv

from cosim.master import Master
from cosim.master.ssp import SSD, write_ssp
from cosim.paper.system import paper_system

pytestmark = pytest.mark.slow  # starts processes of its own



def test_build_writes_the_four_fmus_where_asked(cosim, tmp_path):
    done = cosim("build", "--out", "here", cwd=tmp_path)
    assert done.returncode == 0, done.stderr
    built = sorted(p.name for p in (tmp_path / "here").iterdir())
    assert built == ["ANFTSMController.fmu", "APIDSMController.fmu", "ITSMController.fmu", "TwoLinkArm.fmu"]
    for name in built:
        md = read_model_description(str(tmp_path / "here" / name))
        assert md.coSimulation.modelIdentifier == name[:-4]


def test_run_with_a_larger_step_keeps_its_grid(cosim, fmus, tmp_path, fmu_dir):
    done = cosim("run", "--stop-time", "0.1", "--step", "0.002", "--output", "o.csv", "--fmu-dir", fmu_dir, "--quiet", cwd=tmp_path)
    assert done.returncode == 0, done.stderr
    rows = read_csv(str(tmp_path / "o.csv"))
    assert len(rows) == 51 and np.allclose(np.diff(rows["time"]), 0.002, rtol=0, atol=1e-12)


def test_a_system_file_takes_overrides(cosim, fmus, tmp_path, fmu_dir):
    system = paper_system("apidsm", fmu_dir)
    system.stop_time = 0.2
    write_ssp(system, tmp_path / "p.ssp")
    for name, extra in (("plain.csv", []), ("heavy.csv", ["--set", "plant.m2=1.8"])):
        done = cosim("run", "p.ssp", *extra, "--output", name, "--quiet", cwd=tmp_path)
        assert done.returncode == 0, done.stderr
    plain, heavy = read_csv(str(tmp_path / "plain.csv")), read_csv(str(tmp_path / "heavy.csv"))
    system.parameters["plant.m2"] = 1.8
    with Master(system) as m:
        expected = m.run()
    assert np.array_equal(heavy["plant.q[1]"], np.array(expected.column("plant.q[1]")))
    assert not np.array_equal(plain["plant.q[1]"], heavy["plant.q[1]"])


def test_the_horizon_is_the_window_of_the_printed_figures(cosim, fmus, tmp_path, fmu_dir):
    done = cosim("run", "--stop-time", "1", "--horizon", "0.5", "--output", "o.csv", "--fmu-dir", fmu_dir, "--quiet", cwd=tmp_path)
    assert done.returncode == 0, done.stderr
    rows = read_csv(str(tmp_path / "o.csv"))
    t = rows["time"][rows["time"] <= 0.5 + 1e-12]
    e = np.abs(rows["controller.e[1]"][: len(t)])
    expected = float(np.sum((e[1:] + e[:-1]) / 2 * np.diff(t)))  # the trapezoid rule, by hand
    assert "over [0, 0.5] s" in done.stdout
    assert f"{expected:9.5f}" in done.stdout, (expected, done.stdout)


def test_reference_with_one_controller_reports_that_one(cosim, tmp_path):
    done = cosim("reference", "--controller", "itsm", "--stop-time", "0.5", "--horizon", "0.5", cwd=tmp_path)
    assert done.returncode == 0, done.stderr
    assert "ITSM" in done.stdout and "APIDSM" not in done.stdout and "ANFTSM" not in done.stdout


def test_host_env_without_the_check_prints_the_environment_only(cosim, fmus, tmp_path):
    done = cosim("host-env", "--no-check", "--fmu-dir", str(tmp_path / "nothing-here"), cwd=tmp_path)
    assert done.returncode == 0, done.stderr
    assert "LD_PRELOAD=" in done.stdout and "check:" not in done.stdout
    assert not (tmp_path / "nothing-here").exists()


def test_validate_names_a_missing_file(cosim, tmp_path):
    done = cosim("validate", "gone.fmu", cwd=tmp_path)
    assert done.returncode != 0
    assert "gone.fmu" in done.stdout + done.stderr


def test_a_system_that_starts_later_writes_its_own_time_grid(cosim, fmus, tmp_path, fmu_dir):
    system = paper_system("apidsm", fmu_dir)
    system.stop_time = 1.1
    archive = write_ssp(system, tmp_path / "p.ssp")
    with zipfile.ZipFile(archive) as z:
        files = {n: z.read(n) for n in z.namelist()}
    files[SSD] = files[SSD].replace(b'startTime="0.0"', b'startTime="1.0"')
    with zipfile.ZipFile(tmp_path / "late.ssp", "w") as z:
        for name, data in files.items():
            z.writestr(name, data)
    done = cosim("run", "late.ssp", "--output", "o.csv", "--quiet", cwd=tmp_path)
    assert done.returncode == 0, done.stderr
    rows = read_csv(str(tmp_path / "o.csv"))
    assert rows["time"][0] == 1.0 and abs(rows["time"][-1] - 1.1) < 1e-12 and len(rows) == 101




def test_validate_names_a_missing_description_a_missing_step_and_an_undefined_unit(cosim, fmus, tmp_path):
    def edit(xml):
        xml = xml.replace(b' description="mass of link 1 (true plant); must be &gt; 0"', b"", 1)
        start = xml.index(b"<DefaultExperiment")
        end = xml.index(b"/>", start) + 2
        return xml[:start] + xml[end:]

    edited_fmu(fmus["TwoLinkArm"], tmp_path / "worse.fmu", edit)
    edited_fmu(fmus["TwoLinkArm"], tmp_path / "slug.fmu", lambda xml: xml.replace(b'unit="kg"', b'unit="slug"', 1))
    done = cosim("validate", "worse.fmu", "slug.fmu", cwd=tmp_path)
    assert done.returncode == 1, done.stdout  # FMPy's unit error; the two others are our recommendations
    assert "worse.fmu: 2 warnings\n" in done.stdout and "slug.fmu: 1 error\n" in done.stdout
    assert cosim("validate", "--strict", "worse.fmu", "slug.fmu", cwd=tmp_path).returncode == 3
    for words in ("variable 'm1' has no description", "no DefaultExperiment with a stepSize",
                  'The unit "slug" of variable "m1"'):  # the last is FMPy's own check
        assert words in done.stdout, done.stdout


def test_validate_caps_its_exit_code_at_125(cosim, tmp_path):
    for i in range(130):
        (tmp_path / f"junk{i}.fmu").write_text("not a zip")
    done = cosim("validate", *[f"junk{i}.fmu" for i in range(130)], cwd=tmp_path)
    assert done.returncode == 125 and done.stdout.count(": 1 error\n") == 130


def test_export_writes_the_step_it_is_given(cosim, fmus, tmp_path, fmu_dir):
    done = cosim("export", "--out", "e.ssp", "--step", "0.002", "--stop-time", "1", "--fmu-dir", fmu_dir, cwd=tmp_path)
    assert done.returncode == 0, done.stderr
    with zipfile.ZipFile(tmp_path / "e.ssp") as z:
        ssd = z.read(SSD).decode()
    assert 'baseStepSize="0.002"' in ssd and 'stepSize="0.002"' in ssd and 'stopTime="1.0"' in ssd


def test_compare_honours_step_set_and_algorithm(cosim, fmus, tmp_path, fmu_dir):
    """Each option changes the figures the way the same option changes the monolithic loop or
    the master's run: --step and --set exactly as `cosim reference` on that grid does not, so they
    are checked against a co-simulation through the API."""
    import json

    args = ["compare", "--stop-time", "0.6", "--horizon", "0.6", "--fmu-dir", fmu_dir, "--quiet"]
    runs = {
        "plain": [],
        "step": ["--step", "0.002"],
        "set": ["--set", "plant.m2=1.8"],
        "jacobi": ["--algorithm", "jacobi"],
    }
    figures = {}
    for name, extra in runs.items():
        done = cosim(*args, *extra, "--json", f"{name}.json", cwd=tmp_path)
        assert done.returncode == 0, done.stderr
        figures[name] = json.loads((tmp_path / f"{name}.json").read_text())
    for name in ("step", "set", "jacobi"):
        assert figures[name]["APIDSM"]["joint1"]["IAE"] != figures["plain"]["APIDSM"]["joint1"]["IAE"], name
    system = paper_system("apidsm", fmu_dir)
    system.stop_time, system.step = 0.6, 0.002
    with Master(system) as m:
        r = m.run()
    e = np.abs(np.array(r.column("controller.e[1]")))
    expected = float(np.sum((e[1:] + e[:-1]) / 2 * np.diff(np.array(r.column("time")))))
    assert figures["step"]["APIDSM"]["joint1"]["IAE"] == pytest.approx(expected, rel=1e-12)


def test_the_rows_before_an_fmu_fault_are_written_to_the_output(cosim, toy_fmus, tmp_path):
    from cosim.master.system import Connection, System

    system = System(components={"clock": str(toy_fmus["Integrator"]), "bad": str(toy_fmus["Faulty"])},
                    connections=[Connection("clock.y", "bad.u")], parameters={"bad.mode": 5, "bad.fault_time": 0.3},
                    stop_time=1.0, step=0.1)
    write_ssp(system, tmp_path / "faulty.ssp")
    done = cosim("run", "faulty.ssp", "--output", "o.csv", "--quiet", cwd=tmp_path)
    assert done.returncode != 0 and "announced error" in done.stderr
    rows = read_csv(str(tmp_path / "o.csv"))
    assert np.allclose(rows["time"], [0.0, 0.1, 0.2, 0.3]) and np.allclose(rows["clock.y"], [0.0, 0.1, 0.2, 0.3])


def test_version_names_the_package_version(cosim, tmp_path):
    from importlib.metadata import version

    done = cosim("--version", cwd=tmp_path)
    assert done.returncode == 0 and done.stdout.strip() == f"cosim {version('apidsm-cosim')}"


def test_a_system_that_is_no_system_file_is_named_with_what_a_system_is(cosim, fmus, tmp_path):
    (tmp_path / "notes.txt").write_text("hello")
    done = cosim("run", "notes.txt", cwd=tmp_path)
    lines = done.stderr.strip().splitlines()
    assert done.returncode != 0 and len(lines) == 1, done.stderr
    assert "system 'notes.txt': SYSTEM must be an .fmu, an .ssp archive, an .ssd file or a folder holding SystemStructure.ssd" in lines[0]


def test_an_interruption_without_a_message_still_says_interrupted(monkeypatch, capsys):
    """Ctrl-C inside a subcommand that adds no words (cosim robustness's pool) printed "cosim: "."""
    from cosim import cli
    from cosim.commands import reference

    def interrupted(**kwargs):
        raise KeyboardInterrupt()

    monkeypatch.setattr(reference, "cmd_reference", interrupted)
    assert cli.main(["reference"]) == 130
    assert capsys.readouterr().err == "cosim: interrupted\n"




@pytest.mark.skipif(not REFERENCE_FMUS.is_dir(), reason=f"the Modelica Association's Reference FMUs are not at {REFERENCE_FMUS}")
@pytest.mark.parametrize("name", ["Dahlquist", "Feedthrough", "Stair"])
def test_validate_passes_the_reference_fmus_and_only_warns_about_our_recommendations(cosim, tmp_path, name):
    fmu = REFERENCE_FMUS / f"{name}.fmu"
    done = cosim("validate", str(fmu), cwd=tmp_path)
    assert done.returncode == 0, done.stdout  # FMPy's validator finds nothing either
    assert "error" not in done.stdout
    strict = cosim("validate", "--strict", str(fmu), cwd=tmp_path)
    warned = done.stdout.count("  - warning: ")
    assert strict.returncode == min(warned, 125) and (warned > 0) == (" warning" in done.stdout.splitlines()[0])
