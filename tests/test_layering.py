"""The packages form one order (LAYERS below): every module imports only its own layer and those
below it.  And the master library knows only FMI and SSP: no module of cosim.master imports the
paper's models, their FMU glue, the paper's application, the toolchain or the command line,
neither by reading its imports nor by what importing it loads."""
import ast
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
MASTER = ROOT / "cosim" / "master"
FORBIDDEN = ("fmu_src", "fmu_glue", "plant_fmu", "controller_fmu", "pythonfmu", "cosim.paper", "cosim.toolchain", "cosim.cli",
             "cosim.supervise")


def imports(path: Path, tree: ast.AST | None = None) -> set[str]:
    """Every module ``path`` imports (or its ``tree``), relative imports resolved, wherever the
    import stands (and ``package.name`` for each name imported from a package, which may be a
    module of it)."""
    package = _module_of(path) if path.stem == "__init__" else _module_of(path).rpartition(".")[0]
    found = set()
    for node in ast.walk(tree or ast.parse(path.read_text())):
        if isinstance(node, ast.Import):
            found.update(alias.name for alias in node.names)
        elif isinstance(node, ast.ImportFrom):
            if node.level:
                base = package.rsplit(".", node.level - 1)[0] if node.level > 1 else package
                module = f"{base}.{node.module}" if node.module else base
            else:
                module = node.module
            found.add(module)
            found.update(f"{module}.{alias.name}" for alias in node.names)
    return found


def _module_of(path: Path) -> str:
    parts = path.relative_to(ROOT).with_suffix("").parts
    return ".".join(parts[:-1] if parts[-1] == "__init__" else parts)


@pytest.mark.parametrize("path", sorted(MASTER.rglob("*.py")), ids=lambda p: str(p.relative_to(MASTER)))
def test_no_master_module_imports_the_application(path):
    bad = sorted(m for m in imports(path) if m.startswith(FORBIDDEN))
    assert bad == [], f"{path.name} imports {bad}"


@pytest.mark.slow  # starts a process of its own
def test_importing_the_whole_library_loads_nothing_of_the_application():
    modules = [_module_of(p) for p in sorted(MASTER.rglob("*.py"))]
    code = ("import importlib, sys\n"
            f"for m in {modules!r}: importlib.import_module(m)\n"
            f"print(sorted(m for m in sys.modules if m.startswith({FORBIDDEN!r})))")
    done = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True)
    assert done.returncode == 0, done.stderr
    assert done.stdout.strip() == "[]"


LAYERS = (  # lowest first: a module may import its own layer and those below, never one above
    ("fmu_src",),                        # the mathematics
    ("fmu_glue",),                       # the FMI glue of the slaves
    ("plant_fmu", "controller_fmu"),     # the slave scripts
    ("cosim.master",),                   # the co-simulation library: FMI and SSP only (and apart from the three above: see above)
    ("cosim.runtime",),                  # what an FMU carries and runs: its libraries' C, the Python beside the model
    ("cosim.studies",),                    # studies of any system on the master: points, distribution, metrics, tables
    ("cosim.toolchain",),                # what builds our FMUs, and their catalog
    ("cosim.paper",),                    # the paper's application: its system, analysis, figures, studies
    ("cosim.supervise", "cosim.commands"),  # the command line's subcommands and their supervision
    ("cosim.cli", "cosim.__main__", "cosim"),  # the process, and the package's front
)


def _layer(module: str) -> int | None:
    best = None
    for index, prefixes in enumerate(LAYERS):
        for prefix in prefixes:
            if module == prefix or module.startswith(prefix + "."):
                if best is None or len(prefix) > len(best[1]):
                    best = (index, prefix)
    return None if best is None else best[0]


SOURCES = sorted(p for top in ("fmu_src", "fmu_glue", "plant_fmu", "controller_fmu", "cosim") for p in (ROOT / top).rglob("*.py"))


@pytest.mark.parametrize("path", SOURCES, ids=lambda p: str(p.relative_to(ROOT)))
def test_every_module_imports_only_its_own_layer_and_those_below(path):
    own = _layer(_module_of(path))
    assert own is not None, f"{path} belongs to no layer"
    above = sorted(m for m in imports(path) if (_layer(m) or 0) > own)
    assert above == [], f"{_module_of(path)} (layer {LAYERS[own]}) imports from above: {above}"


def _runtime_imports(path: Path) -> set[str]:
    """The modules of cosim ``path`` imports when it runs (not those under ``if TYPE_CHECKING:``)."""
    tree = ast.parse(path.read_text())
    for node in ast.walk(tree):
        if isinstance(node, ast.If) and getattr(node.test, "id", None) == "TYPE_CHECKING":
            node.body = [ast.Pass()]
    return {m for m in imports(path, tree) if m.startswith("cosim")}


def test_no_circle_among_the_modules_of_the_house():
    """No module of cosim reaches itself again through the imports made at run time (modules, not
    packages: a package's __init__ that gathers its modules' names is imported by each of them)."""
    modules = {_module_of(p): p for p in (ROOT / "cosim").rglob("*.py") if p.stem != "__init__"}
    graph = {m: {i for i in _runtime_imports(p) if i in modules and i != m} for m, p in modules.items()}
    for start in graph:
        seen, todo = set(), list(graph[start])
        while todo:
            m = todo.pop()
            assert m != start, f"{start} imports itself again through {sorted(seen)}"
            if m not in seen:
                seen.add(m)
                todo.extend(graph[m])


def test_the_loops_touch_nothing_private_of_the_master():
    """The loops work on a Run (cosim/master/run.py) and touch no private attribute of anything:
    the master hands them its state, they never reach into it (nor call back into execution.py)."""
    for name in ("loops.py", "run.py"):
        tree = ast.parse((MASTER / name).read_text())
        private = sorted({node.attr for node in ast.walk(tree) if isinstance(node, ast.Attribute)
                          and node.attr.startswith("_") and not node.attr.startswith("__")})
        assert private == [], f"{name} touches {private}"
    assert "cosim.master.execution" not in _runtime_imports(MASTER / "loops.py")
    assert not {"cosim.master.execution", "cosim.master.loops"} & _runtime_imports(MASTER / "run.py")


@pytest.mark.parametrize("path", sorted((ROOT / "cosim" / "runtime").glob("*.py")), ids=lambda p: p.name)
def test_what_an_fmu_carries_imports_nothing_of_the_project(path):
    """cosim/runtime/ runs inside the FMUs, where the project is not installed: its Python imports
    none of the project's packages (the FMUs carry the files alone)."""
    ours = ("cosim", "fmu_src", "fmu_glue", "plant_fmu", "controller_fmu")
    assert sorted(m for m in imports(path) if m.split(".")[0] in ours) == []
