"""Benchmark of the paper's scenario (APIDSM, 10 s, 1 ms communication step).

    python benchmarks/bench_cosim.py [--repeat 5] [--stop-time 10] [--json FILE]

Every figure is a median over --repeat runs, the variants interleaved run by run so that they
see the same machine.  What is measured:

  loop         our master's run() (the co-simulation loop, FMUs already loaded)
  process      a whole `cosim run --quiet` process (interpreter, imports, loading, loop)
  startup      loading both FMUs, instantiating, initializing, the first step (in process)
  process startup  a whole `cosim run --stop-time 0.001` process: interpreter, imports, the same
  monolithic   the same models stepped in one Python loop, no FMI (cosim.paper.reference)
  raw          a minimal hand-written loop making the same FMI calls on the same FMUs
               (6 per step: plant outputs, controller inputs, controller outputs, plant torque,
               two steps), through preallocated ctypes arrays: what any FMI host must pay
  floor        that minimal loop on FMUs with the same interface that do no work: the cost of
               an FMI call into pythonfmu itself
  null loop    our master on those do-nothing FMUs: (null loop - floor) / steps is the master's
               own overhead per step, measured where the FMUs' work cannot drown it
  libcosim     libcosimpy running the exported .ssp, recording the same 15 outputs
  mathematics  the law evaluations, state updates and plant steps of the same run called
               directly in one Python loop, nothing recorded: what the FMUs must compute
  process reference  a whole `cosim reference --controller apidsm` process (same models, one
               Python loop, no FMI)
  import fmpy  a whole `python -c "import fmpy"` process: the floor of any FMPy-based start-up

Derived: master overhead per step = (null loop - floor) / steps (and, noisier, (loop - raw) /
steps on the real FMUs); FMU work = raw - floor; the slaves' overhead beyond their mathematics =
raw - floor - mathematics; packaging cost = loop / monolithic.  Each is printed against its
target (issue 15): process / process reference <= 1.2, loop / monolithic <= 1.2, floor <= 8 us per
step, slaves' overhead <= 3 us per step, process start-up / import fmpy <= 1.3.  Accuracy: the largest deviation of q from a reference with the plant
integrated far more finely (64 RK4 sub-steps per step, same sampled controller), for our loop and
for each sub-step count, with the monolithic cost of each (the choice of the default).
"""
from __future__ import annotations

import argparse
import ctypes
import json
import os
import shutil
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE.parent))

from fmpy import extract, read_model_description  # noqa: E402
from fmpy.fmi2 import FMU2Slave  # noqa: E402

from cosim.master import Master  # noqa: E402
from cosim.master.ssp import write_ssp  # noqa: E402
from cosim.master.system import System  # noqa: E402
from cosim.paper.reference import simulate  # noqa: E402
from cosim.paper.system import paper_system  # noqa: E402
from cosim.toolchain.build import build_all, build_script  # noqa: E402
from fmu_src.laws import make_law  # noqa: E402
from fmu_src.plant import DEFAULT_SUBSTEPS, PlantParams  # noqa: E402

PLANT_OUT = ["q[1]", "q[2]", "qdot[1]", "qdot[2]"]
CTL_IN = ["q[1]", "q[2]", "qdot[1]", "qdot[2]"]
CTL_OUT = ["tau[1]", "tau[2]", "s[1]", "s[2]", "e[1]", "e[2]", "integral[1]", "integral[2]", "a_hat[0]", "a_hat[1]", "a_hat[2]"]
PLANT_IN = ["tau[1]", "tau[2]"]


def timed(function) -> float:
    start = time.perf_counter()
    function()
    return time.perf_counter() - start


class RawHost:
    """One FMU driven through its C functions; fmpy only loads it and initializes it."""

    def __init__(self, path, name):
        md = read_model_description(str(path))
        self.vr = {v.name: v.valueReference for v in md.modelVariables}
        self.unzip = extract(str(path))
        self.fmu = FMU2Slave(guid=md.guid, unzipDirectory=self.unzip, modelIdentifier=md.coSimulation.modelIdentifier, instanceName=name)
        self.fmu.instantiate()
        self.fmu.setupExperiment(startTime=0.0)
        self.fmu.enterInitializationMode()
        self.fmu.exitInitializationMode()
        self.c = ctypes.c_void_p(self.fmu.component)
        dll = self.fmu.dll
        # the C functions without FMPy's prototypes, called with ctypes objects: the cheapest call
        # ctypes offers (as the master's loop makes them)
        self.get, self.set, self.step = (dll._FuncPtr((name, dll)) for name in ("fmi2GetReal", "fmi2SetReal", "fmi2DoStep"))

    def batch(self, names):
        return (ctypes.c_uint * len(names))(*[self.vr[n] for n in names]), ctypes.c_size_t(len(names)), (ctypes.c_double * len(names))()

    def free(self):
        self.fmu.terminate()
        self.fmu.freeInstance()


def raw_loop(plant_fmu, ctl_fmu, n: int, h: float) -> float:
    plant, ctl = RawHost(plant_fmu, "plant"), RawHost(ctl_fmu, "controller")
    p_out, c_in, c_out, p_in = plant.batch(PLANT_OUT), ctl.batch(CTL_IN), ctl.batch(CTL_OUT), plant.batch(PLANT_IN)
    pg, cs, cg, ps = plant.get, ctl.set, ctl.get, plant.set
    pc, cc = plant.c, ctl.c
    rows = []
    start = time.perf_counter()
    (pv, pn, pa), (cv, cn, ca), (ov, on, oa), (tv, tn, ta) = p_out, c_in, c_out, p_in
    pstep, cstep = plant.step, ctl.step
    now, step = ctypes.c_double(), ctypes.c_double(h)
    for k in range(n + 1):
        t = k * h
        pg(pc, pv, pn, pa)
        x = pa[:]
        ca[:] = x
        cs(cc, cv, cn, ca)
        cg(cc, ov, on, oa)
        y = oa[:]
        ta[0], ta[1] = y[0], y[1]
        ps(pc, tv, tn, ta)
        rows.append((t, *x, *y))
        if k < n:
            now.value = t
            pstep(pc, now, step, 1)
            cstep(cc, now, step, 1)
    elapsed = time.perf_counter() - start
    plant.free()
    ctl.free()
    return elapsed


def mathematics(n: int, h: float) -> float:
    """The co-simulation's computations alone, in its order: the law at t_k, then both states."""
    from fmu_src.control import advance
    from fmu_src.plant import Plant
    from fmu_src.trajectory import paper_reference

    law, params = make_law("apidsm"), PlantParams()
    plant, x, z = Plant(params), params.initial_state, law.initial_state()
    start = time.perf_counter()
    for k in range(n + 1):
        t = k * h
        out = law.evaluate(z, (x[0], x[1]), (x[2], x[3]), paper_reference(t))
        if k < n:
            z = advance(z, out.rate, h)
            x = plant.step(x, t, h, out.tau)
    return time.perf_counter() - start


def our_loop(system, native=None) -> tuple[float, object]:
    with Master(system, native=native) as master:
        start = time.perf_counter()
        result = master.run()
        return time.perf_counter() - start, result


def startup(system) -> float:
    one = paper_system("apidsm", Path(system.components["plant"]).parent)
    one.stop_time = one.step
    return timed(lambda: our_loop(one))


def libcosim_loop(archive: Path, stop: float) -> float | None:
    try:
        from libcosimpy.CosimEnums import CosimVariableType
        from libcosimpy.CosimExecution import CosimExecution
        from libcosimpy.CosimLogging import CosimLogLevel, log_output_level
        from libcosimpy.CosimObserver import CosimObserver
    except ImportError:
        return None
    log_output_level(CosimLogLevel.ERROR)
    execution = CosimExecution.from_ssp_file(str(archive))
    observer = CosimObserver.create_time_series(buffer_size=round(stop * 1000) + 10)
    execution.add_observer(observer)
    for instance, names in (("plant", PLANT_OUT), ("controller", CTL_OUT)):
        index = execution.slave_index_from_instance_name(instance)
        refs = {v.name.decode(): v.reference for v in execution.slave_variables(index)}
        for name in names:
            observer.start_time_series(index, refs[name], CosimVariableType.REAL)
    return timed(lambda: execution.simulate_until(round(stop * 1e9)))


def median(values):
    return statistics.median(values) if values else None


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeat", type=int, default=5)
    parser.add_argument("--stop-time", type=float, default=10.0)
    parser.add_argument("--json", default=str(HERE / "results.json"))
    args = parser.parse_args()
    work = Path(tempfile.mkdtemp(prefix="cosim-bench-"))
    try:
        run_all(args, work)
    finally:
        shutil.rmtree(work, ignore_errors=True)


def run_all(args, work: Path) -> None:
    h, stop = 1e-3, args.stop_time
    n = round(stop / h)
    fmus = {p.stem: p for p in build_all(work / "fmus")}
    null_plant = build_script(HERE / "slaves" / "NullPlant.py", work / "null")
    null_ctl = build_script(HERE / "slaves" / "NullController.py", work / "null")
    system = paper_system("apidsm", work / "fmus")
    system.stop_time = stop
    archive = write_ssp(system, work / "paper.ssp")

    null_system = System({"plant": str(null_plant), "controller": str(null_ctl)}, system.connections, stop_time=stop)
    others = ("itsm", "anftsm")
    names = ("loop", "python loop", "process", "process output", "startup", "process startup", "monolithic", "raw", "floor", "null loop",
             "null python loop", "libcosim", "mathematics", "process reference", "import fmpy",
             *(f"process {law}" for law in others), *(f"process reference {law}" for law in others))
    samples: dict[str, list[float]] = {k: [] for k in names}
    result = None
    # the processes as a user's installation runs them: with compiled bytecode (an environment
    # with PYTHONDONTWRITEBYTECODE set would compile every module at every start), warmed up once
    env = {k: v for k, v in os.environ.items() if k != "PYTHONDONTWRITEBYTECODE"}
    for command in (["run", "--quiet", "--stop-time", repr(h), "--fmu-dir", str(work / "fmus")], ["reference", "--stop-time", repr(h)]):
        subprocess.run([sys.executable, "-m", "cosim", *command], check=True, capture_output=True, cwd=work, env=env)
    for r in range(args.repeat):
        elapsed, result = our_loop(system)
        samples["loop"].append(elapsed)
        samples["raw"].append(raw_loop(fmus["TwoLinkArm"], fmus["APIDSMController"], n, h))
        samples["floor"].append(raw_loop(null_plant, null_ctl, n, h))
        samples["null loop"].append(our_loop(null_system)[0])
        samples["python loop"].append(our_loop(system, native=False)[0])
        samples["null python loop"].append(our_loop(null_system, native=False)[0])
        samples["monolithic"].append(timed(lambda: simulate(make_law("apidsm"), stop_time=stop, step=h)))
        samples["mathematics"].append(mathematics(n, h))
        lc = libcosim_loop(archive, stop)
        if lc is not None:
            samples["libcosim"].append(lc)
        samples["startup"].append(startup(system))
        samples["process"].append(timed(lambda: subprocess.run(
            [sys.executable, "-m", "cosim", "run", "--quiet", "--stop-time", repr(stop), "--fmu-dir", str(work / "fmus")],
            check=True, capture_output=True, cwd=work, env=env)))
        samples["process output"].append(timed(lambda: subprocess.run(
            [sys.executable, "-m", "cosim", "run", "--quiet", "--stop-time", repr(stop), "--fmu-dir", str(work / "fmus"),
             "--output", str(work / "out.csv")], check=True, capture_output=True, cwd=work, env=env)))
        samples["process startup"].append(timed(lambda: subprocess.run(
            [sys.executable, "-m", "cosim", "run", "--quiet", "--stop-time", repr(h), "--fmu-dir", str(work / "fmus")],
            check=True, capture_output=True, cwd=work, env=env)))
        samples["process reference"].append(timed(lambda: subprocess.run(
            [sys.executable, "-m", "cosim", "reference", "--controller", "apidsm", "--stop-time", repr(stop)],
            check=True, capture_output=True, cwd=work, env=env)))
        samples["import fmpy"].append(timed(lambda: subprocess.run([sys.executable, "-c", "import fmpy"], check=True, cwd=work, env=env)))
        for law in others:
            samples[f"process {law}"].append(timed(lambda: subprocess.run(
                [sys.executable, "-m", "cosim", "run", "--quiet", "--controller", law, "--stop-time", repr(stop), "--fmu-dir",
                 str(work / "fmus")], check=True, capture_output=True, cwd=work, env=env)))
            samples[f"process reference {law}"].append(timed(lambda: subprocess.run(
                [sys.executable, "-m", "cosim", "reference", "--controller", law, "--stop-time", repr(stop)],
                check=True, capture_output=True, cwd=work, env=env)))
        print(f"run {r + 1}/{args.repeat} done", file=sys.stderr)
    med = {k: median(v) for k, v in samples.items()}

    tight = simulate(make_law("apidsm"), PlantParams(substeps=64), stop_time=stop, step=h)
    q = [[row[result.columns.index(f"plant.q[{i}]")] for i in (1, 2)] for row in result.rows]
    deviation = max(abs(a - b) for qa, qb in zip(q, tight.q) for a, b in zip(qa, qb))
    substeps = {}
    for m in (1, 2, 4, 8):
        costs = []
        for _ in range(max(1, args.repeat // 2)):
            start = time.perf_counter()
            trace = simulate(make_law("apidsm"), PlantParams(substeps=m), stop_time=stop, step=h)
            costs.append(time.perf_counter() - start)
        substeps[m] = {"max_dq_rad": float(abs(trace.q - tight.q).max()), "monolithic_s": median(costs)}

    figures = {
        "scenario": f"APIDSM, {stop:g} s, h = {h:g} s, {n} steps, {args.repeat} runs (medians)",
        "seconds": med,
        "per_step_us": {k: (v * 1e6 / n if v is not None else None) for k, v in med.items()
                        if "process" not in k and k not in ("startup", "import fmpy")},
        "master_overhead_per_step_us": (med["null loop"] - med["floor"]) * 1e6 / n,
        "loop_minus_raw_per_step_us": (med["loop"] - med["raw"]) * 1e6 / n,
        "fmu_work_per_step_us": (med["raw"] - med["floor"]) * 1e6 / n,
        "packaging_cost_cosim_over_monolithic": med["loop"] / med["monolithic"],
        "slave_overhead_per_step_us": (med["raw"] - med["floor"] - med["mathematics"]) * 1e6 / n,
        "slave_overhead_in_our_master_per_step_us": (med["loop"] - med["null loop"] - med["mathematics"]) * 1e6 / n,
        "python_loop_over_c_loop": med["python loop"] / med["loop"],
        "process_over_process_reference": med["process"] / med["process reference"],
        "writer_cost": med["process output"] / med["process"] - 1.0,
        "process_output_over_process_reference": med["process output"] / med["process reference"],
        **{f"process_over_process_reference_{law}": med[f"process {law}"] / med[f"process reference {law}"] for law in others},
        "process_startup_over_import_fmpy": med["process startup"] / med["import fmpy"],
        "ours_over_libcosim": med["loop"] / med["libcosim"] if med["libcosim"] else None,
        "faster_than_real_time": stop / med["loop"],
        "max_dq_vs_fine_reference_rad": deviation,
        "default_substeps": DEFAULT_SUBSTEPS,
        "substeps": substeps,
    }
    print(f"\n{figures['scenario']}")
    for key in names:
        value = med[key]
        per = f"{value * 1e6 / n:8.1f} us/step" if value is not None and "process" not in key and key not in ("startup", "import fmpy") else ""
        print(f"  {key:<26} {value if value is None else f'{value:8.3f} s'}  {per}")
    print(f"  master overhead per step (null - floor):   {figures['master_overhead_per_step_us']:.2f} us (negative: our C loop is"
          " cheaper than the minimal Python host)")
    print(f"  Python loop / C loop (the fallback):       {figures['python_loop_over_c_loop']:.2f}")
    print(f"  loop - raw on the real FMUs, per step:     {figures['loop_minus_raw_per_step_us']:.2f} us (noisier)")
    print(f"  FMU work per step (raw - floor):           {figures['fmu_work_per_step_us']:.1f} us")
    print("  against the targets:")
    for label, value, target, unit in (
        ("whole cosim run / whole cosim reference (APIDSM)", figures["process_over_process_reference"], 1.2, ""),
        ("the CSV writer's cost: run --output / run - 1", figures["writer_cost"], 0.10, ""),
        ("whole cosim run --output / whole cosim reference", figures["process_output_over_process_reference"], 1.25, ""),
        *((f"whole cosim run / whole cosim reference ({law.upper()})", figures[f"process_over_process_reference_{law}"], 1.2, "")
          for law in others),
        ("loop / monolithic loop", figures["packaging_cost_cosim_over_monolithic"], 1.2, ""),
        ("FMI floor per step, our master (do-nothing FMUs)", med["null loop"] * 1e6 / n, 8.0, " us"),
        ("FMI floor per step, minimal ctypes host (6 calls)", med["floor"] * 1e6 / n, 8.0, " us"),
        ("slaves' overhead beyond their mathematics, our master", figures["slave_overhead_in_our_master_per_step_us"], 3.0, " us"),
        ("slaves' overhead beyond their mathematics, ctypes host", figures["slave_overhead_per_step_us"], 3.0, " us"),
        ("process start-up / python -c 'import fmpy'", figures["process_startup_over_import_fmpy"], 1.3, ""),
    ):
        print(f"    {label:<55} {value:6.2f}{unit}  (target <= {target:g}{unit}: {'met' if value <= target else 'NOT met'})")
    print(f"  co-simulation / monolithic:                {figures['packaging_cost_cosim_over_monolithic']:.2f}")
    if figures["ours_over_libcosim"] is not None:
        print(f"  ours / libcosim:                           {figures['ours_over_libcosim']:.2f}")
    print(f"  faster than real time (loop):              {figures['faster_than_real_time']:.1f}x")
    print(f"  max |q - q_fine| of our run:               {deviation:.2e} rad (default {DEFAULT_SUBSTEPS} sub-steps)")
    for m, row in substeps.items():
        print(f"  sub-steps {m}: max |dq| {row['max_dq_rad']:.1e} rad, monolithic {row['monolithic_s']:.3f} s")
    Path(args.json).write_text(json.dumps(figures, indent=2) + "\n")
    print(f"wrote {args.json}")


if __name__ == "__main__":
    main()
