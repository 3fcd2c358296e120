"""The tables of our FMUs' variables in docs/fmus.md, written from the FMUs' own
modelDescription.xml (which fmu_src.fields drives), so the documentation says what the FMUs
declare.

    python -m cosim.toolchain.docs [docs/fmus.md]     # build the FMUs, rewrite the tables

The plant and the first controller are listed whole; the other controllers list the variables
that not all three controllers share.
"""
from __future__ import annotations

import sys
import tempfile
import zipfile
from pathlib import Path
from xml.etree import ElementTree

from .catalog import ALL

BEGIN = "<!-- variables: written by `python -m cosim.toolchain.docs` from the built FMUs; do not edit by hand -->"
END = "<!-- end of variables -->"
COLUMNS = ("variable", "causality", "unit", "start", "description")


def variables(fmu: str | Path) -> list[tuple[str, ...]]:
    """(name, causality, unit, start, description) of every variable in ``fmu``, in its order."""
    with zipfile.ZipFile(fmu) as z:
        root = ElementTree.fromstring(z.read("modelDescription.xml"))
    rows = []
    for node in root.iter("ScalarVariable"):
        kind = node[0]
        rows.append((node.get("name"), node.get("causality", "local"), kind.get("unit", ""), kind.get("start", ""),
                     node.get("description", "")))
    return rows


def _cell(text: str) -> str:
    return text.replace("|", "\\|")


def _table(rows) -> list[str]:
    lines = ["| " + " | ".join(COLUMNS) + " |", "|" + "---|" * len(COLUMNS)]
    for name, *rest in rows:
        lines.append("| " + " | ".join([f"`{name}`", *map(_cell, rest)]) + " |")
    return lines


def _group(name: str) -> str:
    """``q[1]`` -> ``q``, ``nominal.m1`` -> ``nominal.*``."""
    return name.split(".")[0] + ".*" if "." in name else name.split("[")[0]


def section(fmus: dict[str, Path]) -> str:
    """The page's text between BEGIN and END for ``fmus`` ({model name: path}, all four)."""
    plant, first, *others = ALL
    lines = []
    for name in (plant, first):
        lines += [f"**{name}.fmu**", "", *_table(variables(fmus[name])), ""]
    common = set(variables(fmus[first])).intersection(*(variables(fmus[name]) for name in others))
    for name in others:
        rows = variables(fmus[name])
        own = [row for row in rows if row not in common]
        shared = ", ".join(f"`{group}`" for group in dict.fromkeys(_group(row[0]) for row in rows if row in common))
        lines += [f"**{name}.fmu**", "", *_table(own), "", f"Its other variables ({shared}) are as for {first}.fmu.", ""]
    return "\n".join(lines)


def rewrite(page: Path, fmus: dict[str, Path]) -> bool:
    """Put ``section(fmus)`` between the markers of ``page``; True when the text changed."""
    text = page.read_text(encoding="utf-8")
    head, _, rest = text.partition(BEGIN)
    _, _, tail = rest.partition(END)
    if not rest or END not in rest:
        raise SystemExit(f"{page}: the markers {BEGIN!r} and {END!r} are missing")
    new = f"{head}{BEGIN}\n\n{section(fmus)}\n{END}{tail}"
    page.write_text(new, encoding="utf-8")
    return new != text


def main(argv=None) -> int:
    from .build import build_all

    args = sys.argv[1:] if argv is None else argv
    page = Path(args[0]) if args else Path(__file__).resolve().parents[2] / "docs" / "fmus.md"
    with tempfile.TemporaryDirectory(prefix="cosim-docs-") as out:
        fmus = {path.stem: path for path in build_all(out)}
        changed = rewrite(page, fmus)
    print(f"{page}: the variable tables {'rewritten' if changed else 'were up to date'}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
