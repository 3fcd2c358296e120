"""Which test files test which module: a test file tests a module it imports (from anywhere in
it), one it is named after (test_ and the module's name), and the command whose name it runs
(``"cosim", "run"`` in a subprocess's command line, ``cosim("run", ...)`` with conftest's fixture,
or a file test_cli_run.py: cosim/commands/run.py, with cosim/cli.py).  Printed as the table of docs/testing.md's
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
    """Every module of the project's packages, dotted (packages' __init__ left out)."""
    found = []
    for package in PACKAGES:
        for path in sorted((ROOT / package).rglob("*.py")):
            if path.stem != "__init__":
                found.append(".".join(path.relative_to(ROOT).with_suffix("").parts))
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
        commands = set(re.findall(r'"cosim",\s*"([a-z][a-z-]*)"', text)) | set(re.findall(r'\bcosim\(\s*"([a-z][a-z-]*)"', text))
        if named.startswith("cli_"):
            commands.add(named.removeprefix("cli_"))
        for command in commands:
            for module in (f"cosim.commands.{command.replace('-', '_')}", "cosim.cli", "cosim.__main__"):
                if module in known:
                    table[module].add(test.name)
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
