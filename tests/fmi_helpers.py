"""Loading our FMUs through fmpy only, with their log messages captured."""
from __future__ import annotations

from fmpy import extract, read_model_description
from fmpy.fmi1 import calloc, free
from fmpy.fmi2 import FMU2Slave, fmi2CallbackAllocateMemoryTYPE, fmi2CallbackFreeMemoryTYPE, fmi2CallbackFunctions, fmi2CallbackLoggerTYPE

from cosim.master.system import Connection, System

_unzipped: dict = {}


def callbacks_saying(said: list) -> fmi2CallbackFunctions:
    """FMI 2.0 callbacks whose logger appends (status, message decoded) to ``said``; keep the
    returned object alive as long as the instance."""
    callbacks = fmi2CallbackFunctions()
    callbacks.logger = fmi2CallbackLoggerTYPE(lambda env, name, status, category, message: said.append((status, message.decode())))
    callbacks.allocateMemory = fmi2CallbackAllocateMemoryTYPE(calloc)
    callbacks.freeMemory = fmi2CallbackFreeMemoryTYPE(free)
    return callbacks


class Instance:
    """One FMU instance: the fmpy object, its value references by name and its log."""

    def __init__(self, path, name="instance", logging_on=True):
        path = str(path)
        if path not in _unzipped:
            _unzipped[path] = (read_model_description(path), extract(path))
        self.md, unzip = _unzipped[path]
        self.vr = {v.name: v.valueReference for v in self.md.modelVariables}
        self.log: list[tuple[int, str]] = []
        self._callbacks = fmi2CallbackFunctions()
        self._callbacks.logger = fmi2CallbackLoggerTYPE(self._on_log)
        self._callbacks.allocateMemory = fmi2CallbackAllocateMemoryTYPE(calloc)
        self._callbacks.freeMemory = fmi2CallbackFreeMemoryTYPE(free)
        self.fmu = FMU2Slave(guid=self.md.guid, unzipDirectory=unzip, modelIdentifier=self.md.coSimulation.modelIdentifier, instanceName=name)
        self.fmu.instantiate(callbacks=self._callbacks, loggingOn=logging_on)

    def _on_log(self, env, instance, status, category, message):
        self.log.append((status, message.decode("utf-8")))

    def initialize(self, parameters: dict | None = None):
        self.fmu.setupExperiment(startTime=0.0)
        self.fmu.enterInitializationMode()
        self.set(parameters or {})
        self.fmu.exitInitializationMode()
        return self

    def set(self, values: dict):
        for name, value in values.items():
            if isinstance(value, bool):
                self.fmu.setBoolean([self.vr[name]], [value])
            elif isinstance(value, int):
                self.fmu.setInteger([self.vr[name]], [value])
            else:
                self.fmu.setReal([self.vr[name]], [value])

    def set_reals(self, names, values):
        self.fmu.setReal([self.vr[n] for n in names], list(values))

    def get(self, names):
        return self.fmu.getReal([self.vr[n] for n in names])

    def free(self):
        """fmi2FreeInstance, once (a test may free early; the fixture frees the rest)."""
        if not getattr(self, "freed", False):
            self.freed = True
            self.fmu.freeInstance()


def ssd_folder(system, folder):
    """``system`` as a folder holding its FMUs (an SSD may only name FMUs inside its folder) and
    its SystemStructure.ssd; returns the SSD's path."""
    from pathlib import Path

    from cosim.master.ssp import SSD, ssd_text

    folder = Path(folder)
    folder.mkdir(parents=True, exist_ok=True)
    for name, path in system.components.items():
        (folder / f"{name}.fmu").write_bytes(Path(path).read_bytes())
    (folder / SSD).write_text(ssd_text(system, {name: f"{name}.fmu" for name in system.components}))
    return folder / SSD


def shared_tool(*parts: str):
    """``<parts>`` in the folder $COSIM_TOOLS names (OMSimulator's archive, fmusim, the Reference
    FMUs), else the tools folder of the workplace beside the project (found from any copy of it, the
    mutation runs' included), or where it would be when it is absent."""
    import os
    from pathlib import Path

    if os.environ.get("COSIM_TOOLS"):
        return Path(os.environ["COSIM_TOOLS"]).expanduser().absolute().joinpath(*parts)
    here = Path(__file__).resolve()
    for folder in here.parents:
        candidate = folder / "shared" / "tools"
        if candidate.is_dir():
            return candidate.joinpath(*parts)
    return here.parents[2] / "shared" / "tools" / Path(*parts)


def _reference_fmus():
    """Where the Modelica Association's Reference FMUs are: $COSIM_REFERENCE_FMUS (a folder of
    them, such as the FMI 2.0 ones of a Reference-FMUs release), else those of shared_tool."""
    import os
    from pathlib import Path

    chosen = os.environ.get("COSIM_REFERENCE_FMUS")
    return Path(chosen).expanduser().absolute() if chosen else shared_tool("reference-fmus")


REFERENCE_FMUS = _reference_fmus()


def reference_fmu(name: str):
    """The Reference FMU ``name`` (Feedthrough, Stair, ...), or the test skipped saying where it was looked for."""
    import pytest

    path = REFERENCE_FMUS / f"{name}.fmu"
    if not path.exists():
        pytest.skip(f"the Reference FMUs are not here ({path}; set COSIM_REFERENCE_FMUS to a folder of them)")
    return path
TOY_FMUS = ("Gain", "Integrator", "Faulty", "Forgetful", "Crashing", "Chatty")  # tests/slaves/<name>.py, built by conftest's toy_fmus


def copied_fmu(fmu, target, changes: dict, dropped: str = ""):
    """A copy of ``fmu`` at ``target`` with each entry ``changes`` names made new: its bytes, or
    what a function of its old bytes makes of them (an entry it does not hold is added), and none
    of its other entries under ``dropped``; nothing else of it changed."""
    import zipfile

    with zipfile.ZipFile(fmu) as src, zipfile.ZipFile(target, "w") as dst:
        for item in src.infolist():
            if item.filename in changes:
                change = changes[item.filename]
                dst.writestr(item, change(src.read(item)) if callable(change) else change)
            elif not (dropped and item.filename.startswith(dropped)):
                dst.writestr(item, src.read(item))
        for name in set(changes) - set(src.namelist()):
            dst.writestr(name, changes[name])
    return target


def edited_fmu(fmu, target, edit):
    """A copy of ``fmu`` at ``target`` whose modelDescription.xml went through ``edit`` (bytes to bytes)."""
    return copied_fmu(fmu, target, {"modelDescription.xml": edit})


def on_pythonfmus_library(fmu, folder):
    """A copy of our FMI 2.0 ``fmu`` in ``folder`` whose Linux binary is pythonfmu's own library,
    without ours: how a plain pythonfmu build of the slave behaves."""
    from pathlib import Path

    import pythonfmu

    library = Path(pythonfmu.__file__).parent / "resources" / "binaries" / "linux64" / "libpythonfmu-export.so"
    model = read_model_description(str(fmu)).coSimulation.modelIdentifier
    return with_binaries(fmu, folder, {f"binaries/linux64/{model}.so": library.read_bytes()}, dropped="binaries/linux64/")


def with_binaries(fmu, folder, binaries: dict, dropped: str = ""):
    """A copy of ``fmu`` in ``folder`` (made if missing), of the same name, with ``binaries``
    ({entry: bytes}) in place of its own, and none of its other entries under ``dropped``."""
    from pathlib import Path

    Path(folder).mkdir(parents=True, exist_ok=True)
    return copied_fmu(fmu, Path(folder) / Path(fmu).name, binaries, dropped)


def chain(toy_fmus):
    """An integrator feeding two gains in a row: src.y -> g1.u, g1.y -> g2.u (k 2 and 3)."""
    return System(
        components={"src": str(toy_fmus["Integrator"]), "g1": str(toy_fmus["Gain"]), "g2": str(toy_fmus["Gain"])},
        connections=[Connection("g1.y", "g2.u"), Connection("src.y", "g1.u")],  # listed out of order on purpose
        parameters={"g1.k": 2.0, "g2.k": 3.0, "src.x0": 1.0},
        stop_time=0.5,
        step=0.1,
    )


class Spy:
    """Stands in for one raw FMI function of an instance: calls it, records master.running at the
    call, and answers ``status`` instead of its own from call number ``at`` on."""

    def __init__(self, master, instance, function, status=None, at=0):
        comp = master.components[instance]
        own = comp.raw_function
        self.function, self.real = function, own(function)
        self.master, self.status, self.at, self.calls, self.running = master, status, at, 0, []
        comp.raw_function = lambda name: self if name == function else own(name)

    def __call__(self, *args):
        self.running.append(self.master.running)
        own = self.real(*args)
        self.calls += 1
        return self.status if self.status is not None and self.calls > self.at else own
