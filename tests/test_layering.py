"""The master library knows only FMI and SSP: no module of cosim.master imports the paper's models,
their FMU glue, the paper's application, the toolchain or the command line, neither by reading
its imports nor by what importing it loads."""
import ast
import subprocess
import sys
from pathlib import Path

import pytest

MASTER = Path(__file__).resolve().parents[1] / "cosim" / "master"
FORBIDDEN = ("fmu_src", "fmu_glue", "plant_fmu", "controller_fmu", "pythonfmu", "cosim.paper", "cosim.toolchain", "cosim.cli",
             "cosim.supervise")


def _package(path: Path) -> str:
    """The package a module of the library belongs to: cosim.master, or one of its subpackages."""
    return ".".join(("cosim", "master", *path.parent.relative_to(MASTER).parts))


def _name(path: Path) -> str:
    return _package(path) if path.stem == "__init__" else f"{_package(path)}.{path.stem}"


def imports(path: Path) -> set[str]:
    """Every module ``path`` imports, relative imports resolved, wherever the import stands."""
    package = _package(path)
    found = set()
    for node in ast.walk(ast.parse(path.read_text())):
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


@pytest.mark.parametrize("path", sorted(MASTER.rglob("*.py")), ids=lambda p: str(p.relative_to(MASTER)))
def test_no_master_module_imports_the_application(path):
    bad = sorted(m for m in imports(path) if m.startswith(FORBIDDEN))
    assert bad == [], f"{path.name} imports {bad}"


@pytest.mark.slow  # starts a process of its own
def test_importing_the_whole_library_loads_nothing_of_the_application():
    modules = [_name(p) for p in sorted(MASTER.rglob("*.py"))]
    code = ("import importlib, sys\n"
            f"for m in {modules!r}: importlib.import_module(m)\n"
            f"print(sorted(m for m in sys.modules if m.startswith({FORBIDDEN!r})))")
    done = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True)
    assert done.returncode == 0, done.stderr
    assert done.stdout.strip() == "[]"
