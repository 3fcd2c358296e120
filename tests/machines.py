"""Other machines, imitated on this one: a command runs in a private mount namespace (``unshare
-m``, as root) where every CPython is hidden but the one asked for, or none.  Hidden are pyenv's
versions (a tmpfs over each prefix) and the system's (a tmpfs over ``/usr/lib/python3*``,
``/dev/null`` bound over each ``libpython*.so*``); nothing outside the namespace sees a change.

The one kept is placed as a user's machine would have it, in one of three ways, each the way
one of the FMU's search places finds it:

- ``usr-local``: installed under ``/usr/local`` (its pyenv prefix bound there), as ``make
  install`` puts it;
- ``library-path``: in its own prefix, named by ``LD_LIBRARY_PATH`` (the dynamic linker's path);
- ``path``: in its own prefix, its ``bin`` on ``PATH`` (the prefix of a ``python3`` on PATH).
"""
from __future__ import annotations

import os
import shlex
import shutil
import subprocess
from pathlib import Path

import pytest

PYENV_VERSIONS = Path(os.environ.get("PYENV_ROOT", str(Path.home() / ".pyenv"))) / "versions"
WAYS = ("usr-local", "library-path", "path")


def python_prefix(minor: str) -> Path | None:
    """The pyenv prefix of CPython ``minor`` ("3.12"), or None."""
    found = sorted(PYENV_VERSIONS.glob(f"{minor}.*"))
    return found[-1] if found and (found[-1] / "lib" / f"libpython{minor}.so.1.0").exists() else None


def why_not() -> str | None:
    """Why machines cannot be imitated here, or None."""
    if os.geteuid() != 0:
        return "imitating another machine needs root (a private mount namespace)"
    if not shutil.which("unshare"):
        return "unshare (util-linux) is not installed"
    if not PYENV_VERSIONS.is_dir():
        return f"no pyenv versions at {PYENV_VERSIONS}"
    return None


def require(*minors: str) -> dict[str, Path]:
    """{minor: prefix} of the CPythons a test needs; skips the test with the reason otherwise."""
    reason = why_not()
    if reason:
        pytest.skip(reason)
    prefixes = {m: python_prefix(m) for m in minors}
    missing = [m for m, p in prefixes.items() if p is None]
    if missing:
        pytest.skip(f"no CPython {', '.join(missing)} with its shared library under {PYENV_VERSIONS} (pyenv install it)")
    return prefixes


def command(argv: list[str], keep: str | None = None, way: str = "usr-local", env: dict[str, str] | None = None) -> list[str]:
    """``argv`` as it runs on a machine whose only CPython is ``keep`` ("3.12", placed ``way``),
    or that has none (``keep`` None), started with nothing set but ``env`` (as ``env -i``)."""
    prefix = python_prefix(keep) if keep else None
    variables = dict(env or {})
    lines = ["set -e"]
    if prefix is not None and way == "usr-local":
        lines.append(f"mount --bind {shlex.quote(str(prefix))} /usr/local")
    elif prefix is not None and way == "library-path":
        variables["LD_LIBRARY_PATH"] = str(prefix / "lib")
    elif prefix is not None and way == "path":
        variables["PATH"] = f"{prefix / 'bin'}:/usr/bin:/bin"
    elif prefix is not None:
        raise ValueError(f"way must be one of {WAYS}, got {way!r}")
    for version in sorted(PYENV_VERSIONS.iterdir()):
        if prefix is None or way == "usr-local" or version != prefix:
            lines.append(f"mount -t tmpfs none {shlex.quote(str(version))}")
    lines.append("for d in /usr/lib/python3*; do [ -d \"$d\" ] && mount -t tmpfs none \"$d\"; done")
    lines.append("for f in /usr/lib/x86_64-linux-gnu/libpython* /usr/lib/libpython* /usr/lib64/libpython*; do "
                 "[ -f \"$f\" ] && [ ! -L \"$f\" ] && mount --bind /dev/null \"$f\"; done")
    lines.append('exec env -i "$@"')
    return ["unshare", "-m", "--propagation", "private", "sh", "-c", "\n".join(lines), "machine",
            *(f"{k}={v}" for k, v in variables.items()), *argv]


def run(argv: list[str], keep: str | None = None, way: str = "usr-local", env: dict[str, str] | None = None, **kwargs):
    """subprocess.run of ``command(...)``, its output captured as text."""
    return subprocess.run(command(argv, keep, way, env), capture_output=True, text=True, timeout=600, **kwargs)
