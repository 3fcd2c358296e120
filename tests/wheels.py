"""Wheels made by the tests, for pip to install offline as a user's requirements; and the
requirements of a model on NumPy for every Python a self-contained FMU carries."""
from __future__ import annotations

from pathlib import Path

# NumPy for a self-contained FMU's requirements: a release with wheels for CPython 3.10 to 3.13 on
# Linux x86_64 and aarch64 and on Windows, and the newest that Wine 8.0 runs (tests/wine.py)
NUMPY = "numpy==2.1.3"
TINYUNITS = {"tinyunits/__init__.py": b'"""Units."""\nMILLI = 1e-3\n'}


def wheel(folder: Path, name: str, files: dict[str, bytes], tag: str = "py3-none-any") -> Path:
    """A wheel of ``name`` 1.0 holding ``files`` (for ``tag``), made here: pip installs it offline."""
    import base64
    import hashlib
    import zipfile

    info = f"{name}-1.0.dist-info"
    described = f"Wheel-Version: 1.0\nGenerator: tests\nRoot-Is-Purelib: {'true' if tag == 'py3-none-any' else 'false'}\nTag: {tag}\n"
    entries = {**files, f"{info}/METADATA": f"Metadata-Version: 2.1\nName: {name}\nVersion: 1.0\n".encode(),
               f"{info}/WHEEL": described.encode()}
    record = "".join(f"{n},sha256={base64.urlsafe_b64encode(hashlib.sha256(d).digest()).rstrip(b'=').decode()},{len(d)}\n"
                     for n, d in entries.items()) + f"{info}/RECORD,,\n"
    path = folder / f"{name}-1.0-{tag}.whl"
    with zipfile.ZipFile(path, "w") as archive:
        for n, d in {**entries, f"{info}/RECORD": record.encode()}.items():
            archive.writestr(n, d)
    return path


def requirements_file(folder: Path, *more: str) -> Path:
    """requirements.txt in ``folder`` naming tinyunits (a pure-Python wheel made there) and ``more``."""
    made = wheel(folder, "tinyunits", TINYUNITS)
    (folder / "requirements.txt").write_text("\n".join([made.name, *more]) + "\n")
    return folder / "requirements.txt"
