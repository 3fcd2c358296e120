"""Documented options of the command line, each exercised end to end in a subprocess, with
expectations computed apart from the code path under test (the master's Python API, the CSV
itself, the model description)."""
import subprocess
import sys
import zipfile

import numpy as np
from fmpy import read_model_description
from fmpy.util import read_csv

from cosim.master import Master
from cosim.ssp import SSD, write_ssp
from cosim.system import paper_system


def cosim(*args, cwd):
    return subprocess.run([sys.executable, "-m", "cosim", *args], capture_output=True, text=True, cwd=cwd)


def fmu_dir(fmus):
    return str(next(iter(fmus.values())).parent)


def test_build_writes_the_four_fmus_where_asked(tmp_path):
    done = cosim("build", "--out", "here", cwd=tmp_path)
    assert done.returncode == 0, done.stderr
    built = sorted(p.name for p in (tmp_path / "here").iterdir())
    assert built == ["ANFTSMController.fmu", "APIDSMController.fmu", "ITSMController.fmu", "TwoLinkArm.fmu"]
    for name in built:
        md = read_model_description(str(tmp_path / "here" / name))
        assert md.coSimulation.modelIdentifier == name[:-4]


def test_run_with_a_larger_step_keeps_its_grid(fmus, tmp_path):
    done = cosim("run", "--stop-time", "0.1", "--step", "0.002", "--output", "o.csv", "--fmu-dir", fmu_dir(fmus), "--quiet", cwd=tmp_path)
    assert done.returncode == 0, done.stderr
    rows = read_csv(str(tmp_path / "o.csv"))
    assert len(rows) == 51 and np.allclose(np.diff(rows["time"]), 0.002, rtol=0, atol=1e-12)


def test_a_system_file_takes_overrides(fmus, tmp_path):
    system = paper_system("apidsm", fmu_dir(fmus))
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


def test_the_horizon_is_the_window_of_the_printed_figures(fmus, tmp_path):
    done = cosim("run", "--stop-time", "1", "--horizon", "0.5", "--output", "o.csv", "--fmu-dir", fmu_dir(fmus), "--quiet", cwd=tmp_path)
    assert done.returncode == 0, done.stderr
    rows = read_csv(str(tmp_path / "o.csv"))
    t = rows["time"][rows["time"] <= 0.5 + 1e-12]
    e = np.abs(rows["controller.e[1]"][: len(t)])
    expected = float(np.sum((e[1:] + e[:-1]) / 2 * np.diff(t)))  # the trapezoid rule, by hand
    assert "over [0, 0.5] s" in done.stdout
    assert f"{expected:9.5f}" in done.stdout, (expected, done.stdout)


def test_reference_with_one_controller_reports_that_one(tmp_path):
    done = cosim("reference", "--controller", "itsm", "--stop-time", "0.5", "--horizon", "0.5", cwd=tmp_path)
    assert done.returncode == 0, done.stderr
    assert "ITSM" in done.stdout and "APIDSM" not in done.stdout and "ANFTSM" not in done.stdout


def test_host_env_without_the_check_prints_the_environment_only(fmus, tmp_path):
    done = cosim("host-env", "--no-check", "--fmu-dir", str(tmp_path / "nothing-here"), cwd=tmp_path)
    assert done.returncode == 0, done.stderr
    assert "PYTHONHOME=" in done.stdout and "check:" not in done.stdout
    assert not (tmp_path / "nothing-here").exists()


def test_validate_names_a_missing_file(tmp_path):
    done = cosim("validate", "gone.fmu", cwd=tmp_path)
    assert done.returncode != 0
    assert "gone.fmu" in done.stdout + done.stderr


def test_a_system_that_starts_later_writes_its_own_time_grid(fmus, tmp_path):
    system = paper_system("apidsm", fmu_dir(fmus))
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
