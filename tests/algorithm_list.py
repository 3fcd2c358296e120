"""The master's algorithms as docs/cli.md lists them, made from the registry
(cosim.master.algorithms.registry): ``python tests/algorithm_list.py --write`` rewrites the list
there; tests/test_algorithms.py fails while the page differs."""
from __future__ import annotations

import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
PAGE = ROOT / "docs" / "cli.md"
BEGIN, END = "<!-- algorithms: python tests/algorithm_list.py --write -->", "<!-- end of the algorithms -->"


def markdown() -> str:
    from cosim.master.algorithms import DEFAULT, registry
    from cosim.master.plugins import described, options

    lines = ["| `--algorithm` | options | what it does |", "|---|---|---|"]
    for name, factory in registry().items():
        default = " (the default)" if name == DEFAULT else ""
        lines.append(f"| `{name}`{default} | {', '.join(f'`{o}`' for o in options(factory)) or 'none'} | "
                     f"{described(factory).replace('``', '`')} |")
    return "\n".join(lines)


def page_section() -> str:
    text = PAGE.read_text()
    return text[text.index(BEGIN) + len(BEGIN):text.index(END)].strip()


if __name__ == "__main__":
    sys.path.insert(0, str(ROOT))
    if sys.argv[1:] == ["--write"]:
        text = PAGE.read_text()
        PAGE.write_text(text[:text.index(BEGIN) + len(BEGIN)] + "\n" + markdown() + "\n" + text[text.index(END):])
    else:
        print(markdown())
