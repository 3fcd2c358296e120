"""`cosim run` end to end in a subprocess: CSV output, printed figures, one-line errors."""

import numpy as np
import pytest
from fmi_helpers import reference_fmu
from fmpy.util import read_csv

from cosim.paper.reference import simulate
from fmu_src.laws import make_law

pytestmark = pytest.mark.slow  # starts processes of its own



def test_run_writes_a_csv_that_fmpy_reads_and_matches_the_reference(cosim, fmus, tmp_path, fmu_dir):
    proc = cosim("run", "--stop-time", "0.5", "--output", "out.csv", "--output-interval", "0.01", "--fmu-dir", str(fmu_dir), "--horizon", "0.5", cwd=tmp_path)
    assert proc.returncode == 0, proc.stderr
    assert "APIDSM" in proc.stdout and "IAE" in proc.stdout
    data = read_csv(str(tmp_path / "out.csv"))
    assert {"time", "plant.q[1]", "controller.tau[2]", "controller.a_hat[0]"} <= set(data.dtype.names)
    ref = simulate(make_law("apidsm"), stop_time=0.5)
    np.testing.assert_allclose(data["time"], ref.time[::10], atol=1e-12)
    np.testing.assert_allclose(data["plant.q[1]"], ref.q[::10, 0], atol=1e-9)


@pytest.mark.parametrize(
    "args, words",
    [
        (["--set", "plant.m1=-1"], "parameter m1 = -1.0"),
        (["--set", "plant.nothing=1"], "no variable 'nothing'"),
        (["--set", "oops"], "instance.variable=value"),
        (["--set", "plant.m1=abc"], "cannot set 'plant.m1' to 'abc': Real 'plant.m1' takes a finite number"),
        (["--step", "0"], "--step"),
        (["--stop-time", "0.1005"], "whole number of steps"),
        (["--output-interval", "0.0015"], "whole multiple"),
        (["--controller", "pid"], "pid"),
    ],
)
def test_user_errors_are_one_line_without_traceback(cosim, fmus, tmp_path, args, words, fmu_dir):
    proc = cosim("run", "--stop-time", "0.1", "--fmu-dir", str(fmu_dir), *args, cwd=tmp_path)
    assert proc.returncode != 0
    lines = proc.stderr.strip().splitlines()
    assert len(lines) == 1 and words in lines[0], proc.stderr


def test_export_then_run_the_archive_gives_the_built_in_run(cosim, fmus, tmp_path, fmu_dir):
    common = ["--stop-time", "0.2", "--set", "plant.m2=1.7", "--fmu-dir", fmu_dir]
    assert cosim("export", "--controller", "anftsm", "--out", "s.ssp", *common, cwd=tmp_path).returncode == 0
    from_file = cosim("run", "s.ssp", "--output", "a.csv", "--quiet", cwd=tmp_path)
    built_in = cosim("run", "--controller", "anftsm", *common, "--output", "b.csv", cwd=tmp_path)
    assert from_file.returncode == 0 and built_in.returncode == 0, from_file.stderr + built_in.stderr
    assert (tmp_path / "a.csv").read_text() == (tmp_path / "b.csv").read_text()
    assert "ANFTSM" in from_file.stdout  # the law is recognised from the controller FMU


def test_record_patterns_choose_the_columns(cosim, fmus, tmp_path, fmu_dir):
    proc = cosim("run", "--stop-time", "0.01", "--record", "plant.*", "--record", "controller.tau[[]1]",
                 "--output", "r.csv", "--fmu-dir", fmu_dir, cwd=tmp_path)
    assert proc.returncode == 0, proc.stderr
    header = (tmp_path / "r.csv").read_text().splitlines()[0].split(",")
    assert header == ["time", "plant.q[1]", "plant.q[2]", "plant.qdot[1]", "plant.qdot[2]", "controller.tau[1]"]
    assert "ran 10 steps" in proc.stdout  # no IAE table without the error columns


@pytest.mark.parametrize(
    "args, words",
    [
        (["run", "missing.ssp"], "'missing.ssp' does not exist"),
        (["run", "x.ssp", "--controller", "itsm"], "a SYSTEM file brings its own"),
        (["run", "--record", "plant.nope*"], "matches no output"),
        (["export", "--out", "x.zip"], "must end in .ssp"),
        (["compare", "--stop-time", "1", "--horizon", "2"], "--horizon 2 must lie within the run, in (0, 1] s"),
    ],
)
def test_more_user_errors_are_one_line(cosim, fmus, tmp_path, args, words, fmu_dir):
    (tmp_path / "x.ssp").write_bytes(b"")
    proc = cosim(*args, "--fmu-dir", fmu_dir, cwd=tmp_path)
    lines = proc.stderr.strip().splitlines()
    assert proc.returncode != 0 and len(lines) == 1 and words in lines[0], proc.stderr


def test_run_honours_the_algorithm(cosim, fmus, tmp_path, fmu_dir):
    """--algorithm jacobi gives the master's Jacobi run to the digit written, and differs from the
    default ordered Jacobi (the controller then sees q one step old)."""
    from cosim.master import Master
    from cosim.paper.system import paper_system
    for algorithm in ("jacobi", "ordered-jacobi"):
        proc = cosim("run", "--stop-time", "0.2", "--algorithm", algorithm, "--output", f"{algorithm}.csv", "--fmu-dir", str(fmu_dir),
                     "--quiet", cwd=tmp_path)
        assert proc.returncode == 0, proc.stderr
    jacobi, ordered = (read_csv(str(tmp_path / f"{a}.csv")) for a in ("jacobi", "ordered-jacobi"))
    system = paper_system("apidsm", fmu_dir)
    system.stop_time = 0.2
    with Master(system, algorithm="jacobi") as m:
        expected = m.run()
    assert np.allclose(jacobi["plant.q[1]"], expected.column("plant.q[1]"), rtol=1e-12, atol=0)
    assert np.abs(jacobi["plant.q[1]"] - ordered["plant.q[1]"]).max() > 1e-6


@pytest.mark.parametrize("assignment, rule", [
    ("plant.substeps=1.5", "Integer 'plant.substeps' takes a whole number in [-2147483648, 2147483647]"),
    ("plant.substeps=3.0", "Integer 'plant.substeps' takes a whole number in [-2147483648, 2147483647]"),
    ("plant.substeps=99999999999999999999", "Integer 'plant.substeps' takes a whole number in [-2147483648, 2147483647]"),
    ("plant.substeps=4294967297", "Integer 'plant.substeps' takes a whole number in [-2147483648, 2147483647]"),
    ("plant.substeps=true", "Integer 'plant.substeps' takes a whole number"),
    ("plant.disturbance=2", "Boolean 'plant.disturbance' takes true or false"),
    ("plant.m2=true", "Real 'plant.m2' takes a finite number"),
    ("plant.tau[1]=100", "cannot set 'plant.tau[1]': it is an input connected to 'controller.tau[1]', which sets it at every step"),
    ("controller.q[1]=5", "cannot set 'controller.q[1]': it is an input connected to 'plant.q[1]', which sets it at every step"),
    ("plant.q[1]=5", "cannot set 'plant.q[1]': causality 'output', variability 'continuous' (only parameters and unconnected inputs can be set)"),
    ("plant.mm2=1", "instance 'plant' has no variable 'mm2'; did you mean 'm2'?"),
    ("plant.substeps=20000", "parameter substeps = 20000 violates the rule: must be an integer in [1, 10000]"),
])
def test_a_value_that_does_not_fit_the_variables_type_is_refused_before_the_run(cosim, fmus, tmp_path, assignment, rule, fmu_dir):
    done = cosim("run", "--stop-time", "0.01", "--set", assignment, "--fmu-dir", fmu_dir, "--quiet",
                 cwd=tmp_path)
    lines = done.stderr.strip().splitlines()
    assert done.returncode != 0 and len(lines) == 1, done.stderr
    instance, variable = assignment.split("=")[0].split(".")
    assert rule in lines[0] and f"'{instance}" in lines[0] and variable in lines[0]


def test_run_takes_one_fmu_alone_as_fmpy_runs_it(cosim, tmp_path):
    """Its DefaultExperiment (Stair: 0 to 10 s, step 0.2), its outputs, fmpy's rows: it asks to
    terminate at 9 s, and the row there is kept, as fmpy keeps it."""
    from fmpy import simulate_fmu

    stair = reference_fmu("Stair")
    done = cosim("run", str(stair), "--output", "s.csv", cwd=tmp_path)
    assert done.returncode == 0, done.stderr
    assert done.stderr.strip() == "note: the run ended early: instance 'Stair' asked to terminate at t = 9 s (its last successful time)"
    assert "wrote 46 rows up to t = 9 s" in done.stdout and "ran 45 steps to t = 9 s; 1 output recorded" in done.stdout
    ours, theirs = read_csv(str(tmp_path / "s.csv")), simulate_fmu(str(stair), step_size=0.2, output_interval=0.2)
    assert ours.dtype.names == ("time", "Stair.counter")
    np.testing.assert_allclose(ours["time"], theirs["time"], rtol=0, atol=1e-12)  # the CSV writes 0.6, fmpy has 3 * 0.2
    np.testing.assert_array_equal(ours["Stair.counter"], theirs["counter"])


def test_set_reaches_a_lone_fmus_parameter_by_its_model_name(cosim, tmp_path):
    from fmpy import simulate_fmu

    dahlquist = reference_fmu("Dahlquist")
    done = cosim("run", str(dahlquist), "--set", "Dahlquist.k=2", "--stop-time", "1", "--output", "d.csv", cwd=tmp_path)
    assert done.returncode == 0, done.stderr
    theirs = simulate_fmu(str(dahlquist), stop_time=1.0, step_size=0.1, output_interval=0.1, start_values={"k": 2.0})
    np.testing.assert_array_equal(read_csv(str(tmp_path / "d.csv"))["Dahlquist.x"], theirs["x"])


def test_export_makes_an_ssp_of_fmus_named_on_the_command_line_that_runs_as_connected(cosim, tmp_path):
    from fmpy import simulate_fmu

    stair, feedthrough = reference_fmu("Stair"), reference_fmu("Feedthrough")
    done = cosim("export", "--fmu", f"stair={stair}", "--fmu", f"ft={feedthrough}", "--connect", "stair.counter=ft.Int32_input",
                 "--set", "ft.String_input=hello", "--stop-time", "3", "--step", "0.2", "--out", "mine.ssp", cwd=tmp_path)
    assert done.returncode == 0, done.stderr
    done = cosim("run", "mine.ssp", "--output", "m.csv", "--record", "ft.Int32_output", cwd=tmp_path)
    assert done.returncode == 0, done.stderr
    ours = read_csv(str(tmp_path / "m.csv"))
    assert len(ours) == 16 and ours["time"][-1] == 3.0
    np.testing.assert_array_equal(ours["ft.Int32_output"], simulate_fmu(str(stair), stop_time=3.0, output_interval=0.2)["counter"])


@pytest.mark.parametrize("args, words", [
    (["--fmu", "stair"], "--fmu 'stair' must look like INSTANCE=FILE.fmu"),
    (["--fmu", "s=gone.fmu"], "--fmu 's=gone.fmu': no such file '{cwd}/gone.fmu'"),
    (["--fmu", "s={stair}", "--fmu", "s={stair}"], "--fmu 's={stair}': instance 's' is given twice"),
    (["--fmu", "s={stair}", "--connect", "s.counter"], "--connect 's.counter' must look like instance.output=instance.input"),
    (["--connect", "a.y=b.u"], "--connect connects the components given with --fmu"),
    (["--fmu", "s={stair}", "--controller", "itsm"],
     "--fmu makes a system of your own FMUs; --controller, --fmu-dir, --self-contained and --fmi-version are the paper's"),
    (["--fmu", "s={stair}", "--connect", "s.counter=t.u"], "'t.u': no component named 't' (have s)"),
])
def test_export_of_your_own_fmus_names_each_mistake(cosim, tmp_path, args, words):
    stair = reference_fmu("Stair")
    done = cosim("export", *[a.format(stair=stair) for a in args], "--out", "x.ssp", cwd=tmp_path)
    lines = done.stderr.strip().splitlines()
    assert done.returncode != 0 and len(lines) == 1, done.stderr
    assert words.format(cwd=tmp_path, stair=stair) in lines[0]
    assert not (tmp_path / "x.ssp").exists()


@pytest.mark.parametrize("value, kept", [("hello", "hello"), ('"3"', "3"), ('"true"', "true"), ("two words", "two words")])
def test_set_gives_a_string_variable_text_and_quoted_numbers_as_text(cosim, tmp_path, value, kept):
    """A value in double quotes is the text inside them; other text that is no number and not
    true/false is text too."""
    feedthrough = reference_fmu("Feedthrough")
    done = cosim("run", str(feedthrough), "--set", f"Feedthrough.String_input={value}", "--stop-time", "0.008",
                 "--record", "Feedthrough.String_output", "--output", "f.csv", cwd=tmp_path)
    assert done.returncode == 0, done.stderr
    rows = (tmp_path / "f.csv").read_text().splitlines()
    assert rows[0] == "time,Feedthrough.String_output" and rows[1:] == [f"{t},\"{kept}\"" for t in ("0", "0.004", "0.008")]


def test_an_unquoted_number_for_a_string_variable_is_refused_with_the_rule(cosim, tmp_path):
    feedthrough = reference_fmu("Feedthrough")
    done = cosim("run", str(feedthrough), "--set", "Feedthrough.String_input=3", cwd=tmp_path)
    assert done.returncode != 0
    assert done.stderr.strip() == "cosim: error: cannot set 'Feedthrough.String_input' to 3: String 'Feedthrough.String_input' takes a string"


def test_a_lone_fmu_run_without_output_shows_its_final_values_and_how_to_keep_every_row(cosim, tmp_path):
    """It said "1 output recorded" and showed nothing; the values are FMPy's at the same step."""
    from fmpy import simulate_fmu

    dahlquist = reference_fmu("Dahlquist")
    done = cosim("run", str(dahlquist), cwd=tmp_path)
    assert done.returncode == 0, done.stderr
    lines = done.stdout.splitlines()
    theirs = simulate_fmu(str(dahlquist), step_size=0.1, output_interval=0.1)
    assert lines[1:] == ["at t = 10 s:", f"  Dahlquist.x  {float(theirs['x'][-1])!r}",
                         "every row: --output FILE.csv or FILE.mat (or --output - for standard output)"]
    assert list(tmp_path.iterdir()) == []


def test_plot_draws_a_panel_per_recorded_variable_and_refuses_a_format_it_cannot_write(cosim, fmu_dir, tmp_path):
    done = cosim("run", "--stop-time", "0.2", "--record", "plant.q*", "--record", "controller.tau*", "--plot", "run.svg", "--quiet",
                 "--fmu-dir", fmu_dir, cwd=tmp_path)
    assert done.returncode == 0, done.stderr
    svg = (tmp_path / "run.svg").read_text()
    assert svg.count('<g id="axes_') == 3  # plant.q, plant.qdot, controller.tau: matplotlib's own groups, one per panel
    assert all(name in svg for name in ("plant.q[1]", "plant.qdot[2]", "controller.tau[1]"))  # each element in its panel's legend
    assert all(f"<!-- [{unit}] -->" in svg for unit in ("rad", "rad/s", "N.m"))  # each panel's unit, as the FMUs declare it
    assert f"plotted 6 outputs to {tmp_path / 'run.svg'}" in done.stdout
    png = cosim("run", str(reference_fmu("Dahlquist")), "--plot", "x.png", cwd=tmp_path)
    assert png.returncode == 0 and (tmp_path / "x.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n", png.stderr
    bad = cosim("run", "--stop-time", "0.01", "--plot", "x.jpg", "--fmu-dir", fmu_dir, cwd=tmp_path)
    assert bad.returncode == 1 and "--plot 'x.jpg' must end in .png, .svg, .pdf" in bad.stderr and not (tmp_path / "x.jpg").exists()


def test_the_papers_system_shows_the_papers_figures_only_when_the_run_records_what_they_need(cosim, fmu_dir, tmp_path):
    """The figures come in as an observer the command hands to the run; told by the columns
    (Observer.described) that the error is not recorded, it says nothing, and the run's summary
    stands in its place."""
    recorded = ["--record", "plant.q[1]", "--record", "controller.tau[1]", "--record", "controller.tau[2]"]
    partial = cosim("run", "--stop-time", "0.05", *recorded, "--fmu-dir", fmu_dir, cwd=tmp_path)
    assert partial.returncode == 0, partial.stderr
    assert "IAE" not in partial.stdout and "ran 50 steps to t = 0.05 s; 3 outputs recorded" in partial.stdout
    whole = cosim("run", "--stop-time", "0.05", "--fmu-dir", fmu_dir, cwd=tmp_path)
    assert whole.returncode == 0 and "APIDSM     1" in whole.stdout and "ran 50 steps" not in whole.stdout
