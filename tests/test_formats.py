"""Result files by suffix: the Dymola/OpenModelica .mat (MAT v4 "binTrans") read back by two
independent readers (DyMat, buildingspy) and scipy.io.loadmat, with the CSV's numbers to the bit;
parameters in data_1, the rest in data_2, names, units and descriptions as the FMUs declare them;
a run that ends early still a whole file; what a format cannot hold refused before the run; a
new format is one file."""
import sys
import textwrap

import DyMat
import numpy as np
import pytest
import scipy.io
from buildingspy.io.outputfile import Reader
from fmi_helpers import reference_fmu
from fmpy import read_model_description
from fmpy.util import read_csv

from cosim.master import Master, UsageError, simulate
from cosim.master import formats as formats_package
from cosim.master.formats.matfile import Mat
from cosim.master.recording import ResultFile
from cosim.paper.system import paper_system

RECORD = ["plant.q[1]", "plant.q[2]", "controller.tau[1]", "controller.a_hat[0]", "plant.m2", "controller.k3[1]"]


def paper(fmu_dir, stop=0.301):
    system = paper_system("apidsm", fmu_dir)
    system.stop_time = stop
    system.parameters["plant.m2"] = 1.8
    return system


@pytest.fixture(scope="module")
def both(fmus, tmp_path_factory):
    """The paper's run to a .csv and to a .mat (every 2nd row of 301 steps: the last row held),
    and what simulate returned."""
    folder = tmp_path_factory.mktemp("formats")
    fmu_dir = str(next(iter(fmus.values())).parent)
    kept = {}
    for suffix in (".csv", ".mat"):
        kept[suffix] = simulate(paper(fmu_dir), record=RECORD, output=folder / f"r{suffix}", output_interval=0.002, progress=False)
    return folder / "r.csv", folder / "r.mat", kept[".mat"]


def test_the_mat_file_holds_the_csvs_numbers_to_the_bit_in_three_readers(both):
    csv, mat, returned = both
    table = read_csv(str(csv))
    assert table["time"][-1] == 0.301 and table["time"][-2] == 0.3  # every 2nd row, and the last
    dymat, bspy, raw = DyMat.DyMatFile(str(mat)), Reader(str(mat), "dymola"), scipy.io.loadmat(str(mat))
    assert sorted(dymat.names()) == sorted(table.dtype.names[1:])
    for name in table.dtype.names[1:]:
        assert np.array_equal(table[name], returned[name])
        t, values = bspy.values(name)
        if dymat.block(name) == 1:  # a parameter: its value at the start and the stop time
            assert list(t) == [0.0, 0.301] and list(values) == [table[name][0]] * 2
            continue
        assert dymat.data(name).tobytes() == table[name].tobytes(), name
        assert values.tobytes() == table[name].tobytes() and t.tobytes() == table["time"].tobytes(), name
    assert dymat.abscissa(2, valuesOnly=True).tobytes() == table["time"].tobytes()
    assert raw["data_2"].shape == (1 + 4, len(table))  # the time and the four varying columns, one matrix column per row
    assert raw["data_2"][0].tobytes() == table["time"].tobytes()


def test_parameters_go_in_data_1_and_everything_else_in_data_2(both):
    _, mat, _ = both
    dymat = DyMat.DyMatFile(str(mat))
    assert {name: dymat.block(name) for name in dymat.names()} == {
        "plant.q[1]": 2, "plant.q[2]": 2, "controller.tau[1]": 2, "controller.a_hat[0]": 2, "plant.m2": 1, "controller.k3[1]": 1}
    assert list(dymat.data("plant.m2")) == [1.8, 1.8]  # the override, not the FMU's start value


def test_descriptions_and_units_are_the_fmus_own(both, fmus):
    _, mat, _ = both
    declared = {}
    for instance, model in (("plant", "TwoLinkArm"), ("controller", "APIDSMController")):
        for v in read_model_description(str(fmus[model])).modelVariables:
            unit = v.unit or (v.declaredType.unit if v.declaredType is not None else None)
            declared[f"{instance}.{v.name}"] = f"{v.description} [{unit}]" if unit else v.description
    dymat = DyMat.DyMatFile(str(mat))
    for name in dymat.names():
        assert dymat.description(name) == declared[name], name
    assert dymat.description("plant.q[1]").endswith("[rad]")


def test_a_run_stopped_early_leaves_a_whole_mat_file_of_every_row_it_reports(fmu_dir, tmp_path):
    class StopAt:
        def __init__(self, master, after):
            self.master, self.after, self.seen = master, after, 0

        def started(self, *args):
            pass

        def rows(self, block):
            self.seen += len(block)
            if self.seen >= self.after:
                self.master.stop("enough")

        def finished(self, result):
            pass

    system = paper(fmu_dir, stop=3.0)  # rows come in blocks of 1024: the stop falls in the run
    out = ResultFile(tmp_path / "early.mat")
    with Master(system, record=RECORD) as master:
        result = master.run([out, StopAt(master, 1)], keep_rows=True)
    assert result.stopped and 0 < result.count < 3001
    dymat = DyMat.DyMatFile(str(tmp_path / "early.mat"))
    times = dymat.abscissa(2, valuesOnly=True)
    assert len(times) == out.written == result.count and times[-1] == float(out.last_time) == pytest.approx(result.last_time, abs=1e-15)
    assert list(dymat.data("plant.m2")) == [1.8, 1.8] and list(dymat.abscissa(1, valuesOnly=True)) == [0.0, times[-1]]
    assert dymat.data("plant.q[2]")[-1] == result.last_row[2]
    assert out.summary() == f"wrote {result.count} rows up to t = {out.last_time} s to {tmp_path / 'early.mat'}"


def test_the_integer_boolean_and_enumeration_columns_of_a_reference_fmu_are_their_values(tmp_path):
    fmu = str(reference_fmu("Feedthrough"))
    record = ["Feedthrough.Int32_output", "Feedthrough.Boolean_output", "Feedthrough.Enumeration_output",
              "Feedthrough.Float64_fixed_parameter"]
    given = {"Feedthrough.Int32_input": 7, "Feedthrough.Boolean_input": True, "Feedthrough.Enumeration_input": 2,
             "Feedthrough.Float64_fixed_parameter": 0.25}
    returned = simulate(fmu, stop_time=0.1, step=0.01, parameters=given, record=record, output=tmp_path / "f.mat", progress=False)
    dymat = DyMat.DyMatFile(str(tmp_path / "f.mat"))
    assert list(dymat.data("Feedthrough.Int32_output")) == [7.0] * 11 == list(returned["Feedthrough.Int32_output"])
    assert list(dymat.data("Feedthrough.Boolean_output")) == [1.0] * 11
    assert list(dymat.data("Feedthrough.Enumeration_output")) == [2.0] * 11
    assert dymat.block("Feedthrough.Float64_fixed_parameter") == 1
    assert list(dymat.data("Feedthrough.Float64_fixed_parameter")) == [0.25, 0.25]


def test_a_string_column_is_refused_for_a_mat_file_before_the_run(tmp_path):
    fmu = str(reference_fmu("Feedthrough"))
    with pytest.raises(UsageError) as caught:
        simulate(fmu, stop_time=0.1, step=0.01, record=["Feedthrough.String_output", "Feedthrough.Int32_output"],
                 output=tmp_path / "s.mat", progress=False)
    assert str(caught.value) == (f"{str(tmp_path / 's.mat')!r}: a .mat result holds numbers, and Feedthrough.String_output is a "
                                 "String or Binary: write a .csv, or leave it out of what is recorded")
    assert list(tmp_path.iterdir()) == []


def test_a_suffix_that_names_no_format_is_refused_by_the_api_and_the_cli(fmu_dir, tmp_path, cosim):
    with pytest.raises(UsageError) as caught:
        simulate(paper(fmu_dir), output=tmp_path / "r.txt", progress=False)
    assert str(caught.value) == (f"output {str(tmp_path / 'r.txt')!r}: its suffix '.txt' names no result format; "
                                 "the formats are .csv, .mat")
    done = cosim("run", "--stop-time", "0.01", "--fmu-dir", fmu_dir, "--output", "r", cwd=tmp_path)
    assert done.returncode == 1 and done.stdout == ""
    assert done.stderr.strip() == "cosim: error: --output 'r': it has no suffix to choose a result format by; the formats are .csv, .mat"
    assert list(tmp_path.iterdir()) == []


def test_a_mat_file_cannot_go_to_a_stream():
    assert formats_package.for_path("x.MAT") is Mat
    with pytest.raises(UsageError, match=r"a \.mat result cannot go to a stream \(it is completed at the end\): give a file"):
        ResultFile(sys.stdout, format=Mat)


def test_the_cli_writes_a_mat_file_equal_to_the_apis(fmu_dir, tmp_path, cosim):
    done = cosim("run", "--stop-time", "0.05", "--fmu-dir", fmu_dir, "--output", "r.mat", "--quiet", cwd=tmp_path)
    assert done.returncode == 0, done.stderr
    system = paper_system("apidsm", fmu_dir)
    system.stop_time = 0.05
    returned = simulate(system, output=tmp_path / "api.mat", progress=False)
    assert (tmp_path / "r.mat").read_bytes() == (tmp_path / "api.mat").read_bytes()
    dymat = DyMat.DyMatFile(str(tmp_path / "r.mat"))
    for name in returned.dtype.names[1:]:
        assert dymat.data(name).tobytes() == returned[name].tobytes(), name


def test_a_new_format_is_one_file_in_the_formats_folder(fmu_dir, tmp_path, monkeypatch, cosim):
    folder = tmp_path / "more"
    folder.mkdir()
    (folder / "tabbed.py").write_text(textwrap.dedent('''
        from cosim.master.formats import Format

        class Tabbed(Format):
            suffix, streams = ".tsv", True

            def begin(self):
                self.out.write("\\t".join(c.name for c in self.columns) + "\\n")

            def rows(self, k0, rows):
                for i, row in enumerate(rows):
                    k = k0 + i * self.every
                    self.out.write("\\t".join([self.grid.text_of(k, row[0]), *map(repr, row[1:])]) + "\\n")

        FORMAT = Tabbed
    '''))
    monkeypatch.setattr(formats_package, "__path__", [*formats_package.__path__, str(folder)])
    formats_package.formats.cache_clear()
    monkeypatch.chdir(tmp_path)
    try:
        from cosim.cli import main

        assert main(["run", "--stop-time", "0.01", "--fmu-dir", fmu_dir, "--output", "r.tsv", "--quiet"]) == 0
        assert main(["run", "--stop-time", "0.01", "--fmu-dir", fmu_dir, "--output", "r.csv", "--quiet"]) == 0
    finally:
        formats_package.formats.cache_clear()
        sys.modules.pop("cosim.master.formats.tabbed", None)
    tabbed = [line.split("\t") for line in (tmp_path / "r.tsv").read_text().splitlines()]
    commas = [line.split(",") for line in (tmp_path / "r.csv").read_text().splitlines()]
    assert tabbed == commas and len(tabbed) == 12
