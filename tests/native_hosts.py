"""Native hosts for the tests: the C programs of tests/native compiled here, one FMU or a closed
loop driven through them (optionally on an imitated machine, tests/machines.py), and the same
calls made through FMPy in this process for the numbers to compare with."""
import os
import shlex
import shutil
import subprocess
from pathlib import Path

import machines
from fmi_helpers import Instance
from fmpy import extract, read_model_description

from cosim.toolchain.shim import _fmi_headers

STEPS, STEP = 300, 1e-3
NOTHING_SET: dict[str, str] = {}  # the environment of `env -i`


def compile_host(folder: Path, name: str, arch: str | None = None) -> Path:
    """tests/native/``name``.c compiled with the machine's cc, or by the pinned zig for ``arch``:
    "x86_64" or "aarch64" for glibc 2.17, so that it runs on every chroot of that architecture
    (tests/chroots.py), or "windows" (x86_64, for Wine: tests/wine.py)."""
    source = Path(__file__).parent / "native" / f"{name}.c"
    links = ["-ldl", "-lpthread"]
    if arch is None:
        compiler = shlex.split(os.environ.get("CC", "cc"))
        assert shutil.which(compiler[0]), "a C compiler is needed (set CC)"
        exe = folder / name
    else:
        from cosim.toolchain.prebuilt import ZIG_TARGETS, zig

        target = "x86_64-windows" if arch == "windows" else f"{arch}-linux"
        compiler = [*zig(), "cc", "-target", ZIG_TARGETS[target]]
        exe = folder / (f"{name}.exe" if arch == "windows" else f"{name}-{arch}")
        links = [] if arch == "windows" else links
    subprocess.run([*compiler, "-O2", "-Wall", "-Werror", "-I", str(_fmi_headers()), str(source), "-o", str(exe), *links], check=True)
    return exe


def native_run(host, fmu, parameters, inputs, outputs, env, machine=None, runner=None, logging_on=False):
    """Run one FMU in ``host``; ``machine``: the arguments of machines.command (keep, way);
    ``runner``: as native_loop's; ``logging_on``: instantiate it with debug logging on."""
    md = read_model_description(str(fmu))
    vr = {v.name: v.valueReference for v in md.modelVariables}
    args = [f"p:{vr[k]}={v!r}" for k, v in parameters.items()] + [f"i:{vr[k]}={v!r}" for k, v in inputs.items()]
    args += [f"o:{vr[k]}" for k in outputs] + (["log:on"] if logging_on else [])
    unzip = extract(str(fmu))
    try:
        command = [str(host)] if isinstance(host, (str, Path)) else list(host)
        argv = [*command, unzip, md.coSimulation.modelIdentifier, md.guid, str(STEPS), repr(STEP), *args]
        if runner is not None:
            done = runner(argv, unzip, [Path(command[0]).parent, Path(unzip)])
        else:
            if machine is not None:
                argv, env = machines.command(argv, env=env, **machine), None
            done = subprocess.run(argv, capture_output=True, text=True, env=env, timeout=120, cwd=unzip)  # away from the project
    finally:
        shutil.rmtree(unzip, ignore_errors=True)
    return done


def fmpy_run(fmu, parameters, inputs, outputs):
    inst = Instance(fmu, "fmpy").initialize(parameters)
    rows = []
    try:
        for k in range(STEPS + 1):
            t = k * STEP
            inst.set_reals(list(inputs), list(inputs.values()))
            rows.append([t, *inst.get(outputs)])
            if k < STEPS:
                inst.fmu.doStep(t, STEP)
    finally:
        inst.free()
    return rows


PLANT_OUT = ("q[1]", "q[2]", "qdot[1]", "qdot[2]")
TORQUE = ("tau[1]", "tau[2]")
LOOP_STEPS = 2500  # through the payload pick-up at 2 s


def fmpy_loop(plant_fmu, ctrl_fmu, steps=LOOP_STEPS):
    """The reference: the same calls in the same order through FMPy in this process."""
    plant, ctrl = Instance(plant_fmu, "plant").initialize(), Instance(ctrl_fmu, "controller").initialize()
    rows = []
    try:
        for k in range(steps + 1):
            t = k * STEP
            ctrl.set_reals(PLANT_OUT, plant.get(PLANT_OUT))
            plant.set_reals(TORQUE, ctrl.get(TORQUE))
            rows.append([t, *plant.get(PLANT_OUT), *ctrl.get(TORQUE)])
            if k < steps:
                plant.fmu.doStep(t, STEP)
                ctrl.fmu.doStep(t, STEP)
    finally:
        plant.free()
        ctrl.free()
    return rows


def native_loop(loop_host, plant_fmu, ctrl_fmu, free="plant-first", loops=1, thread="main", terminate="terminate", env=None,
                machine=None, runner=None, steps=LOOP_STEPS):
    """Run the closed loop in the C host; returns (rows of each loop, completed process).
    ``machine``: the arguments of machines.command (keep, way); ``runner``: runs it elsewhere,
    a function of (argv, cwd, the folders it reads) returning the completed process."""
    mds = [read_model_description(str(f)) for f in (plant_fmu, ctrl_fmu)]
    pvr, cvr = ({v.name: v.valueReference for v in md.modelVariables} for md in mds)
    args = [f"pc:{pvr[n]}={cvr[n]}" for n in PLANT_OUT] + [f"cp:{cvr[n]}={pvr[n]}" for n in TORQUE]
    args += [f"po:{pvr[n]}" for n in PLANT_OUT] + [f"co:{cvr[n]}" for n in TORQUE]
    dirs = [extract(str(f)) for f in (plant_fmu, ctrl_fmu)]
    try:
        ids = [(d, md.coSimulation.modelIdentifier, md.guid) for d, md in zip(dirs, mds)]
        argv = [str(loop_host), *ids[0], *ids[1], str(steps), repr(STEP), free, str(loops), thread, terminate, *args]
        env = NOTHING_SET if env is None else env
        if runner is not None:
            done = runner(argv, dirs[0], [Path(loop_host).parent, *dirs])
        else:
            if machine is not None:
                argv, env = machines.command(argv, env=env, **machine), None
            done = subprocess.run(argv, capture_output=True, text=True, env=env, timeout=300, cwd=dirs[0])
    finally:
        for d in dirs:
            shutil.rmtree(d, ignore_errors=True)
    rows = [[] for _ in range(loops)]
    for line in done.stdout.splitlines():
        loop, *values = line.split()
        rows[int(loop)].append([float(x) for x in values])
    return rows, done
