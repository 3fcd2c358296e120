"""A user's model's requirements in its FMU (`cosim build-fmu --requirements FILE` and
``--site-packages``).

- Pure-Python packages (and their dependencies, as pip resolves them for the building Python)
  are installed by pip into the FMU's ``resources/site-packages``, which the slave library
  appends to ``sys.path`` in any CPython: what the process already has comes first, what it
  lacks from the FMU.
- A package with compiled code (an extension module: NumPy, SciPy) runs only in the CPython it
  was built for, on the platform it was built for, and a default FMU runs in whichever CPython
  3.10+ the host has: it is refused at build time, naming the package and the file.  With
  ``--site-packages`` the FMU instead takes the building machine's site-packages folders (their
  absolute paths, resources/sys_path.txt) when it runs in a CPython of the building one's minor
  version on a machine that has them: the model then imports what is installed there, as it was
  installed when it runs, not when it was built.
"""
from __future__ import annotations

import subprocess
import sys
from pathlib import Path

from ..master.errors import UsageError

SITE = "resources/site-packages"
PATHS = "resources/sys_path.txt"
COMPILED = (".so", ".pyd", ".dll", ".dylib")


def vendored(requirements: Path, target: Path) -> dict[str, bytes]:
    """What pip installs for ``requirements`` (a requirements file) into ``target``, as the
    archive entries under resources/site-packages; a UsageError naming any compiled file among
    them."""
    if not requirements.is_file():
        raise UsageError(f"requirements file {str(requirements)!r} does not exist")
    done = subprocess.run([sys.executable, "-m", "pip", "install", "--quiet", "--disable-pip-version-check", "--no-compile",
                           "--no-warn-script-location", "--target", str(target), "--requirement", str(requirements.resolve())],
                          capture_output=True, text=True, cwd=requirements.resolve().parent)
    if done.returncode != 0:
        said = [line for line in done.stderr.strip().splitlines() if line.strip()] or [f"pip ended with {done.returncode}"]
        raise UsageError(f"the requirements of {str(requirements)!r} cannot be installed: {said[-1].strip()}")
    files = sorted(f for f in target.rglob("*") if f.is_file() and "__pycache__" not in f.parts and f.parts[len(target.parts)] != "bin")
    compiled = [f.relative_to(target).as_posix() for f in files if f.name.endswith(COMPILED) or ".so." in f.name]
    if compiled:
        raise UsageError(f"the requirements of {str(requirements)!r} hold compiled code ({', '.join(compiled[:3])}"
                         f"{', ...' if len(compiled) > 3 else ''}), which runs only in the CPython it was built for, and the "
                         "FMU runs in whichever CPython 3.10+ its host has: leave such packages out of the requirements and "
                         "build with --site-packages to take them from this machine's CPython where it runs")
    return {f"{SITE}/{f.relative_to(target).as_posix()}": f.read_bytes() for f in files}


def site_folders() -> list[str]:
    """The building CPython's site-packages folders (a virtual environment's, or the
    installation's and the user's), as they exist."""
    import site

    folders = [*site.getsitepackages(), site.getusersitepackages()]
    return [f for f in dict.fromkeys(folders) if Path(f).is_dir()]


def sys_path_list(vendored_site: bool, site_packages: bool) -> bytes | None:
    """resources/sys_path.txt: the folders the slave library appends to sys.path (see
    python_slave.c's append_listed_paths), or None when there are none."""
    lines = ["site-packages"] if vendored_site else []
    if site_packages:
        minor = f"{sys.version_info.major}.{sys.version_info.minor}"
        lines += [f"{minor} {folder}" for folder in site_folders()]
    return ("\n".join(["# appended to sys.path by the slave library, in this order", *lines]) + "\n").encode() if lines else None
