"""FMI 3.0 test FMUs that are not ours: Types3 (tests/native/types3.c, a C FMU with a variable of
every type a fixed-step master transfers, an array and Binary among them) and Mirror3 (a
PythonFMU3 slave, tests/slaves3/Mirror3.py, run by PythonFMU3's own binary)."""
from __future__ import annotations

import os
import re
import shlex
import shutil
import subprocess
import uuid
import zipfile
from pathlib import Path

from cosim.toolchain.shim import _fmi_headers

HERE = Path(__file__).parent
TYPES = ("Float32", "Float64", "Int8", "UInt8", "Int16", "UInt16", "Int32", "UInt32", "Int64", "UInt64", "Boolean", "String",
         "Binary")
VECTOR_IN, VECTOR_OUT, DISCARD_AT, ERROR_AT, EARLY_AT, TERMINATE_AT, BINARY_ERROR_AT = 100, 101, 103, 104, 105, 106, 107
_TYPEDEF = re.compile(r"typedef\s+([\w\s\*]+?)\s*\b(fmi3\w+)TYPE\s*\(([^;]*?)\)\s*;", re.S)


def fmi3_stubs(defined: set[str]) -> str:
    """C definitions of every FMI 3.0 function not in ``defined``, each returning an error (a
    host loads them all, FMPy included)."""
    header = (_fmi_headers() / "fmi3FunctionTypes.h").read_text()
    out = ['#include "fmi3Functions.h"\n#include <stddef.h>\n']
    for returns, name, parameters in _TYPEDEF.findall(header):
        if name in defined:
            continue
        returns = " ".join(returns.split())
        body = {"fmi3Status": "return fmi3Error;", "fmi3Instance": "return NULL;", "void": "", "const char*": 'return "";'}[returns]
        out.append(f"{returns} {name}({' '.join(parameters.split())}) {{ {body} }}\n")
    return "".join(out)


def _compile(source: Path, library: Path) -> None:
    compiler = shlex.split(os.environ.get("CC", "cc"))
    assert shutil.which(compiler[0]), "a C compiler is needed (set CC)"
    work = library.parent
    include = ["-I", str(_fmi_headers())]
    obj = work / f"{source.stem}.o"
    subprocess.run([*compiler, "-c", "-fPIC", "-O2", "-Wall", "-Werror", *include, str(source), "-o", str(obj)], check=True)
    symbols = subprocess.run(["nm", "--defined-only", str(obj)], capture_output=True, text=True, check=True).stdout
    defined = {line.split()[-1] for line in symbols.splitlines() if line.split()[-1].startswith("fmi3")}
    stubs = work / "stubs.c"
    stubs.write_text(fmi3_stubs(defined))
    subprocess.run([*compiler, "-shared", "-fPIC", "-O2", "-w", *include, str(obj), str(stubs), "-o", str(library), "-lm"], check=True)


def _start(kind: str) -> str:
    return {"Float32": "0", "Float64": "0", "Boolean": "false"}.get(kind, "0")


def types3_description(token: str) -> str:
    variables = ['<Float64 name="time" valueReference="0" causality="independent" variability="continuous" description="time"/>']
    outputs = []
    for i, kind in enumerate(TYPES):
        variability = "continuous" if kind.startswith("Float") else "discrete"
        for k, causality in enumerate(("input", "output")):
            vr = 1 + 2 * i + k
            initial = ' initial="exact"' if causality == "output" else ""
            name = f'{kind}_{"in" if k == 0 else "out"}'
            what = f'description="{kind} {causality}"'
            if kind == "String":
                variables.append(f'<String name="{name}" valueReference="{vr}" causality="{causality}" variability="discrete"{initial} '
                                 f'{what}><Start value=""/></String>')
            elif kind == "Binary":
                variables.append(f'<Binary name="{name}" valueReference="{vr}" causality="{causality}" variability="discrete"{initial} '
                                 f'{what}><Start value=""/></Binary>')
            else:
                variables.append(f'<{kind} name="{name}" valueReference="{vr}" causality="{causality}" variability="{variability}"'
                                 f'{initial} start="{_start(kind)}" {what}/>')
            if causality == "output":
                outputs.append(vr)
    variables.append(f'<Float64 name="vector_in" valueReference="{VECTOR_IN}" causality="input" variability="continuous" start="0 0 0" '
                     'description="an array input"><Dimension start="3"/></Float64>')
    variables.append(f'<Float64 name="vector_out" valueReference="{VECTOR_OUT}" causality="output" variability="continuous" '
                     'initial="exact" start="0 0 0" description="twice vector_in, a step later"><Dimension start="3"/></Float64>')
    for name, vr, text in (("discard_at", DISCARD_AT, "from this time on (if >= 0) fmi3DoStep discards and asks to terminate"),
                           ("error_at", ERROR_AT, "from this time on (if >= 0) fmi3DoStep returns fmi3Error"),
                           ("early_at", EARLY_AT, "from this time on (if >= 0) fmi3DoStep returns early, never allowed"),
                           ("terminate_at", TERMINATE_AT, "at this time (if >= 0) fmi3DoStep stops and asks to terminate, fmi3OK"),
                           ("binary_error_at", BINARY_ERROR_AT, "from this time on (if >= 0) fmi3GetBinary and fmi3SetBinary return fmi3Error")):
        variables.append(f'<Float64 name="{name}" valueReference="{vr}" causality="parameter" variability="fixed" start="-1" '
                         f'description="{text}"/>')
    outputs.append(VECTOR_OUT)
    structure = "".join(f'<Output valueReference="{vr}" dependencies=""/>' for vr in outputs)
    return ('<?xml version="1.0" encoding="UTF-8"?>\n'
            f'<fmiModelDescription fmiVersion="3.0" modelName="Types3" instantiationToken="{token}" '
            'description="every FMI 3.0 type a fixed-step master transfers, delayed by one step" variableNamingConvention="structured">'
            '<CoSimulation modelIdentifier="Types3" canHandleVariableCommunicationStepSize="true"/>'
            '<DefaultExperiment startTime="0" stopTime="1" stepSize="0.1"/>'
            f'<ModelVariables>{"".join(variables)}</ModelVariables><ModelStructure>{structure}</ModelStructure>'
            '</fmiModelDescription>\n')


def build_types3(folder: Path) -> Path:
    """Types3.fmu compiled into ``folder``."""
    folder.mkdir(parents=True, exist_ok=True)
    library = folder / "Types3.so"
    _compile(HERE / "native" / "types3.c", library)
    fmu = folder / "Types3.fmu"
    with zipfile.ZipFile(fmu, "w", zipfile.ZIP_DEFLATED) as z:
        z.writestr("modelDescription.xml", types3_description("{" + str(uuid.uuid4()) + "}"))
        z.write(library, "binaries/x86_64-linux/Types3.so")
    return fmu


def build_mirror3(folder: Path) -> Path:
    """Mirror3.fmu built by PythonFMU3's builder (with PythonFMU3's own binary) into ``folder``."""
    from pythonfmu3.builder import FmuBuilder

    folder.mkdir(parents=True, exist_ok=True)
    return Path(FmuBuilder.build_FMU(HERE / "slaves3" / "Mirror3.py", dest=folder))
