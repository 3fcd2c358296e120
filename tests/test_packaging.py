"""What an install carries: pyproject's packages are every package of the project's code, so that
a wheel holds each of them (a package left out installs nothing of it, and `cosim` fails where the
project is installed rather than run from its folder: cosim.master.algorithms under Wine, once)."""
from pathlib import Path

import tomllib

ROOT = Path(__file__).resolve().parents[1]


def test_every_package_of_the_code_is_one_the_wheel_carries():
    named = set(tomllib.loads((ROOT / "pyproject.toml").read_text())["tool"]["setuptools"]["packages"])
    found = {".".join(init.parent.relative_to(ROOT).parts) for top in ("cosim", "fmu_src", "fmu_glue", "plant_fmu", "controller_fmu")
             for init in (ROOT / top).rglob("__init__.py")}
    assert found - named == set() and named - found == set()
