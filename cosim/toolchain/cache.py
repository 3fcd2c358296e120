"""Where the command line keeps the FMUs it builds for itself: a per-user cache, never the
folder it runs from.  One folder per build input: the sources bundled into the FMUs, the build
tools and the Python they run on; a change to any of them gets FMUs of its own, so a cached FMU
is never stale."""
from __future__ import annotations

import importlib.util
import os
import sys
from pathlib import Path

from ..master import usercache

ROOT = Path(__file__).resolve().parents[2]
INPUTS = ("fmu_src", "fmu_glue", "plant_fmu", "controller_fmu", "cosim/toolchain", "cosim/runtime")  # what builds an FMU, what it carries


def cache_root() -> Path:
    """$XDG_CACHE_HOME/apidsm-cosim, else ~/.cache/apidsm-cosim (cosim.master.usercache)."""
    return usercache.root()


def build_digest() -> str:
    """A digest of everything that goes into a build: our sources, the Python version and
    pythonfmu's own files (read, not imported: this runs at every start of the command line).

    Reading the inputs (0.8 MB, the prebuilt libraries among them) takes 7 ms; their names, sizes
    and modification times 0.6 ms.  So the digest of their content is kept under a key of those
    (``digests/`` in the cache) and read again while no file has changed; any change of a size or a
    time, to the nanosecond, reads them all again."""
    files = _build_inputs()
    key = usercache.digest(sys.version.encode())
    for file in files:
        stat = file.stat()
        key.update(f"{file}\0{stat.st_size}\0{stat.st_mtime_ns}\0".encode())
    memo = cache_root() / "digests" / key.hexdigest()
    try:
        known = memo.read_text()
        if len(known) == 16:
            return known
    except OSError:
        pass
    h = usercache.digest(sys.version.encode())
    for file in files:
        h.update((str(file.relative_to(ROOT)) if file.is_relative_to(ROOT) else file.name).encode())
        h.update(file.read_bytes())
    found = h.hexdigest()[:16]
    try:  # a cache that cannot be written costs the 7 ms again next time, nothing else
        memo.parent.mkdir(parents=True, exist_ok=True)
        partial = memo.with_name(f"{memo.name}.{os.getpid()}.tmp")
        partial.write_text(found)
        os.replace(partial, memo)
    except OSError:
        pass
    return found


def _build_inputs() -> list[Path]:
    """pythonfmu's own files, then each file of INPUTS, in a fixed order."""
    files = []
    pythonfmu = importlib.util.find_spec("pythonfmu")
    if pythonfmu is not None and pythonfmu.origin:
        files += [p for p in (Path(pythonfmu.origin).with_name(n) for n in ("_version.py", "fmi2slave.py", "builder.py")) if p.exists()]
    for name in INPUTS:
        path = ROOT / name
        if not path.is_dir():
            files.append(path)
            continue
        for folder, subfolders, names in os.walk(path):
            subfolders[:] = sorted(d for d in subfolders if d != "__pycache__")
            files += [Path(folder) / n for n in sorted(names)]
    return files


def fmu_cache(self_contained: bool = False, fmi_version: int = 2) -> Path:
    """The cached FMUs' folder for the sources as they are now (self-contained ones and FMI 3.0
    ones apart)."""
    return cache_root() / f"fmus-{build_digest()}{'-fmi3' if fmi_version == 3 else ''}{'-self-contained' if self_contained else ''}"


def fmi_version_of(fmu: Path) -> int | None:
    """The major FMI version an FMU file says it is of (2, 3, ...), or None when it cannot be read."""
    import re
    import zipfile

    try:
        with zipfile.ZipFile(fmu) as z:
            head = z.open("modelDescription.xml").read(4096)
    except (OSError, KeyError, zipfile.BadZipFile):
        return None
    found = re.search(rb'fmiVersion\s*=\s*["\'](\d+)', head)
    return int(found.group(1)) if found else None


def ensure_fmus(fmu_dir: str | os.PathLike | None = None, self_contained: bool = False, fmi_version: int | None = None) -> list[Path]:
    """Our four FMUs: in ``fmu_dir`` (an existing folder; built there if any is missing), or by
    default in the per-user cache (built there once for the sources as they are).  Building is
    said on stderr; ``self_contained`` and ``fmi_version`` are the kind built (FMUs already in
    ``fmu_dir`` are used whatever their kind, but not of another FMI version: that is refused);
    ``fmi_version`` None: that of the FMUs in ``fmu_dir``, else 2."""
    from ..master.errors import UsageError
    from .catalog import ALL

    if fmu_dir is None:
        fmi_version = fmi_version or 2
        folder = fmu_cache(self_contained, fmi_version)
    else:
        folder = Path(fmu_dir).expanduser().absolute()
        if not folder.is_dir():
            raise UsageError(f"--fmu-dir {str(folder)!r} is not a folder (give an existing one, or leave --fmu-dir out to use the cache)")
    paths = [folder / f"{name}.fmu" for name in ALL]
    if fmi_version is None:  # the folder's FMUs say it (when they disagree, the check below names the odd one)
        found = [fmi_version_of(path) for path in paths if path.exists()]
        fmi_version = found[0] if found else 2
    for path in paths if fmu_dir is not None else ():  # the cache keeps each version in a folder of its own
        found = fmi_version_of(path) if path.exists() else None
        if found is not None and found != fmi_version:
            raise UsageError(f"--fmu-dir {str(folder)!r} holds {path.name} of FMI {found}.0, and FMI {fmi_version}.0 FMUs were asked "
                             f"for (--fmi-version {fmi_version}); give a folder of its own to each version")
    if not all(p.exists() for p in paths):
        from .build import build_all  # only when building: it imports the models and pythonfmu's builder

        kind = ("self-contained " if self_contained else "") + ("FMI 3.0 " if fmi_version == 3 else "")
        print(f"building the {kind}FMUs into {folder}/", file=sys.stderr)
        folder.mkdir(parents=True, exist_ok=True)
        build_all(folder, self_contained=self_contained, fmi_version=fmi_version)
    return paths
