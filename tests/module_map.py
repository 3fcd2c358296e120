"""Which test files test which module: a test file tests a module it imports (from anywhere in
it), one it is named after (test_ and the module's name), and the command whose name it runs
(``"cosim", "run"`` in a subprocess's command line, ``cosim("run", ...)`` with conftest's fixture,
or a file test_cli_run.py: cosim/commands/run.py, with cosim/cli.py), and a module whose source
file it names (cosim/supervise.py: the test of what the module does, through the command line
or the FMUs, says where it lives).  A C source (the FMUs'
libraries, the master's loop; the third-party headers left out) is tested by a test file that
names it or a source that includes it (python_host.inc, say, by one that names fmi2_front.c).  Printed as the table of docs/testing.md's
"Module to tests" (``python tests/module_map.py --write`` rewrites it there; tests/test_module_map.py
fails while the page differs).  Many tests reach more modules than they import, through the
command line or the master: the map names where to start reading, not all that runs."""
from __future__ import annotations

import ast
import re
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
PACKAGES = ("cosim", "fmu_src", "fmu_glue")
PAGE = ROOT / "docs" / "testing.md"
BEGIN, END = "<!-- module map: python tests/module_map.py --write -->", "<!-- end of the module map -->"


def modules() -> list[str]:
    """Every module of the project's packages, dotted; a package's __init__ when it defines a
    function or a class (cosim.master.algorithms: the registry), not when it only says what is
    there."""
    found = []
    for package in PACKAGES:
        for path in sorted((ROOT / package).rglob("*.py")):
            parts = path.relative_to(ROOT).with_suffix("").parts
            if path.stem != "__init__":
                found.append(".".join(parts))
            elif any(isinstance(node, (ast.FunctionDef, ast.ClassDef)) for node in ast.parse(path.read_text()).body):
                found.append(".".join(parts[:-1]))
    return found


C_SUFFIXES = (".c", ".inc", ".h")


def c_sources() -> list[Path]:
    """Every C source of the project's packages, but the third-party headers."""
    return sorted(p for package in PACKAGES for p in (ROOT / package).rglob("*")
                  if p.suffix in C_SUFFIXES and "third_party" not in p.parts)


def includers(sources: list[Path]) -> dict[str, set[str]]:
    """{file name: the names of the sources that include it, itself among them, transitively}."""
    included = {p.name: set(re.findall(r'#include "([^"]+)"', p.read_text())) for p in sources}
    found = {name: {name} for name in included}
    changed = True
    while changed:
        changed = False
        for name, inside in included.items():
            for child in inside:
                if child in found and not found[name] <= found[child]:
                    found[child] |= found[name]
                    changed = True
    return found


def imported(path: Path, known: set[str]) -> set[str]:
    """The project's modules ``path`` imports: ``from a.b import c`` counts a.b.c when it is a module, else a.b."""
    found = set()
    for node in ast.walk(ast.parse(path.read_text())):
        if isinstance(node, ast.Import):
            found.update(alias.name for alias in node.names)
        elif isinstance(node, ast.ImportFrom) and node.module and not node.level:
            found.update(f"{node.module}.{alias.name}" if f"{node.module}.{alias.name}" in known else node.module for alias in node.names)
    return {m for m in found if m in known}


def module_map() -> dict[str, list[str]]:
    known = set(modules())
    tests = sorted((ROOT / "tests").glob("test_*.py"))
    table = {m: set() for m in sorted(known)}
    for test in tests:
        for module in imported(test, known):
            table[module].add(test.name)
        named = test.stem.removeprefix("test_")
        for module in known:
            if module.rsplit(".", 1)[-1] == named:
                table[module].add(test.name)
        text = test.read_text()
        for module in known:
            if f"{module.replace('.', '/')}.py" in text:
                table[module].add(test.name)
        commands = set(re.findall(r'"cosim",\s*"([a-z][a-z-]*)"', text)) | set(re.findall(r'\bcosim\(\s*"([a-z][a-z-]*)"', text))
        if named.startswith("cli_"):
            commands.add(named.removeprefix("cli_"))
        for command in commands:
            for module in (f"cosim.commands.{command.replace('-', '_')}", "cosim.cli", "cosim.__main__"):
                if module in known:
                    table[module].add(test.name)
    sources = c_sources()
    through = includers(sources)
    texts = {test.name: test.read_text() for test in tests}
    for source in sources:
        key = source.relative_to(ROOT).as_posix()
        table[key] = {name for name, text in texts.items() if any(f in text for f in through[source.name])}
    return {m: sorted(t) for m, t in table.items()}


def markdown() -> str:
    lines = ["| module | test files |", "|---|---|"]
    for module, tests in module_map().items():
        lines.append(f"| `{module}` | {', '.join(f'`{t}`' for t in tests) or 'none: reached through the command line or the master'} |")
    return "\n".join(lines)


def page_section() -> str:
    text = PAGE.read_text()
    return text[text.index(BEGIN) + len(BEGIN):text.index(END)].strip()


if __name__ == "__main__":
    if sys.argv[1:] == ["--write"]:
        text = PAGE.read_text()
        PAGE.write_text(text[:text.index(BEGIN) + len(BEGIN)] + "\n" + markdown() + "\n" + text[text.index(END):])
    else:
        print(markdown())
