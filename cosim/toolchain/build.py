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
from .shim import Libraries, compile_shim, install

_ROOT = Path(fmu_src.__file__).resolve().parent.parent


def _slave_class(name: str):
    package, _ = SOURCES[name]
    module = importlib.import_module(f"{package}.{name}")
    return module, getattr(module, name)


def requirements(self_contained: bool, fmi_version: int = 2) -> str:
    """What the FMU needs on the machine that runs it, as HTML."""
    from .shim import PLATFORMS

    version = f"{sys.version_info.major}.{sys.version_info.minor}"
    linux = ("nothing: it carries its own CPython " + version + f" (in binaries/{PLATFORMS[fmi_version]}/python/); in a Python "
             "host of 3.10 or newer it runs on the host's interpreter instead") if self_contained else (
             "CPython 3.10 or newer with its shared library (libpython3.X.so.1.0) installed, CPython " + version +
             " (the build's) preferred; nothing to set. In a Python host (FMPy, libcosimpy) it runs on the host's "
             "interpreter, of 3.10 or newer. Where no CPython is installed, use a self-contained build "
             "(cosim build --self-contained)")
    windows = ("<li>Windows x86_64: the binary is PythonFMU's, untested here: CPython " + version + " with the folder of its "
               "python3X.dll on PATH and PYTHONHOME set.</li>") if fmi_version == 2 else (
               "<li>Windows, macOS: none; this FMI 3.0 FMU has Linux binaries only (its FMI 2.0 twin has PythonFMU's "
               "Windows one).</li>")
    return ("<h2>What it needs on the target machine</h2><ul>"
            f"<li>Linux x86_64 (glibc): {html.escape(linux)}.</li>{windows}"
            "<li>Nothing else: the model, its glue and PythonFMU's Python part travel inside the FMU; they import only the "
            "standard library.</li></ul>")


def documentation(name: str, self_contained: bool = False, fmi_version: int = 2) -> str:
    """The HTML page of one FMU: its purpose, what it needs, its equations and variable table."""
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
        f"<h1>{name}</h1><p>{html.escape(cls.description)}</p>{requirements(self_contained, fmi_version)}<h2>Semantics and equations</h2>{pre}"
        "<h2>Variables</h2><table border='1'><tr><th>name</th><th>causality</th><th>unit</th><th>start</th>"
        f"<th>description</th></tr>{''.join(rows)}</table></body></html>\n"
    )


def as_fmi3(files: dict[str, bytes]) -> dict[str, bytes]:
    """The entries of an FMI 2.0 FMU of ours as the FMI 3.0 FMU of the same model: its
    modelDescription.xml translated (fmi3.py), pythonfmu's FMI 2.0 binaries gone (our FMI 3.0
    library is installed afterwards), everything else as it is."""
    from xml.etree.ElementTree import ElementTree, fromstring, indent

    import pythonfmu

    from . import fmi3

    root = fmi3.description(fromstring(files["modelDescription.xml"]), f"apidsm-cosim (PythonFMU {pythonfmu.__version__})")
    indent(root, "\t")
    out = {n: d for n, d in files.items() if not n.startswith("binaries/")}
    buffer = io.BytesIO()
    ElementTree(root).write(buffer, encoding="UTF-8", xml_declaration=True)
    out["modelDescription.xml"] = buffer.getvalue()
    return out


def _finish(fmu: Path, model_identifier: str, libraries: Libraries | None, fmi_version: int = 2) -> None:
    """Rewrite pythonfmu's archive: the bundled Python under names of its own (bundle.py), for
    FMI 3.0 the description in its words (as_fmi3), our Linux libraries (when there are) in place
    of pythonfmu's, and for a self-contained build the Python it carries (selfcontained.py)."""
    with zipfile.ZipFile(fmu) as z:
        files = {item.filename: z.read(item) for item in z.infolist()}
    files = isolate(files, model_identifier)
    if fmi_version == 3:
        files = as_fmi3(files)
    if libraries is not None:
        files = install(files, model_identifier, libraries)
    if libraries is not None and libraries.self_contained:
        from .selfcontained import python_entries

        files.update(python_entries(files, model_identifier, libraries.platform))
    with AtomicFile(fmu, binary=True) as partial, zipfile.ZipFile(partial.file, "w", zipfile.ZIP_DEFLATED) as z:
        for name, data in files.items():
            z.writestr(name, data)


def build_script(script: Path, out_dir: Path, shim: Libraries | None, documentation_folder=None, fmi_version: int = 2,
                 **options) -> Path:
    """Build the slave in ``script`` (its class named after the file) with fmu_src and fmu_glue
    bundled under names of its own, as an FMU of ``fmi_version`` (2 or 3; 3 needs ``shim`` of
    that version); with ``shim``, its Linux library brings Python into native hosts and reports
    announced errors as fmi2Error/fmi3Error."""
    if fmi_version == 3 and (shim is None or shim.fmi_version != 3):
        raise UsageError("an FMI 3.0 FMU of ours needs our FMI 3.0 library: compiling it needs a C compiler on Linux")
    from pythonfmu.builder import FmuBuilder

    script = Path(script)
    path = Path(FmuBuilder.build_FMU(
        script,
        dest=Path(out_dir) / f"{script.stem}.fmu",
        project_files=[Path(fmu_src.__file__).parent, Path(fmu_glue.__file__).parent],
        documentation_folder=documentation_folder,
        **options,
    ))
    try:
        _finish(path, script.stem, shim, fmi_version)
    except BaseException:
        path.unlink(missing_ok=True)  # pythonfmu's archive is not the FMU asked for
        raise
    return path


def build_fmu(name: str, out_dir: Path, shim: Libraries | None = None) -> Path:
    """Build one of our FMUs, with its documentation folder, in the FMI version of ``shim``."""
    package, _ = SOURCES[name]
    version = shim.fmi_version if shim is not None else 2
    with tempfile.TemporaryDirectory(prefix="cosim-doc-") as doc:
        Path(doc, "index.html").write_text(documentation(name, shim is not None and shim.self_contained, version), encoding="utf-8")
        return build_script(_ROOT / package / f"{name}.py", out_dir, shim, doc, version, canGetAndSetFMUstate=True,
                            canSerializeFMUstate=True)


def build_all(out_dir: str | Path = "dist", names=ALL, self_contained: bool = False, fmi_version: int = 2) -> list[Path]:
    """Build the named FMUs (default: all four) into ``out_dir``, as FMI ``fmi_version`` (2 or
    3) co-simulation FMUs; ``self_contained``: each carries the Python it runs in (Linux only).

    Without a C compiler (or off Linux) FMI 2.0 FMUs keep pythonfmu's library as it is, which
    reports refused input as fmi2Fatal, and a warning says so; FMI 3.0 ones cannot be built."""
    if fmi_version not in (2, 3):
        raise UsageError(f"FMI version {fmi_version!r} violates the rule: must be 2 or 3")
    out_dir = Path(out_dir)
    try:
        out_dir.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise UsageError(f"cannot create the output folder {str(out_dir)!r}: {exc.strerror}") from None
    if str(_ROOT) not in sys.path:
        sys.path.insert(0, str(_ROOT))
    with tempfile.TemporaryDirectory(prefix="cosim-shim-") as work:
        shim, why_not = compile_shim(Path(work), self_contained, fmi_version)
        if shim is None and self_contained:
            raise UsageError(f"cannot build self-contained FMUs: {why_not}")
        if shim is None and fmi_version == 3:
            raise UsageError(f"cannot build FMI 3.0 FMUs: {why_not}")
        if shim is None:
            print(f"cosim build: warning: {why_not}; the FMUs will report refused input as fmi2Fatal", file=sys.stderr)
        return [build_fmu(name, out_dir, shim) for name in names]
