"""Build the plant and controller FMUs from their sources with pythonfmu.

Each FMU bundles ``fmu_src`` (the mathematics) and ``fmu_glue`` (the shared FMI glue), so it
runs in a Python host where this project is not installed; the slaves need only the standard
library at run time.  A ``documentation/index.html`` inside each FMU lists its equations and
every variable.
"""
from __future__ import annotations

import html
import importlib
import sys
import tempfile
from pathlib import Path

import fmu_glue
import fmu_src
from fmu_src import anftsm, apidsm, arm, itsm, plant

from .errors import UsageError

_ROOT = Path(fmu_src.__file__).resolve().parent.parent
FMUS = {
    "TwoLinkArm": ("plant_fmu", (plant, arm)),
    "APIDSMController": ("controller_fmu", (apidsm,)),
    "ITSMController": ("controller_fmu", (itsm,)),
    "ANFTSMController": ("controller_fmu", (anftsm,)),
}
CONTROLLER_FMUS = {"apidsm": "APIDSMController", "itsm": "ITSMController", "anftsm": "ANFTSMController"}
PLANT_FMU = "TwoLinkArm"


def _slave_class(name: str):
    package, _ = FMUS[name]
    module = importlib.import_module(f"{package}.{name}")
    return module, getattr(module, name)


def documentation(name: str) -> str:
    """The HTML page of one FMU: its purpose, equations and variable table."""
    module, cls = _slave_class(name)
    _, equation_modules = FMUS[name]
    slave = cls(instance_name="documentation")
    semantics = [module.__doc__]
    if name != PLANT_FMU:
        semantics.append(importlib.import_module("fmu_glue.controller").__doc__)
    rows = []
    for var in slave.vars.values():
        unit = slave._units.get(var.value_reference, "")
        start = slave.values[var.name] if var.causality.name in ("parameter", "input") else ""
        rows.append(
            "<tr>" + "".join(f"<td>{html.escape(str(c))}</td>" for c in (var.name, var.causality.name, unit, start, var.description)) + "</tr>"
        )
    pre = "".join(f"<pre>{html.escape(text.strip())}</pre>" for text in semantics + [m.__doc__ for m in equation_modules])
    return (
        f"<!DOCTYPE html><html><head><meta charset='utf-8'><title>{name}</title></head><body>"
        f"<h1>{name}</h1><p>{html.escape(cls.description)}</p><h2>Semantics and equations</h2>{pre}"
        "<h2>Variables</h2><table border='1'><tr><th>name</th><th>causality</th><th>unit</th><th>start</th>"
        f"<th>description</th></tr>{''.join(rows)}</table></body></html>\n"
    )


def build_fmu(name: str, out_dir: Path) -> Path:
    from pythonfmu.builder import FmuBuilder

    package, _ = FMUS[name]
    script = _ROOT / package / f"{name}.py"
    with tempfile.TemporaryDirectory(prefix="cosim-doc-") as doc:
        Path(doc, "index.html").write_text(documentation(name), encoding="utf-8")
        path = FmuBuilder.build_FMU(
            script,
            dest=out_dir / f"{name}.fmu",
            project_files=[Path(fmu_src.__file__).parent, Path(fmu_glue.__file__).parent],
            documentation_folder=doc,
            canGetAndSetFMUstate=True,
        )
    return Path(path)


def build_all(out_dir: str | Path = "dist", names=tuple(FMUS)) -> list[Path]:
    """Build the named FMUs (default: all four) into ``out_dir``."""
    out_dir = Path(out_dir)
    try:
        out_dir.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise UsageError(f"cannot create the output folder {str(out_dir)!r}: {exc.strerror}") from None
    if str(_ROOT) not in sys.path:
        sys.path.insert(0, str(_ROOT))
    return [build_fmu(name, out_dir) for name in names]
