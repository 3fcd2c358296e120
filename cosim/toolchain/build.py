"""Build the plant and controller FMUs from their sources with pythonfmu.

Each FMU bundles ``fmu_src`` (the mathematics) and ``fmu_glue`` (the shared FMI glue), so it
runs in a Python host where this project is not installed; the slaves need only the standard
library at run time.  A ``documentation/index.html`` inside each FMU lists its equations and
every variable.
"""
from __future__ import annotations

import html
import importlib
import io
import sys
import tempfile
import zipfile
from pathlib import Path

import fmu_glue
import fmu_src

from ..master.errors import UsageError
from ..master.files import AtomicFile
from .bundle import isolate
from .catalog import ALL, PLANT_FMU, SOURCES
from .hostenv import glibc_floor
from .requirements import compiled_requirements
from .shim import ARCHITECTURES, BUNDLED_HOME, DEFAULT_ARCH, MACHINE, Libraries, install, prebuilt

_ROOT = Path(fmu_src.__file__).resolve().parent.parent


def _slave_class(name: str):
    package, _ = SOURCES[name]
    module = importlib.import_module(f"{package}.{name}")
    return module, getattr(module, name)


def targets(fmi_version: int = 2, self_contained: bool = False, arch: str | None = None,
            target_python: str | None = None) -> tuple[Libraries, ...]:
    """The prebuilt libraries an FMU carries: a self-contained one this machine's architecture
    (the Python it carries is this machine's), or ``arch`` with the CPython of that machine that
    ``target_python`` names (its libpython), and Windows; an FMI 3.0 one every Linux
    architecture (or the one ``arch``), each in its folder, and Windows; an FMI 2.0 one the one
    Linux ``arch`` (default this machine's) in binaries/linux64, and Windows in binaries/win64."""
    import dataclasses

    if target_python is not None and (not self_contained or arch is None):
        raise UsageError("--target-python names the CPython a self-contained FMU carries for another machine: it goes with "
                         "--self-contained and --arch")
    if self_contained:
        carried = None
        if target_python is not None:
            from .selfcontained import target_python as carried_python

            carried = carried_python(target_python)
        elif not sys.platform.startswith("linux") or MACHINE not in ARCHITECTURES:
            raise UsageError(f"cannot build self-contained FMUs here: they carry this machine's Python, and this is "
                             f"{sys.platform} {MACHINE}, not Linux on {' or '.join(ARCHITECTURES)}")
        elif arch not in (None, MACHINE):
            raise UsageError(f"architecture {arch!r} violates the rule: a self-contained FMU carries this machine's Python, "
                             f"so it is built for this machine's architecture ({MACHINE}), unless --target-python names the "
                             f"CPython of the {arch} machine it carries (its libpython3.X.so.1.0)")
        return (dataclasses.replace(prebuilt(fmi_version, arch or MACHINE, True), carried=carried),
                prebuilt(fmi_version, self_contained=True, system="windows"))
    archs = ARCHITECTURES if fmi_version == 3 and arch is None else (arch or DEFAULT_ARCH,)
    return (*(prebuilt(fmi_version, a) for a in archs), prebuilt(fmi_version, system="windows"))


def requirements(libraries: tuple[Libraries, ...]) -> str:
    """What the FMU needs on the machine that runs it, as HTML."""
    version = f"{sys.version_info.major}.{sys.version_info.minor}"
    self_contained = libraries[0].self_contained
    linux_libraries = [lib for lib in libraries if lib.target.system == "linux"]
    machines = " and ".join(f"{lib.arch} (binaries/{lib.platform}/)" for lib in linux_libraries)
    linux = ("nothing: it carries its own CPython " + version + f" (in binaries/{libraries[0].platform}/python/); in a Python "
             "host of 3.10 or newer it runs on the host's interpreter instead") if self_contained else (
             "CPython 3.10 or newer with its shared library (libpython3.X.so.1.0) installed, CPython " + version +
             " (the build's) preferred; nothing to set. In a Python host (FMPy, libcosimpy) it runs on the host's "
             "interpreter, of 3.10 or newer. Where no CPython is installed, use a self-contained build "
             "(cosim build --self-contained)")
    windows = [lib for lib in libraries if lib.target.system == "windows"]
    if windows and self_contained:
        from . import embed

        windows_text = (f"<li>Windows x86_64 (binaries/{windows[0].platform}/): nothing: it carries python.org's CPython 3."
                        f"{embed.MINOR} (in binaries/{windows[0].platform}/python/); in a Python host of 3.10 or newer it runs on "
                        "the host's interpreter instead.</li>")
    elif windows:
        windows_text = (f"<li>Windows x86_64 (binaries/{windows[0].platform}/): CPython 3.10 or newer installed (python.org's "
                        "installer, the py launcher's, any registered in the registry or on PATH), CPython " + version +
                        " preferred; nothing to set. In a Python host it runs on the host's interpreter; in MATLAB and Simulink on "
                        "MATLAB's Python when MATLAB has loaded one.</li>")
    else:
        windows_text = "<li>Windows: none; this FMU has Linux binaries only.</li>"
    windows_text += "<li>macOS: none.</li>"
    return ("<h2>What it needs on the target machine</h2><ul>"
            f"<li>Linux with glibc 2.17 or newer on {html.escape(machines)}: {html.escape(linux)}.</li>{windows_text}"
            "<li>Nothing else: the model, its glue and PythonFMU's Python part travel inside the FMU; they import only the "
            "standard library.</li></ul>")


def documentation(name: str, libraries: tuple[Libraries, ...]) -> str:
    """The HTML page of one FMU: its purpose, what it needs, its equations and variable table."""
    fmi_version = libraries[0].fmi_version
    module, cls = _slave_class(name)
    equation_modules = [importlib.import_module(m) for m in SOURCES[name][1]]
    slave = cls(instance_name="documentation")
    semantics = [module.__doc__]
    if name != PLANT_FMU:
        semantics.append(importlib.import_module("fmu_glue.controller").__doc__)
    rows = []
    for var in slave.vars.values():
        unit = slave._units.get(var.value_reference, "")
        start = slave.value(var.name) if var.causality.name in ("parameter", "input") else ""
        rows.append(
            "<tr>" + "".join(f"<td>{html.escape(str(c))}</td>" for c in (var.name, var.causality.name, unit, start, var.description)) + "</tr>"
        )
    pre = "".join(f"<pre>{html.escape(text.strip())}</pre>" for text in semantics + [m.__doc__ for m in equation_modules])
    if fmi_version == 3:
        pre = ("<p>This is the FMI 3.0 build of the model: the same slave, variables and numbers as its FMI 2.0 build. Where the "
               "text below names an FMI 2.0 call, read its FMI 3.0 counterpart (fmi2DoStep: fmi3DoStep, fmi2SetReal: "
               "fmi3SetFloat64, fmi2SetupExperiment and fmi2EnterInitializationMode: fmi3EnterInitializationMode, fmi2Error: "
               "fmi3Error). FMI 3.0 adds the independent variable time; Real variables are Float64, Integer ones Int32.</p>") + pre
    return (
        f"<!DOCTYPE html><html><head><meta charset='utf-8'><title>{name}</title></head><body>"
        f"<h1>{name}</h1><p>{html.escape(cls.description)}</p>{requirements(libraries)}<h2>Semantics and equations</h2>{pre}"
        "<h2>Variables</h2><table border='1'><tr><th>name</th><th>causality</th><th>unit</th><th>start</th>"
        f"<th>description</th></tr>{''.join(rows)}</table></body></html>\n"
    )


def as_fmi3(files: dict[str, bytes]) -> dict[str, bytes]:
    """The entries of an FMI 2.0 FMU of ours as the FMI 3.0 FMU of the same model: its
    modelDescription.xml translated (fmi3.py), pythonfmu's FMI 2.0 binaries gone (our FMI 3.0
    library is installed afterwards), everything else as it is.  A PythonFMU3 FMU's description
    is FMI 3.0's already: it stays, and PythonFMU3's binaries and their sources go."""
    from xml.etree.ElementTree import ElementTree, fromstring, indent

    from . import fmi3

    md = fromstring(files["modelDescription.xml"])
    if md.get("fmiVersion", "").startswith("3."):
        return {n: d for n, d in files.items() if not n.startswith(("binaries/", "sources/"))}
    root = fmi3.description(md, md.get("generationTool"))
    indent(root, "\t")
    out = {n: d for n, d in files.items() if not n.startswith("binaries/")}
    buffer = io.BytesIO()
    ElementTree(root).write(buffer, encoding="UTF-8", xml_declaration=True)
    out["modelDescription.xml"] = buffer.getvalue()
    return out


def with_generation_tool(description: bytes) -> bytes:
    """The description saying that this project made the FMU, and which builder wrote the
    description it started from (pythonfmu's "PythonFMU 0.7.0", PythonFMU3's): "apidsm-cosim
    0.1.0 (description by PythonFMU 0.7.0)", in either standard."""
    import re
    from importlib.metadata import PackageNotFoundError, version

    try:
        ours = f"apidsm-cosim {version('apidsm-cosim')}"
    except PackageNotFoundError:  # run from a checkout that is not installed
        ours = "apidsm-cosim"

    def said(match: re.Match) -> bytes:
        builder = match.group(2).decode()
        return match.group(1) + html.escape(f"{ours} (description by {builder})" if builder else ours).encode() + match.group(3)

    text, count = re.subn(rb'(<fmiModelDescription\b[^>]*?\bgenerationTool=")([^"]*)(")', said, description, count=1)
    return text if count else re.sub(rb"<fmiModelDescription\b", b'<fmiModelDescription generationTool="' + ours.encode() + b'"',
                                      description, count=1)


def honest_description(files: dict[str, bytes], self_contained: bool) -> dict[str, bytes]:
    """A self-contained FMU needs no tool to run (needsExecutionTool="false", both standards): it
    carries its Python for each of its platforms; a default one needs an installed CPython, and
    keeps pythonfmu's "true"."""
    if not self_contained:
        return files
    import re

    out = dict(files)
    text = out["modelDescription.xml"].decode("utf-8")
    text, count = re.subn(r'(<CoSimulation\b[^>]*?\bneedsExecutionTool=")true(")', r"\1false\2", text, count=1)
    if count == 0:
        text = re.sub(r"<CoSimulation\b", '<CoSimulation needsExecutionTool="false"', text, count=1)
    out["modelDescription.xml"] = text.encode("utf-8")
    return out


def _finish(fmu: Path, model_identifier: str, libraries: tuple[Libraries, ...], describe=None, importable: tuple[Path, ...] = (),
            builder: str = "cosim build", **bundling) -> None:
    """Rewrite pythonfmu's archive: its description first through ``describe`` when given, the
    bundled Python under names of its own (bundle.py; its ``bundled`` and ``traced`` names in
    ``bundling``, ours by default), for FMI 3.0 the description in its words (as_fmi3), our
    libraries in place of pythonfmu's, the description honest about what it needs, and for a
    self-contained build the Python it carries (selfcontained.py; ``importable``: the folders
    of the model's requirements as installed for this Python, for tracing its imports; ``builder``:
    the command that builds it, which its messages name)."""
    with zipfile.ZipFile(fmu) as z:
        files = {item.filename: z.read(item) for item in z.infolist()}
    if describe is not None:
        files["modelDescription.xml"] = describe(files["modelDescription.xml"])
    files["modelDescription.xml"] = with_generation_tool(files["modelDescription.xml"])
    files = isolate(files, model_identifier, **bundling)
    if libraries[0].fmi_version == 3:
        files = as_fmi3(files)
    carried, floors = {}, {}
    if libraries[0].self_contained:
        from . import embed
        from .selfcontained import extension_modules, python_entries, traced_files

        traced = traced_files(files, model_identifier, importable)
        for library in libraries:
            if library.target.system == "windows":
                entries = embed.python_entries(f"binaries/{library.platform}/{BUNDLED_HOME}", extension_modules(traced))
            else:
                entries = python_entries(files, model_identifier, library.platform, traced, library.carried)
                own = compiled_requirements(files, *library.carried_python)
                floors[library] = glibc_floor({**entries, **own}) or ""  # the newest glibc the carried libpython and extension modules need
            carried.update(entries)
    for library in libraries:
        files = install(files, model_identifier, library, floors.get(library, ""), builder)
    files = honest_description(files, libraries[0].self_contained)
    files.update(carried)
    with AtomicFile(fmu, binary=True) as partial, zipfile.ZipFile(partial.file, "w", zipfile.ZIP_DEFLATED) as z:
        for name, data in files.items():
            z.writestr(name, data)


def build_script(script: Path, out_dir: Path, libraries: tuple[Libraries, ...] | None = None, documentation_folder=None,
                 **options) -> Path:
    """Build the slave in ``script`` (its class named after the file) with fmu_src and fmu_glue
    bundled under names of its own, as an FMU of ``libraries`` (targets(): FMI 2.0 for this
    machine's architecture when None): our library brings Python into native hosts and reports
    announced errors as fmi2Error/fmi3Error."""
    from pythonfmu.builder import FmuBuilder

    libraries = libraries or targets()
    script = Path(script)
    path = Path(FmuBuilder.build_FMU(
        script,
        dest=Path(out_dir) / f"{script.stem}.fmu",
        project_files=[Path(fmu_src.__file__).parent, Path(fmu_glue.__file__).parent],
        documentation_folder=documentation_folder,
        **options,
    ))
    try:
        _finish(path, script.stem, libraries)
    except BaseException:
        path.unlink(missing_ok=True)  # pythonfmu's archive is not the FMU asked for
        raise
    return path


def build_fmu(name: str, out_dir: Path, libraries: tuple[Libraries, ...] | None = None) -> Path:
    """Build one of our FMUs, with its documentation folder, for ``libraries`` (targets())."""
    package, _ = SOURCES[name]
    libraries = libraries or targets()
    with tempfile.TemporaryDirectory(prefix="cosim-doc-") as doc:
        Path(doc, "index.html").write_text(documentation(name, libraries), encoding="utf-8")
        return build_script(_ROOT / package / f"{name}.py", out_dir, libraries, doc, canGetAndSetFMUstate=True,
                            canSerializeFMUstate=True)


def build_all(out_dir: str | Path = "dist", names=ALL, self_contained: bool = False, fmi_version: int = 2,
              arch: str | None = None, target_python: str | None = None) -> list[Path]:
    """Build the named FMUs (default: all four) into ``out_dir``, as FMI ``fmi_version`` (2 or
    3) co-simulation FMUs on the package's prebuilt libraries; ``self_contained``: each carries
    the Python it runs in (this machine's architecture, or with ``target_python`` the CPython of
    another machine, its libpython3.X.so named); ``arch``: the one Linux architecture of the FMUs
    (x86_64 or aarch64; default: this machine's for FMI 2.0, every one for FMI 3.0)."""
    if fmi_version not in (2, 3):
        raise UsageError(f"FMI version {fmi_version!r} violates the rule: must be 2 or 3")
    libraries = targets(fmi_version, self_contained, arch, target_python)
    out_dir = Path(out_dir)
    try:
        out_dir.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise UsageError(f"cannot create the output folder {str(out_dir)!r}: {exc.strerror}") from None
    if str(_ROOT) not in sys.path:
        sys.path.insert(0, str(_ROOT))
    return [build_fmu(name, out_dir, libraries) for name in names]
