"""Drop-in proof: libcosim (the Open Simulation Platform's C++ master, through libcosimpy) runs
our exported .ssp and our FMUs connected through its API, and gets our numbers.

libcosim steps every slave and then transfers all outputs to the connected inputs, so each
input is one step old when it is used: that is our master's Jacobi mode, and the two agree to
rounding (time reaches the FMUs as integer nanoseconds there).  Our default ordered Jacobi hands the
controller the plant's fresh q before reading its direct-feedthrough torque; the difference
from Jacobi is that one-step delay, so it is first order in the step, which the last test checks
instead of loosening the tolerance.
"""
import platform

import numpy as np
import pytest

if (platform.system(), platform.machine()) != ("Linux", "x86_64"):  # the only wheel libcosimpy ships
    pytest.skip("libcosimpy has wheels for Linux x86_64 only", allow_module_level=True)
from libcosimpy.CosimEnums import CosimVariableType
from libcosimpy.CosimExecution import CosimExecution
from libcosimpy.CosimLogging import CosimLogLevel, log_output_level
from libcosimpy.CosimObserver import CosimObserver
from libcosimpy.CosimSlave import CosimLocalSlave

from cosim.master import Master
from cosim.master.ssp import open_system, write_ssp
from cosim.paper.system import paper_system

STOP = 2.2  # through the payload pick-up at 2 s
NS = 1_000_000_000
OUTPUTS = ("q[1]", "q[2]", "qdot[1]", "qdot[2]")


@pytest.fixture
def system(fmus, fmu_dir):
    system = paper_system("apidsm", fmu_dir)
    system.stop_time = STOP
    system.parameters["plant.m2"] = 1.7  # an override must travel too
    return system


def ours(system, algorithm):
    with Master(system, algorithm=algorithm) as m:
        r = m.run()
    return {round(t * NS): [r.column(f"plant.{n}")[k] for n in OUTPUTS] for k, t in enumerate(r.column("time"))}


def observe(execution):
    log_output_level(CosimLogLevel.WARNING)
    plant = execution.slave_index_from_instance_name("plant")
    refs = {v.name.decode(): v.reference for v in execution.slave_variables(plant)}
    observer = CosimObserver.create_time_series(buffer_size=round(STOP * 1000) + 10)
    execution.add_observer(observer)
    for name in OUTPUTS:
        observer.start_time_series(plant, refs[name], CosimVariableType.REAL)
    assert execution.simulate_until(round(STOP * NS))
    series = [observer.time_series_real_samples(plant, refs[n], 0, round(STOP * 1000) + 10) for n in OUTPUTS]
    times = series[0][0]
    assert len(times) >= STOP * 1000 - 1
    return {t: [s[2][k] for s in series] for k, t in enumerate(times)}


def largest_gap(a, b):
    common = sorted(set(a) & set(b))
    assert len(common) >= STOP * 1000 - 1
    return max(abs(x - y) for t in common for x, y in zip(a[t], b[t]))


@pytest.mark.parametrize("named", (False, True))
def test_libcosim_runs_our_exported_ssp_like_our_jacobi_master(system, tmp_path, named):
    """Also an archive that names its algorithm (`cosim export --algorithm jacobi`: an annotation
    of ours, which libcosim skips), which our master then runs as Jacobi unasked."""
    archive = write_ssp(system.copy(algorithm="jacobi" if named else None), tmp_path / "paper.ssp")
    theirs = observe(CosimExecution.from_ssp_file(str(archive)))
    with open_system(archive) as back:
        jacobi = ours(back, None if named else "jacobi")
    assert largest_gap(theirs, jacobi) < 1e-9


def test_libcosim_runs_our_fmus_connected_through_its_api(system):
    execution = CosimExecution.from_step_size(round(system.step * NS))
    index = {name: execution.add_local_slave(CosimLocalSlave(fmu_path=path, instance_name=name))
             for name, path in system.components.items()}
    refs = {name: {v.name.decode(): v.reference for v in execution.slave_variables(i)} for name, i in index.items()}
    for c in system.connections:
        (se, sc), (de, dc) = c.src.split(".", 1), c.dst.split(".", 1)
        execution.connect_real_variables(index[se], refs[se][sc], index[de], refs[de][dc])
    for ref, value in system.parameters.items():
        name, variable = ref.split(".", 1)
        execution.real_initial_value(index[name], refs[name][variable], float(value))
    theirs = observe(execution)
    assert largest_gap(theirs, ours(system, "jacobi")) < 1e-9


@pytest.mark.slow  # converges: three runs at ever finer steps
def test_the_ordered_jacobi_difference_is_the_one_step_delay_first_order_in_h(system):
    """Halving h halves the gap (ratios measured 2.41, 2.17, 2.06 from h = 1 ms down)."""
    gaps = []
    for h in (5e-4, 2.5e-4, 1.25e-4):
        system.step, system.stop_time = h, 0.5
        system.parameters["plant.substeps"] = max(1, round(1e-3 / h))  # the same plant sub-step
        gs, jacobi = ours(system, "ordered-jacobi"), ours(system, "jacobi")
        gaps.append(max(abs(x - y) for t in gs for x, y in zip(gs[t][:2], jacobi[t][:2])))
    ratios = np.array(gaps[:-1]) / np.array(gaps[1:])
    assert np.all((1.8 < ratios) & (ratios < 2.3)) and ratios[1] < ratios[0], (gaps, ratios)
