"""Anyone's Python model as an FMU (`cosim build-fmu`): a script holding a pythonfmu ``Fmi2Slave``
subclass (pythonfmu's own base, unchanged), and the files it needs beside it (its helper modules
and packages, the data it reads from its resources folder), built by pythonfmu's builder and then
given what our FMUs have: our libraries in place of pythonfmu's (a Python brought into a native
host with nothing set, any CPython 3.10+ or the one a self-contained FMU carries, one
interpreter for every FMU of the process, FMI 2.0 or 3.0 from the one slave), and the model's own
modules under names of its own, so that two users' FMUs with a module ``model.py`` each run
their own in one process."""
from __future__ import annotations

import ast
import functools
import re
import tempfile
import zipfile
from pathlib import Path

from ..master.errors import UsageError
from .build import _finish, targets
from .exchange import METHODS


def module_names(files: list[Path]) -> tuple[str, ...]:
    """The top-level modules and packages among ``files``: a .py file's stem, a folder holding an
    __init__.py; anything else is data, carried in the resources folder as it is."""
    names = []
    for file in files:
        if file.is_file() and file.suffix == ".py":
            names.append(file.stem)
        elif file.is_dir() and (file / "__init__.py").is_file():
            names.append(file.name)
    return tuple(names)


def _checked(script: Path, files: list[Path]) -> None:
    if not script.is_file():
        raise UsageError(f"model script {str(script)!r} does not exist")
    if script.suffix != ".py":
        raise UsageError(f"model script {str(script)!r} must be a Python file (.py)")
    for file in files:
        if not file.exists():
            raise UsageError(f"file {str(file)!r} does not exist (the files after the script go into the FMU's resources)")
        if file.resolve() == script.resolve():
            raise UsageError(f"file {str(file)!r} is the model script itself: name only the files it needs")
    for name in module_names(files):
        if name in ("pythonfmu", "pythonfmu3", script.stem):
            raise UsageError(f"module {name!r} of the files given has the name of {'the script' if name == script.stem else name}: "
                             "rename it")


def base_package(script: Path) -> str:
    """The package the model's base class comes from: ``pythonfmu3`` for a script that imports
    PythonFMU3 (its ``Fmi3Slave``), else ``pythonfmu`` (its ``Fmi2Slave``)."""
    for node in ast.walk(ast.parse(script.read_text(), str(script))):
        names = [node.module] if isinstance(node, ast.ImportFrom) and not node.level else \
            [alias.name for alias in node.names] if isinstance(node, ast.Import) else []
        if any((name or "").split(".")[0] == "pythonfmu3" for name in names):
            return "pythonfmu3"
    return "pythonfmu"


FMI3_TYPES = ("Float64", "Int32", "Boolean", "String")  # what the FMI 3.0 front serves (fmi3_front.c)


def served_fmi3_variables(description: bytes, script: Path) -> None:
    """A UsageError naming what of a PythonFMU3 model's description the FMI 3.0 library cannot
    serve: Model Exchange alone (it serves co-simulation: a model of both is built as a
    co-simulation one, ``co_simulation_only``), or the first variable of another type than
    FMI3_TYPES, or an array."""
    import xml.etree.ElementTree as ET

    root = ET.fromstring(description)
    if root.find("CoSimulation") is None:
        raise UsageError(f"{str(script)!r}: the model is a Model Exchange one only (PythonFMU3's ModelExchange), and our FMI 3.0 "
                         "library serves co-simulation: derive it from CoSimulation too")
    for variable in root.find("ModelVariables"):
        arrayed = variable.find("Dimension") is not None
        if variable.tag not in FMI3_TYPES or arrayed:
            what = "an array" if arrayed else f"of type {variable.tag}"
            raise UsageError(f"{str(script)!r}: variable {variable.get('name')!r} is {what}: our FMI 3.0 library serves scalar "
                             f"{', '.join(FMI3_TYPES[:-1])} and {FMI3_TYPES[-1]} variables only")


BUILDER = r"""
import importlib, json, sys
given = json.loads(sys.argv[1])
FmuBuilder = importlib.import_module(given["package"] + ".builder").FmuBuilder
base = getattr(importlib.import_module(given["package"]), given["base"])
declared = {}
described = base.to_xml


def to_xml(self, *args, **kwargs):  # the model as the builder instantiated it: its class's attribute, or its own
    declared["value"] = getattr(self, "output_dependencies", None)
    declared["exchange"] = {"continuous_states": getattr(self, "continuous_states", None),
                            "event_indicators": getattr(self, "event_indicators", 0),
                            "methods": [m for m in given["methods"] if callable(getattr(self, m, None))]}
    return described(self, *args, **kwargs)


base.to_xml = to_xml
sys.path[:0] = given["folders"]  # where the modules it is given lie, for pythonfmu's first import of the script (#169)
sys.path.extend(given["paths"])  # the model's requirements, installed for the build
try:
    path = str(FmuBuilder.build_FMU(given["script"], dest=given["dest"], project_files=given["files"], **given["options"]))
except Exception as exc:
    print(f"{type(exc).__name__}: {exc}", file=sys.stderr)
    sys.exit(1)
carried = {}
for key in ("value", "exchange"):
    try:
        carried[key] = json.loads(json.dumps(declared.get(key), default=lambda o: sorted(o) if isinstance(o, (set, frozenset)) else repr(o)))
    except (TypeError, ValueError):  # keys JSON cannot carry
        carried[key] = repr(declared.get(key))
print(json.dumps({"path": path, "declared": carried["value"], "exchange": carried["exchange"]}))
"""
BASES = {"pythonfmu": "Fmi2Slave", "pythonfmu3": "Fmi3SlaveBase"}  # where each package's to_xml is defined


def _pythonfmu_build(script: Path, out_dir: Path, files: list[Path], options: dict, paths: tuple[Path, ...] = (),
                     package: str = "pythonfmu") -> tuple[Path, object, object]:
    """pythonfmu's (or ``package``'s) archive of the model, made by its builder in a process of
    its own, the model's output_dependencies as the builder's instance of it has them (None
    when it has none; structure.py checks them) and what it declares of a model exchange
    interface (exchange.py checks it): the builder imports the script and its modules
    to read the model, and two models with a module of one name, built one after the other in one
    process, would otherwise meet in sys.modules (and leave their folders on this process's
    sys.path)."""
    import importlib.util
    import json
    import subprocess
    import sys

    modules = module_names(files)
    if importlib.util.find_spec(package) is None:
        raise UsageError(f"{str(script)!r} is a {package} model, and {package} is not installed here, which builds its description: "
                         f"pip install {package}")
    given = {"script": str(script.resolve()), "dest": str(out_dir.resolve()), "files": [str(f.resolve()) for f in files],
             "options": options, "paths": [str(p) for p in paths], "package": package, "base": BASES[package], "methods": list(METHODS),
             "folders": list(dict.fromkeys(str(f.resolve().parent) for f in files if f.name in {f"{m}.py" for m in modules} | set(modules)))}
    done = subprocess.run([sys.executable, "-c", BUILDER, json.dumps(given)], capture_output=True, text=True, cwd=script.parent)
    if done.returncode != 0:
        said = (done.stderr.strip().splitlines() or [f"its builder ended with {done.returncode}"])[-1]
        raise UsageError(f"{package} cannot build {str(script)!r}: {said}")
    built = json.loads(done.stdout.strip().splitlines()[-1])
    return Path(built["path"]), built["declared"], built["exchange"]


def with_log_categories(description: bytes) -> bytes:
    """The modelDescription.xml with the categories Python's logging records come in (the level
    names, fmi_logging.CATEGORIES) among its LogCategories, after pythonfmu's own."""
    import xml.etree.ElementTree as ET

    from ..runtime.fmi_logging import CATEGORIES

    root = ET.fromstring(description)
    categories = root.find("LogCategories")
    if categories is None:
        categories = ET.Element("LogCategories")
        categories.text, categories.tail = "\n\t\t", "\n\t"
        place = next((i for i, child in enumerate(root) if child.tag not in ("CoSimulation", "ModelExchange", "UnitDefinitions",
                                                                              "TypeDefinitions")), len(root))
        root.insert(place, categories)
    have = {c.get("name") for c in categories}
    for name, text in CATEGORIES.items():
        if name not in have:
            ET.SubElement(categories, "Category", name=name, description=text).tail = "\n\t\t"
    return ET.tostring(root, encoding="UTF-8", xml_declaration=True)


def co_simulation_only(description: bytes) -> bytes:
    """The description without a ModelExchange element, which our libraries do not serve (a
    PythonFMU3 model of both interfaces)."""
    import xml.etree.ElementTree as ET

    root = ET.fromstring(description)
    exchange = root.find("ModelExchange")
    if exchange is None:
        return description
    root.remove(exchange)
    return ET.tostring(root, encoding="UTF-8", xml_declaration=True)


def described(description: bytes, declared=None, where: str = "the model", exchange=None) -> bytes:
    """pythonfmu's modelDescription.xml as a user's FMU has it: InitialUnknowns completed, a
    model exchange interface where the model declares one (``exchange``: exchange.py; else
    co-simulation only), the dependencies the model ``declared`` (structure.py), and the logging
    categories."""
    from .exchange import with_model_exchange
    from .structure import with_dependencies, with_initial_unknowns

    made = with_model_exchange(with_initial_unknowns(co_simulation_only(description)), exchange, where)
    return with_log_categories(with_dependencies(made, declared, where))


def build_user_fmu(script: str | Path, files: list[str | Path] = (), out_dir: str | Path = ".", fmi_version: int = 2,
                   self_contained: bool = False, requirements: str | Path | None = None, site_packages: bool = False,
                   arch: str | None = None, target_python: str | None = None, **options) -> Path:
    """Build the pythonfmu ``Fmi2Slave`` subclass of ``script``, with ``files`` in its resources
    folder, into ``out_dir`` as an FMI ``fmi_version`` co-simulation FMU on our libraries (its
    file named after the model); ``self_contained``: it carries the Python it runs in;
    ``requirements``: a pip requirements file whose packages it carries (compiled ones only when
    self-contained, for the Pythons it carries);
    ``site_packages``: it takes this machine's site-packages where it runs here (requirements.py);
    ``arch``, ``target_python``: the Linux machine it runs on and, self-contained, the CPython of
    that machine it carries (build.targets);
    ``options``: pythonfmu's FMI 2.0 model options (``canGetAndSetFMUstate=True``, ...)."""
    from .model_checks import check_do_step, check_imports, parsed, provided_modules, sources
    from .requirements import HERE, PATHS, SITE, sys_path_list, tag, vendored

    script, files = Path(script), [Path(f) for f in files]
    _checked(script, files)
    trees = {path: parsed(path) for path in sources(script, files)}
    check_do_step(trees[script], script)
    if fmi_version not in (2, 3):
        raise UsageError(f"FMI version {fmi_version!r} violates the rule: must be 2 or 3")
    if site_packages and self_contained:
        raise UsageError("--site-packages takes this machine's installed packages where the FMU runs, and a self-contained FMU "
                         "carries all it runs: choose one")
    package = base_package(script)
    if package == "pythonfmu3" and fmi_version != 3:
        raise UsageError(f"{str(script)!r} is a PythonFMU3 model (its Fmi3Slave): it builds as FMI 3.0 only (--fmi-version 3)")
    libraries = targets(fmi_version, self_contained, arch, target_python)
    with tempfile.TemporaryDirectory(prefix="cosim-requirements-") as site:
        carried = vendored(Path(requirements), Path(site), carried_pythons(libraries)) if requirements is not None else {}
        check_imports(trees, script, module_names(files), provided_modules(carried, SITE), self_contained, site_packages)
        listed = sys_path_list(carried, site_packages)
        if listed is not None:
            carried[PATHS] = listed
        return _built(script, files, Path(out_dir), libraries, carried, options, (Path(site, tag(*HERE)),), package)


def carried_pythons(libraries) -> tuple[tuple[int, str], ...]:
    """(minor, sysconfig platform) of each CPython a self-contained FMU of ``libraries`` carries
    (none for a default FMU)."""
    return tuple(lib.carried_python for lib in libraries) if libraries[0].self_contained else ()


def _built(script: Path, files: list[Path], out_dir: Path, libraries, carried: dict[str, bytes], options: dict,
           paths: tuple[Path, ...], package: str) -> Path:
    """build_user_fmu's FMU, once its requirements are installed (in ``paths``, for the builder of
    ``package``, pythonfmu's or PythonFMU3's, which imports the script) and read (``carried``: the
    entries they add)."""
    try:
        out_dir.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise UsageError(f"cannot create the output folder {str(out_dir)!r}: {exc.strerror}") from None
    path, declared, exchange = _pythonfmu_build(script, out_dir, files, options, paths, package)
    if package == "pythonfmu3":
        exchange = None  # its model exchange methods are PythonFMU3's own, which fmi2_face.py does not carry: co-simulation
    try:
        if package == "pythonfmu3":
            with zipfile.ZipFile(path) as archive:
                served_fmi3_variables(archive.read("modelDescription.xml"), script)
        if carried:
            with zipfile.ZipFile(path, "a", zipfile.ZIP_DEFLATED) as archive:
                for name, data in carried.items():
                    archive.writestr(name, data)
        with zipfile.ZipFile(path) as archive:
            identifier = re.search(rb'modelIdentifier="([^"]+)"', archive.read("modelDescription.xml")).group(1).decode()
        classes = {node.name for node in ast.parse(script.read_text()).body if isinstance(node, ast.ClassDef)}
        if identifier not in classes:
            raise UsageError(f"{str(script)!r}: the model is named {identifier!r} (its modelName), and no class of the script is: "
                             "the FMU instantiates the class named after its model, so leave modelName as the class's name")
        _finish(path, identifier, libraries, describe=functools.partial(described, declared=declared, where=repr(str(script)),
                                                                        exchange=exchange),
                importable=paths, builder="cosim build-fmu", bundled=(package, *module_names(files)), traced=())
    except BaseException:
        path.unlink(missing_ok=True)  # pythonfmu's (PythonFMU3's) archive is not the FMU asked for
        raise
    return path
