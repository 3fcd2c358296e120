"""FMUs extracted once per content, into the per-user cache, instead of once per load.

A run loads each FMU: its archive is checked (archive.extract_archive) and the entries an importer
on this platform needs are written out.  For our FMUs that is most of a short run's start-up
(about 13 ms an FMU), and a parameter study loads the same FMUs thousands of times.  So the
extraction goes to ``$XDG_CACHE_HOME/apidsm-cosim/unpacked/<digest>`` (``~/.cache`` without the
variable), where the digest is that of the archive's bytes and of what is extracted of it: a
changed FMU is a new folder, an unchanged one is found again (with its bytecode, when its Python
wrote some, and FMPy's reading of its model description, which costs 3 ms an FMU and 15 ms for the
first one of a process, where loading the kept reading costs under 1 ms).  A folder is complete once its marker is in place (it is extracted under another
name and renamed, so two processes never see half of one); the least recently used beyond
``KEEP`` are removed.  Where the cache cannot be written, the FMU is extracted into a temporary
folder as before, and removed after use.
"""
from __future__ import annotations

import contextlib
import os
import shutil
import tempfile
import time
from pathlib import Path

from . import usercache
from .archive import extract_archive, parse_xml

KEEP = 32  # cached extractions kept, the most recently used
MARKER = ".complete"
_VERSION = b"1"  # of the extraction rule: a change gives every FMU a new folder


def cache_root() -> Path:
    return usercache.root() / "unpacked"


def _digest(path: Path, rule: str) -> str:
    h = usercache.digest(_VERSION + b"\0" + rule.encode() + b"\0")
    with open(path, "rb") as f:
        for chunk in iter(lambda: f.read(1 << 20), b""):
            h.update(chunk)
    return h.hexdigest()


def unpack(path: str | Path, rule: str, keep, required: str) -> Path | None:
    """The cached folder holding the entries of the FMU ``path`` that ``keep`` accepts (``rule``
    names that choice, for the digest), extracted now if it is not there yet; None when the
    cache cannot be written.  The archive is checked before anything is extracted, and the XML
    file ``required`` once extracted (archive.parse_xml), both raising UsageError."""
    root = cache_root()
    try:
        root.mkdir(parents=True, exist_ok=True)
        folder = root / _digest(Path(path), rule)
        marker = folder / MARKER
        if marker.is_file():
            os.utime(marker)
            return folder
        work = Path(tempfile.mkdtemp(prefix=".partial-", dir=root))
    except OSError:
        return None
    try:
        extract_archive(path, work, required=required, keep=keep)
        parse_xml(work / required, shown=f"{str(path)!r}: {required}")  # once: a cached folder is trusted
        (work / MARKER).touch()
        try:
            os.rename(work, folder)
        except OSError:  # another process got there first (or a stale incomplete folder is in the way)
            if not (folder / MARKER).is_file():
                shutil.rmtree(folder)  # what will not go away: the OSError below
                os.rename(work, folder)
    except OSError:
        return None
    finally:
        if work.exists():
            shutil.rmtree(work, ignore_errors=True)
    _prune(root)
    return folder


def model_description(folder: str | Path):
    """FMPy's ModelDescription of the cached extraction ``folder``: read (and validated) by FMPy
    the first time, kept beside it for this FMPy version, loaded from there after that.  A kept
    reading that does not load is read again."""
    import pickle

    import fmpy
    from fmpy import read_model_description

    kept = Path(folder) / f".modelDescription.fmpy-{fmpy.__version__}.pickle"
    try:
        return pickle.loads(kept.read_bytes())
    except Exception:  # absent, or written by something else: read it
        pass
    md = read_model_description(str(folder))
    try:
        fd, partial = tempfile.mkstemp(prefix=".partial-", dir=folder)  # beside it: the rename below is atomic
    except OSError:  # a folder this process cannot write: not kept, read again next time
        return md
    try:
        with os.fdopen(fd, "wb") as f:
            pickle.dump(md, f)
        os.replace(partial, kept)
    except Exception:  # not kept, then: the next load reads it again
        with contextlib.suppress(OSError):
            os.unlink(partial)
    return md


def _prune(root: Path) -> None:
    """Remove the least recently used extractions beyond KEEP (and partial ones an ended process
    left, once they are an hour old)."""
    entries = []
    for child in root.iterdir():
        try:
            if child.name.startswith(".partial-"):
                if child.stat().st_mtime < time.time() - 3600:
                    shutil.rmtree(child)  # what will not go away stays (the OSError below)
                continue
            entries.append(((child / MARKER).stat().st_mtime, child))
        except OSError:
            continue
    for _, child in sorted(entries, reverse=True)[KEEP:]:
        shutil.rmtree(child, ignore_errors=True)

