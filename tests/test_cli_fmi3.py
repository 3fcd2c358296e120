"""`--fmi-version 3` at the command line: the paper's scenario on FMI 3.0 FMUs gives the FMI 2.0
file to the byte, an exported SSP of them runs, and the mistakes are named."""
import pytest

pytestmark = pytest.mark.slow  # starts processes of its own


def test_the_paper_scenario_on_fmi3_fmus_writes_the_fmi2_file_to_the_byte(cosim, fmu_dir, fmus3, tmp_path):
    folder3 = str(next(iter(fmus3.values())).parent)
    common = ["run", "--stop-time", "2.2", "--quiet", "--controller", "itsm"]
    two = cosim(*common, "--fmu-dir", fmu_dir, "--output", "two.csv", cwd=tmp_path)
    three = cosim(*common, "--fmi-version", "3", "--fmu-dir", folder3, "--output", "three.csv", cwd=tmp_path)
    assert two.returncode == three.returncode == 0, three.stderr
    assert (tmp_path / "two.csv").read_bytes() == (tmp_path / "three.csv").read_bytes()
    assert two.stdout.replace("two.csv", "X") == three.stdout.replace("three.csv", "X")  # the same table
    said = cosim(*common, "--fmu-dir", folder3, "--output", "said.csv", cwd=tmp_path)  # the FMUs say their version
    assert said.returncode == 0 and (tmp_path / "said.csv").read_bytes() == (tmp_path / "three.csv").read_bytes(), said.stderr


def test_an_exported_fmi3_ssp_runs_as_the_built_in_system(cosim, fmus3, tmp_path):
    folder3 = str(next(iter(fmus3.values())).parent)
    assert cosim("export", "--fmi-version", "3", "--fmu-dir", folder3, "--stop-time", "1", "--out", "p.ssp", cwd=tmp_path).returncode == 0
    done = [cosim("run", *where, "--quiet", "--output", f"{name}.csv", cwd=tmp_path)
            for name, where in (("ssp", ["p.ssp"]), ("built-in", ["--fmi-version", "3", "--fmu-dir", folder3, "--stop-time", "1"]))]
    assert all(d.returncode == 0 for d in done), [d.stderr for d in done]
    assert (tmp_path / "ssp.csv").read_bytes() == (tmp_path / "built-in.csv").read_bytes()


@pytest.mark.parametrize("args, words", [
    (["run", "--fmi-version", "4"], "argument --fmi-version: invalid choice: 4 (choose from 2, 3)"),
    (["run", "x.ssp", "--fmi-version", "3"], "--fmi-version chooses the FMUs of the built-in paper system; a SYSTEM file brings its own"),
    (["run", "--fmi-version", "3", "--fmu-dir", "{fmu_dir}"],
     "--fmu-dir '{fmu_dir}' holds TwoLinkArm.fmu of FMI 2.0, and FMI 3.0 FMUs were asked for (--fmi-version 3)"),
])
def test_fmi_version_mistakes_are_named_in_one_line(cosim, fmu_dir, tmp_path, args, words):
    done = cosim(*[a.format(fmu_dir=fmu_dir) for a in args], cwd=tmp_path)
    assert done.returncode != 0 and words.format(fmu_dir=fmu_dir) in done.stderr and "Traceback" not in done.stderr
    assert len(done.stderr.strip().splitlines()) == 1, done.stderr


def test_validate_checks_our_fmi3_fmus(cosim, fmus3, tmp_path):
    folder3 = str(next(iter(fmus3.values())).parent)
    done = cosim("validate", "--fmi-version", "3", "--fmu-dir", folder3, cwd=tmp_path)
    assert done.returncode == 0, done.stdout + done.stderr
    assert sorted(line.split("/")[-1] for line in done.stdout.splitlines()) == sorted(f"{n}.fmu: ok" for n in fmus3)


def test_each_fmi3_fmus_documentation_says_it_is_the_fmi3_build(fmus3):
    import zipfile

    for fmu in fmus3.values():
        page = zipfile.ZipFile(fmu).read("documentation/index.html").decode()
        assert "This is the FMI 3.0 build of the model" in page and "Windows x86_64 (binaries/x86_64-windows/)" in page
        assert "glibc 2.17 or newer on x86_64 (binaries/x86_64-linux/) and aarch64 (binaries/aarch64-linux/)" in page
        assert {n.split("/")[1] for n in zipfile.ZipFile(fmu).namelist() if n.startswith("binaries/")} == {
            "x86_64-linux", "aarch64-linux", "x86_64-windows"}
