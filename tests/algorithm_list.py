"""The master's registries as the documentation lists them: the algorithms in docs/cli.md
(cosim.master.algorithms.registry) and the model exchange solvers in docs/model-exchange.md
(cosim.master.solvers.registry), each table made from its registry.  ``python
tests/algorithm_list.py --write`` rewrites both; tests/test_algorithms.py and
tests/test_model_exchange.py fail while a page differs."""
from __future__ import annotations

import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
TABLES = {  # which: (page, the option that names one, its registry's module)
    "algorithms": (ROOT / "docs" / "cli.md", "--algorithm", "cosim.master.algorithms"),
    "solvers": (ROOT / "docs" / "model-exchange.md", "--solver", "cosim.master.solvers"),
}


def markers(which: str) -> tuple[str, str]:
    return f"<!-- {which}: python tests/algorithm_list.py --write -->", f"<!-- end of the {which} -->"


def markdown(which: str = "algorithms") -> str:
    import importlib

    from cosim.master.plugins import described, options

    _, option, module = TABLES[which]
    registry = importlib.import_module(module)
    lines = [f"| `{option}` | options | what it does |", "|---|---|---|"]
    for name, factory in registry.registry().items():
        default = " (the default)" if name == registry.DEFAULT else ""
        lines.append(f"| `{name}`{default} | {', '.join(f'`{o}`' for o in options(factory)) or 'none'} | "
                     f"{described(factory).replace('``', '`')} |")
    return "\n".join(lines)


def page_section(which: str = "algorithms") -> str:
    begin, end = markers(which)
    text = TABLES[which][0].read_text()
    return text[text.index(begin) + len(begin):text.index(end)].strip()


if __name__ == "__main__":
    sys.path.insert(0, str(ROOT))
    for which, (page, _, _) in TABLES.items():
        if sys.argv[1:] == ["--write"]:
            begin, end = markers(which)
            text = page.read_text()
            page.write_text(text[:text.index(begin) + len(begin)] + "\n" + markdown(which) + "\n" + text[text.index(end):])
        else:
            print(markdown(which))
