"""Archives made by the tests (any entries, folders and symbolic links; a zip whose directory is
intact but whose bytes are not), and a file system that will not let some files go."""
import os
import stat
import zipfile
from pathlib import Path


def zipped(path: Path, entries: dict, folders=(), symlinks=()) -> Path:
    """A zip at ``path`` of ``entries`` ({name: bytes}), empty ``folders`` and ``symlinks``
    ((name, target) pairs); ``path``."""
    with zipfile.ZipFile(path, "w", zipfile.ZIP_DEFLATED) as z:
        for name in folders:
            z.writestr(zipfile.ZipInfo(name), b"")
        for name, data in entries.items():
            z.writestr(name, data)
        for name, target in symlinks:
            info = zipfile.ZipInfo(name)
            info.external_attr = (stat.S_IFLNK | 0o777) << 16
            z.writestr(info, target)
    return path


def refusing_unlink(monkeypatch, ending: str = "") -> None:
    """os.unlink refuses (PermissionError, as for a file in use) every path ending with ``ending``."""
    real = os.unlink

    def refusing(name, *args, **kwargs):
        if os.fspath(name).endswith(ending):
            raise PermissionError(13, "Permission denied", name)
        return real(name, *args, **kwargs)

    monkeypatch.setattr(os, "unlink", refusing)


def damaged_copy(fmu, target, entry, how):
    """A copy of ``fmu`` with ``entry`` damaged: its deflated bytes flipped ("deflate"), or its
    CRC-32 changed in both headers ("crc"), the archive's directory otherwise intact."""
    data = bytearray(fmu.read_bytes())
    with zipfile.ZipFile(fmu) as z:
        info = z.getinfo(entry)
    local = info.header_offset
    start = local + 30 + int.from_bytes(data[local + 26:local + 28], "little") + int.from_bytes(data[local + 28:local + 30], "little")
    if how == "deflate":
        for i in range(start + 10, start + 40):
            data[i] ^= 0x55
    else:
        wrong = ((info.CRC ^ 0xFFFF) & 0xFFFFFFFF).to_bytes(4, "little")
        data[local + 14:local + 18] = wrong
        central = next(i for i in _central_records(data) if data[i + 46:i + 46 + len(entry)] == entry.encode())
        data[central + 16:central + 20] = wrong
    target.write_bytes(bytes(data))
    return target


def _central_records(data):
    i = data.find(b"PK\x01\x02")
    while i >= 0:
        yield i
        i = data.find(b"PK\x01\x02", i + 4)
