"""In a Jupyter notebook: a notebook executed cell by cell in a real IPython kernel (nbclient), as a
user's would be, and what its outputs hold.  cosim.simulate and cosim.sweep show the notebook's
own progress bar there (a display updated in place, left saying how far the run got), and write
nothing on stderr (where a terminal's bar would be a line of carriage returns)."""
import json
import textwrap

import pytest

nbformat = pytest.importorskip("nbformat", reason="the test extras' nbformat executes the notebook")
nbclient = pytest.importorskip("nbclient", reason="the test extras' nbclient executes the notebook")
pytest.importorskip("ipykernel", reason="the test extras' ipykernel is the notebook's kernel")

pytestmark = pytest.mark.slow  # starts a kernel


def execute(cells: list[str], cwd) -> list[list[dict]]:
    """The notebook of ``cells`` executed in a new kernel; each cell's outputs."""
    notebook = nbformat.v4.new_notebook(cells=[nbformat.v4.new_code_cell(textwrap.dedent(c)) for c in cells])
    nbclient.NotebookClient(notebook, timeout=600, kernel_name="python3", resources={"metadata": {"path": str(cwd)}}).execute()
    return [cell.outputs for cell in notebook.cells]


def displays(outputs: list[dict]) -> list[dict]:
    return [o["data"] for o in outputs if o["output_type"] == "display_data"]


def stderr(outputs: list[dict]) -> str:
    return "".join(o["text"] for o in outputs if o["output_type"] == "stream" and o["name"] == "stderr")


def test_simulate_and_sweep_show_the_notebooks_own_bar_and_leave_it_done(fmu_dir, tmp_path):
    setup = f"""
        import time
        import cosim
        from cosim.master import Observer

        class Slow(Observer):  # a run that lasts past the bar's half second on any machine
            def rows(self, block):
                time.sleep(0.1)

        system = cosim.paper_system("apidsm", fmu_dir={str(fmu_dir)!r})
    """
    run = """
        result = cosim.simulate(system, observers=[Slow()])  # 10 s: ten blocks of rows, a second asleep
        print(len(result), result["time"][-1])
    """
    quiet = """
        result = cosim.simulate(system, observers=[Slow()], progress=False)
        print(len(result))
    """
    sweep = """
        table = cosim.sweep(system, vary={"plant.m2": [1.8, 2.0, 2.2, 2.4]}, stop_time=10.0, workers=1)
        print(len(table), list(table["error"]))
    """
    outputs = execute([setup, run, quiet, sweep], tmp_path)
    assert all(o["output_type"] != "error" for cell in outputs for o in cell), json.dumps(outputs, indent=1)[:4000]

    shown = displays(outputs[1])
    assert len(shown) == 1, outputs[1]  # one display, updated in place (nbclient applies the updates)
    assert shown[0]["text/plain"] == "[" + "#" * 30 + "] " + shown[0]["text/plain"].split("] ", 1)[1]
    assert shown[0]["text/plain"].split("] ", 1)[1].startswith("done: 10000/10000 steps in ")
    assert '<progress value="10000" max="10000"' in shown[0]["text/html"]
    assert "10001 10.0" in "".join(o.get("text", "") for o in outputs[1])
    assert stderr(outputs[1]) == ""

    assert displays(outputs[2]) == [] and stderr(outputs[2]) == ""  # progress=False: none

    shown = displays(outputs[3])
    assert len(shown) == 1, outputs[3]
    assert shown[0]["text/plain"].split("] ", 1)[1].startswith("done: 4/4 points in ")
    assert '<progress value="4" max="4"' in shown[0]["text/html"]
    assert "4 ['', '', '', '']" in "".join(o.get("text", "") for o in outputs[3])
    assert stderr(outputs[3]) == ""


def test_a_sweep_on_workers_takes_metrics_defined_in_the_notebooks_cells(fmu_dir, tmp_path):
    """A kernel runs threads of its own, so its workers are spawned, and a spawned worker cannot
    import the kernel's ``__main__``: the metrics reach it by value.  A function, a lambda and a
    Metric subclass of the notebook's, on two workers and on the default number."""
    setup = f"""
        import numpy as np
        import cosim
        from cosim import per_output
        from cosim.studies.metrics import Metric

        def rms(values):
            return float(np.sqrt(np.mean(values ** 2)))

        class Span(Metric):          # a whole-run metric of the notebook's own
            name = "span"
            record = ("plant.q[1]",)
            def columns(self, recorded):
                return ["span(q1)"]
            def compute(self, time, signals):
                return [float(np.ptp(signals["plant.q[1]"]))]

        system = cosim.paper_system("apidsm", fmu_dir={str(fmu_dir)!r})
        metrics = [per_output(rms), per_output(lambda v: float(v[-1]), name="last"), Span()]
    """
    sweeps = """
        two = cosim.sweep(system, vary={"plant.m2": [1.8, 2.2]}, stop_time=0.5, metrics=metrics, workers=2, progress=False)
        default = cosim.sweep(system, vary={"plant.m2": [1.8, 2.2]}, stop_time=0.5, metrics=metrics, progress=False)
        one = cosim.sweep(system, vary={"plant.m2": [1.8, 2.2]}, stop_time=0.5, metrics=metrics, workers=1, progress=False)
        print(list(two["error"]), list(default["error"]))
        for name in ("rms(plant.q[1])", "last(plant.q[1])", "span(q1)"):
            print(name, bool(np.array_equal(two[name], one[name])), bool(np.array_equal(default[name], one[name])),
                  bool(np.all(np.isfinite(one[name]))))
    """
    outputs = execute([setup, sweeps], tmp_path)
    assert all(o["output_type"] != "error" for cell in outputs for o in cell), json.dumps(outputs, indent=1)[:4000]
    printed = "".join(o.get("text", "") for o in outputs[1] if o["output_type"] == "stream" and o["name"] == "stdout")
    assert printed.splitlines() == ["['', ''] ['', '']", "rms(plant.q[1]) True True True",
                                    "last(plant.q[1]) True True True", "span(q1) True True True"], printed
