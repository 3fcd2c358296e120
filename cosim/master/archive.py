"""Archives and XML from elsewhere are untrusted.

``extract_archive`` refuses, before writing anything, a file that is not a zip, an entry that
would land outside the target folder (``../``, an absolute path, a drive letter), a symbolic
link, and an archive that inflates beyond a size limit.  ``parse_xml`` refuses DTDs, entity
declarations and external references (defusedxml), so neither entity expansion nor an external
entity can reach the parser.
"""
from __future__ import annotations

import shutil
import stat
import tempfile
from pathlib import Path, PurePosixPath

from .errors import ConfigurationError, UsageError

MAX_INFLATED = 4 << 30  # 4 GiB: far above any FMU here, far below a zip bomb
_LIVE: set[str] = set()  # temporary folders not yet removed (see remove_all_temporary)


def temporary_folder(prefix: str) -> str:
    """A new temporary folder, registered so that even an emergency exit removes it."""
    path = tempfile.mkdtemp(prefix=prefix)
    _LIVE.add(path)
    return path


def remove_temporary(path: str) -> None:
    shutil.rmtree(path, ignore_errors=True)
    _LIVE.discard(path)


def remove_all_temporary() -> None:
    """For an exit that skips the ``finally`` blocks (the step-timeout watchdog)."""
    for path in list(_LIVE):
        remove_temporary(path)


def _unsafe_reason(info) -> str | None:
    name = info.filename
    if name.startswith(("/", "\\")) or (len(name) > 1 and name[1] == ":"):
        return "is an absolute path"
    if ".." in PurePosixPath(name.replace("\\", "/")).parts:
        return "leaves the extraction folder (..)"
    if stat.S_ISLNK(info.external_attr >> 16):
        return "is a symbolic link"
    return None


def damage_kinds() -> tuple:
    """The exceptions a damaged entry raises when read (bad deflate data, a wrong CRC-32, a cut
    entry); a function, so that a run from a cached extraction never imports zipfile (an
    ``except`` clause evaluates it only when something was raised)."""
    import zipfile
    import zlib

    return zipfile.BadZipFile, zlib.error, EOFError


def damaged(path, entry: str, exc: BaseException) -> str:
    """The one-line message for an archive ``path`` whose ``entry`` is damaged."""
    return f"{str(path)!r}: entry {entry!r} is damaged ({exc}); the file is corrupt: download or copy it again"


def read_fmu_description(path: str | Path):
    """FMPy's ModelDescription of the FMU archive ``path``; a damaged archive or description is a
    UsageError naming the file (and the entry), not FMPy's traceback."""
    from fmpy import read_model_description

    try:
        return read_model_description(str(path))
    except damage_kinds() as exc:
        raise ConfigurationError(damaged(path, "modelDescription.xml", exc)) from None
    except Exception as exc:  # fmpy raises plain exceptions for invalid archives and descriptions
        raise ConfigurationError(f"cannot read the FMU {str(path)!r}: {exc}") from None


def check_archive(path: str | Path, required: str | None = None) -> list:
    """The zipfile.ZipInfo entries of the zip archive ``path`` once every one is found safe."""
    import zipfile  # here, not at the top: a run that finds its FMUs extracted never needs it
    path = Path(path)
    if not zipfile.is_zipfile(path):
        raise UsageError(f"{str(path)!r}: not a zip archive")
    try:
        with zipfile.ZipFile(path) as z:
            infos = z.infolist()
    except (zipfile.BadZipFile, OSError) as exc:
        raise UsageError(f"{str(path)!r}: unreadable zip archive: {exc}") from None
    for info in infos:
        reason = _unsafe_reason(info)
        if reason:
            raise UsageError(f"{str(path)!r}: refused: entry {info.filename!r} {reason}")
    total = sum(info.file_size for info in infos)
    if total > MAX_INFLATED:
        raise UsageError(f"{str(path)!r}: refused: it would inflate to {total} bytes (limit {MAX_INFLATED})")
    if required and required not in {info.filename for info in infos}:
        raise UsageError(f"{str(path)!r}: refused: it holds no {required}")
    return infos


def extract_archive(path: str | Path, target: str | Path, required: str | None = None, keep=None) -> None:
    """Extract the checked archive ``path`` into the existing folder ``target``: every entry, or
    those whose name ``keep`` accepts."""
    import zipfile

    infos = check_archive(path, required)
    target = Path(target).resolve()
    made = {target}
    with zipfile.ZipFile(path) as z:
        for info in infos:
            if keep is not None and not keep(info.filename):
                continue
            destination = (target / info.filename).resolve()
            if not destination.is_relative_to(target):  # belt and braces after the checks
                raise UsageError(f"{str(path)!r}: refused: entry {info.filename!r} leaves the extraction folder")
            folder = destination if info.is_dir() else destination.parent
            if folder not in made:
                folder.mkdir(parents=True, exist_ok=True)
                made.add(folder)
            if not info.is_dir():
                try:
                    with z.open(info) as source, open(destination, "wb") as sink:
                        shutil.copyfileobj(source, sink)
                except damage_kinds() as exc:
                    raise ConfigurationError(damaged(path, info.filename, exc)) from None


def parse_xml(path: str | Path, shown: str | None = None):
    """The root element of the XML file ``path``, parsed without DTDs or entities; errors name
    it as ``shown`` (the file the user knows, when ``path`` is inside an extracted archive)."""
    import defusedxml.ElementTree as SafeET
    from defusedxml import DefusedXmlException

    path = Path(path)
    shown = shown or repr(str(path))
    try:
        return SafeET.parse(path, forbid_dtd=True).getroot()
    except DefusedXmlException as exc:
        raise UsageError(f"{shown}: refused: the XML declares a DTD or entities ({type(exc).__name__})") from None
    except SafeET.ParseError as exc:
        raise UsageError(f"{shown}: not well-formed XML: {exc}") from None
