"""Every path of this repository that a document, a docstring or a comment names exists, and no
document points outside the project (a reader of it has nothing else)."""
import re
import subprocess
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
TOPS = ("fmu_src", "fmu_glue", "plant_fmu", "controller_fmu", "cosim", "tests", "benchmarks", "docs")
OUTSIDE = ("../" + "shared", "shared/" + "paper")  # the workplace's folder beside the project (spelt apart: this file is read too)
PATH = re.compile(r"(?<![\w./-])((?:" + "|".join(TOPS) + r")/[\w./*-]*[\w*/])")


def _files() -> list[Path]:
    listed = subprocess.run(["git", "ls-files"], cwd=ROOT, capture_output=True, text=True).stdout.split()
    files = [ROOT / name for name in listed if name.endswith((".py", ".c", ".md", ".toml", ".yml")) or name == ".ci/run"]
    return [f for f in files if f.exists()] or sorted(p for top in TOPS for p in (ROOT / top).rglob("*") if p.suffix in (".py", ".c", ".md"))


FILES = _files()


def _ignored(name: str) -> bool:
    """A file the project makes and git ignores (a benchmark's results), named as where it goes."""
    return subprocess.run(["git", "check-ignore", "-q", name], cwd=ROOT).returncode == 0


def _named(text: str) -> set[str]:
    return {m.rstrip(".") for m in PATH.findall(text) if not _ignored(m.rstrip("."))}


@pytest.mark.parametrize("path", FILES, ids=lambda p: str(p.relative_to(ROOT)))
def test_every_path_it_names_exists(path):
    missing = sorted(name for name in _named(path.read_text(encoding="utf-8", errors="replace"))
                     if not (list(ROOT.glob(name.rstrip("/"))) if "*" in name else (ROOT / name.rstrip("/")).exists()))
    assert missing == [], f"{path.relative_to(ROOT)} names what is not there: {missing}"


@pytest.mark.parametrize("path", [p for p in FILES if p.suffix == ".md"] + [p for p in FILES if p.suffix in (".py", ".c")],
                         ids=lambda p: str(p.relative_to(ROOT)))
def test_nothing_points_outside_the_project(path):
    text = path.read_text(encoding="utf-8", errors="replace")
    assert not [o for o in OUTSIDE if o in text], f"{path.relative_to(ROOT)} points outside the project"
