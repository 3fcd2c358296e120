"""`cosim compare` and `cosim validate` end to end, in subprocesses."""
import io
import json

import matplotlib.image
import numpy as np
import pytest
from fmi_helpers import edited_fmu

from cosim.master.progress import Progress

pytestmark = pytest.mark.slow  # starts processes of its own



def test_compare_prints_table3_writes_the_reference_json_shape_and_ten_figures(cosim, fmus, tmp_path, fmu_dir):
    grid = ["--stop-time", "1", "--horizon", "1"]
    done = cosim("compare", *grid, "--json", "co.json", "--plots", "figs", "--fmu-dir", fmu_dir, "--quiet", cwd=tmp_path)
    assert done.returncode == 0, done.stderr
    ref = cosim("reference", "--controller", "all", *grid, "--json", "ref.json", cwd=tmp_path)
    assert ref.returncode == 0, ref.stderr
    co, mono = json.loads((tmp_path / "co.json").read_text()), json.loads((tmp_path / "ref.json").read_text())
    assert co.keys() == mono.keys() == {"APIDSM", "ITSM", "ANFTSM"}
    for law in co:  # the co-simulation is the monolithic loop to the bit, so the figures agree
        for joint in ("joint1", "joint2"):
            for key in ("IAE", "ITAE", "TV"):
                assert co[law][joint][key] == pytest.approx(mono[law][joint][key], rel=1e-9)
    for word in ("APIDSM", "ITSM", "ANFTSM", "paper", "chattering"):
        assert word in done.stdout
    figures = sorted(p.name for p in (tmp_path / "figs").iterdir())
    assert [f[:5] for f in figures] == [f"fig{n:02d}" for n in range(4, 14)]
    images = []
    for f in figures:
        data = (tmp_path / "figs" / f).read_bytes()
        assert data[:8] == b"\x89PNG\r\n\x1a\n" and len(data) > 10_000
        image = matplotlib.image.imread(tmp_path / "figs" / f)
        assert image.shape[0] > 200 and image.shape[1] > 200 and image[..., :3].std() > 0.01, f  # drawn, not blank
        images.append(image)
    for i in range(len(images)):  # ten different figures, not one drawn ten times
        for j in range(i):
            assert images[i].shape != images[j].shape or not np.array_equal(images[i], images[j]), (figures[i], figures[j])


def test_validate_passes_our_fmus_and_counts_the_problems_of_others(cosim, fmus, tmp_path, fmu_dir):
    ok = cosim("validate", "--fmu-dir", fmu_dir, cwd=tmp_path)
    assert ok.returncode == 0 and ok.stdout.count(": ok") == 4, ok.stdout + ok.stderr
    # an FMU whose outputs lost their dependencies, and a file that is not an FMU
    edited_fmu(fmus["TwoLinkArm"], tmp_path / "nodeps.fmu", lambda xml: xml.replace(b' dependencies=""', b""))
    (tmp_path / "junk.fmu").write_text("not a zip")
    bad = cosim("validate", "nodeps.fmu", "junk.fmu", cwd=tmp_path)
    assert bad.returncode == 1, bad.stdout  # the non-zip; outputs without dependencies are allowed by the standard
    assert "nodeps.fmu: 4 warnings\n" in bad.stdout and "junk.fmu: 1 error\n" in bad.stdout
    assert "  - warning: output 'q[1]' declares no dependencies" in bad.stdout and "  - error: " in bad.stdout and "not a zip archive" in bad.stdout
    strict = cosim("validate", "--strict", "nodeps.fmu", "junk.fmu", cwd=tmp_path)
    assert strict.returncode == 4 + 1 and strict.stdout == bad.stdout


class _Terminal(io.StringIO):
    def isatty(self):
        return True


def test_the_progress_bar_draws_on_a_terminal_only_and_clears_its_line():
    term, pipe = _Terminal(), io.StringIO()
    for stream in (term, pipe):
        with Progress(stream=stream, delay=0.0) as progress:
            for k in range(1001):
                progress.update(k, 1000)
    assert "100.0%" in term.getvalue() and term.getvalue().endswith("\r")
    assert pipe.getvalue() == ""
    quiet = _Terminal()
    with Progress(enabled=False, stream=quiet, delay=0.0) as progress:
        progress.update(1000, 1000)
    assert quiet.getvalue() == ""


def test_host_env_prints_the_preload_and_checks_the_fmus_in_a_bare_interpreter(cosim, fmus, tmp_path, fmu_dir):
    done = cosim("host-env", "--fmu-dir", fmu_dir, cwd=tmp_path)
    assert done.returncode == 0, done.stdout + done.stderr
    assert "export LD_PRELOAD=" in done.stdout and "libpython3" in done.stdout
    assert "PYTHONHOME" not in done.stdout  # the interpreter our FMUs start reads none
    assert done.stdout.count(": ok") == 4 and "-I -S" in done.stdout


def test_validate_finds_an_fmu_whose_state_restore_is_broken(cosim, toy_fmus, tmp_path):
    """Forgetful.fmu claims canGetAndSetFMUstate and restores nothing: the dynamic check steps on
    from a restored state and compares."""
    done = cosim("validate", str(toy_fmus["Forgetful"]), cwd=tmp_path)
    assert done.returncode == 1, done.stdout + done.stderr
    assert "Forgetful.fmu" in done.stdout and "stepping again from a restored state gave different outputs" in done.stdout


def test_a_controller_override_goes_to_the_laws_that_have_it_and_says_which_lack_it(cosim, fmus, tmp_path, fmu_dir):
    done = cosim("compare", "--stop-time", "0.6", "--quiet", "--set", "controller.k3[1]=20", "--json", "k.json", "--fmu-dir", fmu_dir, cwd=tmp_path)
    assert done.returncode == 0, done.stderr
    assert "note: --set controller.k3[1] applies to APIDSM only; ITSM, ANFTSM have no variable 'k3[1]'" in done.stderr
    plain = cosim("compare", "--stop-time", "0.6", "--quiet", "--json", "p.json", "--fmu-dir", fmu_dir, cwd=tmp_path)
    changed, unchanged = (json.loads((tmp_path / f"{n}.json").read_text()) for n in ("k", "p"))
    assert changed["ITSM"] == unchanged["ITSM"] and changed["ANFTSM"] == unchanged["ANFTSM"]
    assert changed["APIDSM"] != unchanged["APIDSM"] and plain.returncode == 0
    done = cosim("compare", "--stop-time", "0.6", "--quiet", "--set", "controller.k9[1]=20", "--fmu-dir", fmu_dir, cwd=tmp_path)
    assert done.returncode == 1 and done.stderr == "cosim: error: --set controller.k9[1]: no law's controller has a variable 'k9[1]'\n"


@pytest.mark.parametrize("fmt, magic", [("svg", b"<?xml"), ("pdf", b"%PDF")])
def test_compare_writes_vector_figures_when_asked(cosim, fmus, tmp_path, fmt, magic, fmu_dir):
    done = cosim("compare", "--stop-time", "0.6", "--plots", "figs", "--format", fmt, "--fmu-dir", fmu_dir, "--quiet", cwd=tmp_path)
    assert done.returncode == 0, done.stderr
    figures = sorted((tmp_path / "figs").iterdir())
    assert len(figures) == 10 and all(f.suffix == f".{fmt}" and f.read_bytes().startswith(magic) for f in figures)


def test_the_figures_label_their_units_and_draw_the_proposed_law_on_top(fmus, monkeypatch, tmp_path, fmu_dir):
    import matplotlib.pyplot as plt

    from cosim.master import Master
    from cosim.paper.plots import write_figures
    from cosim.paper.system import paper_system
    results = {}
    for law, label in (("apidsm", "APIDSM"), ("itsm", "ITSM"), ("anftsm", "ANFTSM")):
        system = paper_system(law, fmu_dir)
        system.stop_time = 0.2
        with Master(system) as master:
            results[label] = master.run()
    drawn = {}
    monkeypatch.setattr(plt, "close", lambda fig: drawn.__setitem__(fig.get_suptitle(), fig))
    write_figures(results, tmp_path)
    assert [ax.get_ylabel() for ax in drawn["Sliding variables"].axes] == ["joint 1 [rad/s]", "joint 2 [rad/s]"]
    assert [ax.get_ylabel() for ax in drawn["Adaptive estimates"].axes] == ["a_hat[0] [N m]", "a_hat[1] [N m/rad]", "a_hat[2] [N m s^2/rad^2]"]
    for ax in drawn["Control torques compared"].axes:
        top = max(ax.get_lines(), key=lambda line: line.get_zorder())
        assert top.get_label() == "APIDSM" and sum(line.get_zorder() == top.get_zorder() for line in ax.get_lines()) == 1
