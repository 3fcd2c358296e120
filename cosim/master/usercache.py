"""The per-user cache: where it is, and the digests that key what is kept there.

``$XDG_CACHE_HOME/apidsm-cosim`` (``~/.cache/apidsm-cosim`` without the variable); each user of
it (the FMUs the command line builds, the FMUs extracted once per content, the master's C loop)
keeps a folder of its own there.

The digests do without hashlib: its OpenSSL binding costs 2 to 3 ms of every start-up, and
CPython's own BLAKE2 (``_blake2``, always built in) does the same job.
"""
from __future__ import annotations

import os
from pathlib import Path

try:
    from _blake2 import blake2b as _blake2b
except ImportError:  # another Python implementation
    from hashlib import blake2b as _blake2b


def root() -> Path:
    """$XDG_CACHE_HOME/apidsm-cosim, else ~/.cache/apidsm-cosim."""
    base = os.environ.get("XDG_CACHE_HOME") or os.path.join(os.path.expanduser("~"), ".cache")
    return Path(base) / "apidsm-cosim"


def digest(data: bytes = b""):
    """A BLAKE2b hash object (128-bit: a cache key, not a signature); ``update`` it, then
    ``hexdigest()``."""
    return _blake2b(data, digest_size=16)
