"""Content digests for cache keys, without importing hashlib: its OpenSSL binding costs 2 to 3 ms
of every start-up, and CPython's own BLAKE2 (``_blake2``, always built in) does the same job."""
from __future__ import annotations

try:
    from _blake2 import blake2b as _blake2b
except ImportError:  # another Python implementation
    from hashlib import blake2b as _blake2b


def digest(data: bytes = b""):
    """A BLAKE2b hash object (128-bit: a cache key, not a signature); ``update`` it, then
    ``hexdigest()``."""
    return _blake2b(data, digest_size=16)
