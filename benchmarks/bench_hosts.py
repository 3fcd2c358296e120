"""Our FMUs in other people's hosts: the per-step cost in a native host against a Python one, and
OMSimulator's command line against its Python API.

    python benchmarks/bench_hosts.py [--repeat 5] [--stop-time 10] [--json FILE]

Every figure is a median over --repeat runs, the variants interleaved run by run.

  native        tests/native/loop_host.c (a C program, dlopen, started under env -i: nothing set)
                driving the paper's closed loop, TwoLinkArm + APIDSMController: per step the
                plant's q, qdot into the controller, its torque into the plant, both read again,
                both stepped (8 FMI calls); its own clock around the loop
  ctypes        the same 8 calls per step, in the same order, from a Python process through
                preallocated ctypes arrays (how FMPy calls an FMU)
  ... null      the same two hosts on do-nothing FMUs with the same interface: the FMI floor
  omsimulator cli / api   OMSimulator (the tools folder, see docs/testing.md) on `cosim export`'s .ssp for 10 s:
                wall time of `env -i OMSimulator paper.ssp --stopTime=10`, and of a Python
                process running the same through OMSimulator's Python API

Targets (issue 11): native within 1.2x of ctypes; OMSimulator's command line within 1.5x of its
Python API.
"""
from __future__ import annotations

import argparse
import ctypes
import json
import os
import shlex
import statistics
import subprocess
import sys
import tarfile
import tempfile
import time
from pathlib import Path

HERE = Path(__file__).resolve().parent
ROOT = HERE.parent
sys.path.insert(0, str(ROOT))
sys.path.insert(0, str(ROOT / "tests"))

from bench_cosim import RawHost  # noqa: E402
from fmi_helpers import shared_tool  # noqa: E402
from fmpy import extract, read_model_description  # noqa: E402

from cosim.master.ssp import write_ssp  # noqa: E402
from cosim.paper.system import paper_system  # noqa: E402
from cosim.toolchain.build import build_all, build_script  # noqa: E402
from cosim.toolchain.shim import _fmi_headers  # noqa: E402

PLANT_OUT = ("q[1]", "q[2]", "qdot[1]", "qdot[2]")
TORQUE = ("tau[1]", "tau[2]")
OMSIMULATOR = shared_tool("omsimulator-linux64.tar.xz")
API_RUN = """
import sys
from OMSimulator import SSP
im = SSP(sys.argv[1]).instantiate()
im.setResultFile("out.csv"); im.setStopTime(float(sys.argv[2]))
im.setFixedStepSize(1e-3); im.setLoggingInterval(1e-3)
im.initialize(); im.simulate(); im.terminate(); im.delete()
"""


def vrs(path) -> tuple[dict, object]:
    md = read_model_description(str(path))
    return {v.name: v.valueReference for v in md.modelVariables}, md


def native(host: Path, plant, ctrl, steps: int, h: float) -> float:
    (pvr, pmd), (cvr, cmd) = vrs(plant), vrs(ctrl)
    dirs = [extract(str(plant)), extract(str(ctrl))]
    args = [f"pc:{pvr[n]}={cvr[n]}" for n in PLANT_OUT] + [f"cp:{cvr[n]}={pvr[n]}" for n in TORQUE]
    args += [f"po:{pvr[n]}" for n in PLANT_OUT] + [f"co:{cvr[n]}" for n in TORQUE]
    done = subprocess.run([str(host), dirs[0], pmd.coSimulation.modelIdentifier, pmd.guid, dirs[1], cmd.coSimulation.modelIdentifier,
                           cmd.guid, str(steps), repr(h), "plant-first", "1", "main", "terminate", *args],
                          capture_output=True, text=True, env={}, check=True)
    return float(done.stderr.rsplit("loop seconds:", 1)[1].split()[0])


def ctypes_loop(plant, ctrl, steps: int, h: float) -> float:
    """loop_host.c's loop, call for call, from Python."""
    hosts = RawHost(plant, "plant"), RawHost(ctrl, "controller")
    (p_out, four, x), (c_in, _, _), (c_out, two, u), (p_in, _, _) = (
        hosts[0].batch(PLANT_OUT), hosts[1].batch(PLANT_OUT), hosts[1].batch(TORQUE), hosts[0].batch(TORQUE))
    xp, up = (ctypes.c_double * 4)(), (ctypes.c_double * 2)()
    pget, pset, pstep, pc = hosts[0].get, hosts[0].set, hosts[0].step, hosts[0].c
    cget, cset, cstep, cc = hosts[1].get, hosts[1].set, hosts[1].step, hosts[1].c
    now, step = ctypes.c_double(), ctypes.c_double(h)
    rows = []
    start = time.perf_counter()
    for k in range(steps + 1):
        t = k * h
        pget(pc, p_out, four, x)
        cset(cc, c_in, four, x)
        cget(cc, c_out, two, u)
        pset(pc, p_in, two, u)
        pget(pc, p_out, four, xp)
        cget(cc, c_out, two, up)
        rows.append((t, *xp, *up))
        if k < steps:
            now.value = t
            pstep(pc, now, step, 1)
            cstep(cc, now, step, 1)
    elapsed = time.perf_counter() - start
    for host in hosts:
        host.free()
    return elapsed


def timed_run(command, **kwargs) -> float:
    start = time.perf_counter()
    subprocess.run(command, check=True, capture_output=True, **kwargs)
    return time.perf_counter() - start


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeat", type=int, default=5)
    parser.add_argument("--stop-time", type=float, default=10.0)
    parser.add_argument("--json", default=str(HERE / "results_hosts.json"))
    args = parser.parse_args()
    h, stop = 1e-3, args.stop_time
    steps = round(stop / h)
    work = Path(tempfile.mkdtemp(prefix="cosim-bench-hosts-"))
    fmus = {p.stem: p for p in build_all(work / "fmus")}
    null = [build_script(HERE / "slaves" / f"{name}.py", work / "null") for name in ("NullPlant", "NullController")]
    host = work / "loop_host"
    subprocess.run([*shlex.split(os.environ.get("CC", "cc")), "-O2", "-I", str(_fmi_headers()), str(ROOT / "tests" / "native" / "loop_host.c"),
                    "-o", str(host), "-ldl", "-lpthread"], check=True)
    pair = (fmus["TwoLinkArm"], fmus["APIDSMController"])
    oms = None
    if OMSIMULATOR.exists():
        with tarfile.open(OMSIMULATOR) as tar:
            tar.extractall(work, filter="tar")
        oms = work / "omsimulator"
        system = paper_system("apidsm", work / "fmus")
        system.stop_time = stop
        archive = write_ssp(system, work / "paper_apidsm.ssp", name="paper_apidsm")
        (work / "oms").mkdir()
    samples: dict[str, list[float]] = {k: [] for k in ("native", "ctypes", "native null", "ctypes null", "omsimulator cli", "omsimulator api")}
    for r in range(args.repeat):
        samples["native"].append(native(host, *pair, steps, h))
        samples["ctypes"].append(ctypes_loop(*pair, steps, h))
        samples["native null"].append(native(host, *null, steps, h))
        samples["ctypes null"].append(ctypes_loop(*null, steps, h))
        if oms is not None:
            samples["omsimulator cli"].append(timed_run(["env", "-i", str(oms / "bin" / "OMSimulator"), str(archive), f"--stopTime={stop!r}",
                                                         "--resultFile=out.csv"], cwd=work / "oms"))
            samples["omsimulator api"].append(timed_run([sys.executable, "-c", API_RUN, str(archive), repr(stop)], cwd=work / "oms",
                                                        env={"PYTHONPATH": str(oms / "lib" / "x86_64-linux-gnu"), "PATH": "/usr/bin:/bin"}))
        print(f"run {r + 1}/{args.repeat} done", file=sys.stderr)
    med = {k: statistics.median(v) if v else None for k, v in samples.items()}
    figures = {
        "scenario": f"APIDSM, {stop:g} s, h = {h:g} s, {steps} steps, {args.repeat} runs (medians)",
        "seconds": med,
        "per_step_us": {k: v * 1e6 / steps for k, v in med.items() if v is not None and "omsimulator" not in k},
        "native_over_ctypes": med["native"] / med["ctypes"],
        "native_over_ctypes_null": med["native null"] / med["ctypes null"],
        "omsimulator_cli_over_api": med["omsimulator cli"] / med["omsimulator api"] if oms is not None else None,
    }
    print(f"\n{figures['scenario']}")
    for key in ("native", "ctypes", "native null", "ctypes null"):
        print(f"  {key:<12} {med[key]:7.3f} s  {med[key] * 1e6 / steps:6.1f} us/step")
    print(f"  native / ctypes: {figures['native_over_ctypes']:.2f} (target <= 1.2); on do-nothing FMUs {figures['native_over_ctypes_null']:.2f}")
    if oms is not None:
        print(f"  OMSimulator command line {med['omsimulator cli']:.2f} s, Python API {med['omsimulator api']:.2f} s: "
              f"{figures['omsimulator_cli_over_api']:.2f} (target <= 1.5)")
    else:
        print(f"  OMSimulator: not measured ({OMSIMULATOR} is absent)")
    Path(args.json).write_text(json.dumps(figures, indent=2) + "\n")
    print(f"wrote {args.json}")


if __name__ == "__main__":
    main()
