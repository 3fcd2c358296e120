"""A user's model's requirements in its FMU (`cosim build-fmu --requirements FILE` and
``--site-packages``).

- Pure-Python packages (and their dependencies, as pip resolves them for the building Python)
  are installed by pip into the FMU's ``resources/site-packages``, which the slave library
  appends to ``sys.path`` in any CPython: what the process already has comes first, what it
  lacks from the FMU.
- A package with compiled code (an extension module: NumPy, SciPy) runs only in the CPython it
  was built for, on the platform it was built for.  A self-contained FMU carries its Pythons (this
  machine's on Linux, python.org's 3.13 on Windows), so it carries such requirements for each of
  them, as pip installs them for that CPython and platform (binary wheels only, but for the
  building Python itself), in ``resources/site-packages/cp3M-<platform>``: the slave library
  appends the folder of the CPython it runs in (python_slave.c's ``{python}``), and in a Python
  host of another version the host's own packages serve.  A default FMU runs in whichever CPython
  3.10+ the host has: compiled requirements are refused at build time, naming the package and the
  file.  With ``--site-packages`` the FMU instead takes the building machine's site-packages
  folders (their absolute paths, resources/sys_path.txt) when it runs in a CPython of the building
  one's minor version on a machine that has them: the model then imports what is installed there,
  as it was installed when it runs, not when it was built.
"""
from __future__ import annotations

import subprocess
import sys
import sysconfig
from pathlib import Path

from ..master.errors import UsageError

SITE = "resources/site-packages"
PATHS = "resources/sys_path.txt"
COMPILED = (".so", ".pyd", ".dll", ".dylib")
HERE = (sys.version_info.minor, sysconfig.get_platform())  # the building CPython, as tag() takes it


def vendored(requirements: Path, target: Path, pythons: tuple[tuple[int, str], ...] = ()) -> dict[str, bytes]:
    """What pip installs for ``requirements`` (a requirements file) into ``target``, as the
    archive entries under resources/site-packages: pure-Python ones for any CPython; when they
    hold compiled code, one folder for each of ``pythons`` ((minor, platform) of the CPythons a
    self-contained FMU carries), and with none given a UsageError naming the compiled files."""
    if not requirements.is_file():
        raise UsageError(f"requirements file {str(requirements)!r} does not exist")
    files = _installed(requirements, target / tag(*HERE), ())
    compiled = [f.relative_to(target / tag(*HERE)).as_posix() for f in files if f.name.endswith(COMPILED) or ".so." in f.name]
    if not compiled:
        return _entries(target / tag(*HERE), files, SITE)
    if not pythons:
        raise UsageError(f"the requirements of {str(requirements)!r} hold compiled code ({', '.join(compiled[:3])}"
                         f"{', ...' if len(compiled) > 3 else ''}), which runs only in the CPython it was built for, and the "
                         "FMU runs in whichever CPython 3.10+ its host has: build with --self-contained to carry them for the "
                         "Pythons it carries, or leave such packages out of the requirements and build with --site-packages to "
                         "take them from this machine's CPython where it runs")
    entries = {}
    for minor, platform in pythons:
        folder = target / tag(minor, platform)
        made = files if (minor, platform) == HERE else _installed(requirements, folder, _binary_for(minor, platform),
                                                                  f" for CPython 3.{minor} on {platform} (binary wheels only)")
        entries.update(_entries(folder, made, f"{SITE}/{tag(minor, platform)}"))
    return entries


def tag(minor: int, platform: str) -> str:
    """The folder of resources/site-packages for CPython 3.``minor`` on ``platform`` (sysconfig's
    name, ``linux-x86_64``): the slave library's ``{python}``."""
    return f"cp3{minor}-{platform}"


def compiled_requirements(files: dict[str, bytes], minor: int, platform: str) -> dict[str, bytes]:
    """The entries among an FMU's ``files`` of the compiled requirements carried for CPython
    3.``minor`` on ``platform``."""
    prefix = f"{SITE}/{tag(minor, platform)}/"
    return {name: data for name, data in files.items() if name.startswith(prefix)}


def _binary_for(minor: int, platform: str) -> tuple[str, ...]:
    """pip's options for the binary wheels of CPython 3.``minor`` on ``platform``: Windows', or
    the manylinux ones of glibc 2.17 to 2.28 (the FMU's description then states the newest
    glibc its files need)."""
    system, _, machine = platform.partition("-")
    if system == "win":
        platforms = ["win_amd64"]
    else:
        legacy = ["manylinux2014", "manylinux2010", "manylinux1"] if machine == "x86_64" else ["manylinux2014"]
        platforms = [f"manylinux_2_{g}_{machine}" for g in range(28, 16, -1)] + [f"{name}_{machine}" for name in legacy]
    return ("--only-binary=:all:", "--implementation", "cp", "--python-version", f"3.{minor}", "--abi", f"cp3{minor}",
            *(option for name in platforms for option in ("--platform", name)))


def _installed(requirements: Path, target: Path, options: tuple[str, ...], wanted: str = "") -> list[Path]:
    """The files pip installs for ``requirements`` into ``target`` with ``options`` (``wanted``:
    for which Python, in words); a UsageError with pip's last word when it cannot."""
    done = subprocess.run([sys.executable, "-m", "pip", "install", "--quiet", "--disable-pip-version-check", "--no-compile",
                           "--no-warn-script-location", *options, "--target", str(target), "--requirement", str(requirements.resolve())],
                          capture_output=True, text=True, cwd=requirements.resolve().parent)
    if done.returncode != 0:
        said = [line for line in done.stderr.strip().splitlines() if line.strip()] or [f"pip ended with {done.returncode}"]
        raise UsageError(f"the requirements of {str(requirements)!r} cannot be installed{wanted}: {said[-1].strip()}")
    return sorted(f for f in target.rglob("*") if f.is_file() and "__pycache__" not in f.parts and f.parts[len(target.parts)] != "bin")


def _entries(folder: Path, files: list[Path], prefix: str) -> dict[str, bytes]:
    return {f"{prefix}/{f.relative_to(folder).as_posix()}": f.read_bytes() for f in files}


def site_folders() -> list[str]:
    """The building CPython's site-packages folders (a virtual environment's, or the
    installation's and the user's), as they exist."""
    import site

    folders = [*site.getsitepackages(), site.getusersitepackages()]
    return [f for f in dict.fromkeys(folders) if Path(f).is_dir()]


def sys_path_list(carried: dict[str, bytes], site_packages: bool) -> bytes | None:
    """resources/sys_path.txt: the folders the slave library appends to sys.path (see
    python_slave.c's append_listed_paths) for the ``carried`` entries of vendored(), or None
    when there are none."""
    compiled = any(name.startswith(f"{SITE}/cp3") for name in carried)
    lines = ["site-packages/{python}" if compiled else "site-packages"] if carried else []
    if site_packages:
        minor = f"{sys.version_info.major}.{sys.version_info.minor}"
        lines += [f"{minor} {folder}" for folder in site_folders()]
    return ("\n".join(["# appended to sys.path by the slave library, in this order", *lines]) + "\n").encode() if lines else None


def _listed(resources: Path) -> list[tuple[int | None, str]]:
    """The lines of an extracted FMU's resources/sys_path.txt, as sys_path_list wrote them and
    python_slave.c's append_listed_paths reads them: (M, folder) of a "3.M /folder" line (this
    building machine's site-packages, for CPython 3.M), (None, path) of a path in the resources."""
    listing = resources / "sys_path.txt"
    out = []
    for line in listing.read_text(encoding="utf-8").splitlines() if listing.is_file() else ():
        version, _, folder = line.partition(" ")
        if version.startswith("3.") and version[2:].isdigit() and folder:
            out.append((int(version[2:]), folder))
        elif line and not line.startswith("#"):
            out.append((None, line))
    return out


def listed_paths(resources: Path, minor: int, platform: str) -> list[str]:
    """The folders the slave library appends to sys.path in CPython 3.``minor`` on ``platform``
    for an extracted FMU's ``resources``, those that exist."""
    paths = [str(resources / text.replace("{python}", tag(minor, platform))) if m is None else text
             for m, text in _listed(resources) if m in (None, minor)]
    return [path for path in paths if Path(path).exists()]


def carried_packages(resources: Path) -> dict[str, list[str]]:
    """{folder of resources/site-packages ("" for any CPython, else a tag()): ["name version", ...]}
    of the requirements an extracted FMU carries, from their .dist-info folders."""
    out: dict[str, list[str]] = {}
    site = resources / "site-packages"
    for info in sorted(site.glob("*.dist-info")) + sorted(site.glob("cp3*/*.dist-info")):
        folder = "" if info.parent == site else info.parent.name
        name, _, version = info.name[:-len(".dist-info")].partition("-")
        out.setdefault(folder, []).append(f"{name} {version}".strip())
    return out


def listed_sites(resources: Path) -> list[tuple[int, str]]:
    """(M, folder) of the building machine's site-packages an extracted FMU of a --site-packages
    build takes in CPython 3.M."""
    return [(m, text) for m, text in _listed(resources) if m is not None]
