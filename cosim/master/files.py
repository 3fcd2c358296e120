"""Files the user asked for: checked before any work, written so that a reader sees the old file
or the whole new one, created with the permissions any new file of theirs gets (the umask)."""
from __future__ import annotations

import os
import tempfile
from pathlib import Path

from .errors import UsageError


def check_writable(path: str | os.PathLike, what: str) -> Path:
    """``path`` as an absolute Path, if a file can be written there; else a UsageError naming
    ``what`` (e.g. "--output"), the full path and the rule.  Checked before a run, not after."""
    path = Path(path).expanduser().absolute()
    folder = path.parent
    if path.is_dir():
        raise UsageError(f"{what} {str(path)!r} is a folder; it must name a file")
    if not folder.is_dir():
        raise UsageError(f"{what} {str(path)!r}: the folder {str(folder)!r} does not exist")
    if not os.access(folder, os.W_OK | os.X_OK):
        raise UsageError(f"{what} {str(path)!r}: the folder {str(folder)!r} is not writable")
    if path.exists() and not os.access(path, os.W_OK):
        raise UsageError(f"{what} {str(path)!r} exists and is not writable")
    return path


def check_folder(path: str | os.PathLike, what: str) -> Path:
    """``path`` as an absolute Path, if it is a folder or can be made one; else a UsageError."""
    path = Path(path).expanduser().absolute()
    if path.exists() and not path.is_dir():
        raise UsageError(f"{what} {str(path)!r} exists and is not a folder")
    existing = next(p for p in (path, *path.parents) if p.exists())
    if not existing.is_dir() or not os.access(existing, os.W_OK | os.X_OK):
        raise UsageError(f"{what} {str(path)!r}: {str(existing)!r} is not a writable folder")
    return path


def _umask() -> int:
    mask = os.umask(0)
    os.umask(mask)
    return mask


class AtomicFile:
    """A file written under a hidden temporary name beside ``path`` and renamed onto it by
    ``commit()``; ``discard()`` (or leaving the ``with`` block by an exception) removes it."""

    def __init__(self, path: str | os.PathLike, binary: bool = False):
        self.path = Path(path)
        fd, self.temporary = tempfile.mkstemp(dir=self.path.parent, prefix=f".{self.path.name}.", suffix=".partial")
        if hasattr(os, "fchmod"):  # POSIX: mkstemp makes it 0600; Windows has no such modes (and no fchmod)
            os.fchmod(fd, 0o666 & ~_umask())
        self.file = os.fdopen(fd, "wb" if binary else "w", **({} if binary else {"newline": "", "encoding": "utf-8"}))

    def commit(self) -> Path:
        self.file.close()
        os.replace(self.temporary, self.path)
        return self.path

    def discard(self) -> None:
        try:
            self.file.close()
        finally:  # a close that fails (a full disk) must not leave the temporary file behind
            Path(self.temporary).unlink(missing_ok=True)

    def __enter__(self):
        return self

    def __exit__(self, kind, exc, tb):
        if kind is None:
            self.commit()
        else:
            self.discard()


def write_text(path: str | os.PathLike, text: str) -> Path:
    """Write ``text`` to ``path`` atomically."""
    with AtomicFile(path) as f:
        f.file.write(text)
    return Path(path)
