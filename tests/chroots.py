"""Real other machines: Debian userlands made by debootstrap from Debian's archive, kept between
runs in a cache folder (``COSIM_CHROOTS``, else ``/var/cache/apidsm-cosim/chroots``).

Each machine is one name and what it holds:

- ``bookworm-bare``: Debian 12 (glibc 2.36) with no Python at all, for self-contained FMUs;
- ``trixie-libpython``: Debian 13 (glibc 2.41) with only Debian's ``libpython3.13`` (no python3
  program, no .pyc in its standard library), for default FMUs;
- ``bullseye``: Debian 11 (glibc 2.31) with Debian's ``libpython3.9``, too old a Python for ours;
- ``jammy-bare``: Ubuntu 22.04 (glibc 2.35, the glibc a self-contained FMU of CI's CPython asks
  for exactly) with no Python, from Ubuntu's archive, checked with Ubuntu's keyring (its package's
  SHA-256 pinned here, as jammy's index lists it);
- ``arm64-bookworm``: Debian 12 for aarch64 with Debian's python3 and libpython3.11, and an
  FMPy-only venv at ``/opt/fmpy`` (FMPY, its aarch64 wheels fetched on this machine and installed
  inside without a network), run through qemu-user-static (binfmt).

``python tests/chroots.py NAME...`` makes them (``.ci/run`` does, before the tests); a test asks
``require(NAME)``, which skips with the reason where a machine is not there.  The hosts that run in
them are built with zig for glibc 2.17 and the machine's architecture (``native_hosts``), so the
same host source runs on every one.
"""
from __future__ import annotations

import os
import shutil
import subprocess
import sys
from contextlib import contextmanager
from pathlib import Path

CACHE = Path(os.environ.get("COSIM_CHROOTS", "/var/cache/apidsm-cosim/chroots"))
MIRROR = "http://deb.debian.org/debian"  # Debian's archive, which apt reaches here and in CI
UBUNTU = "http://archive.ubuntu.com/ubuntu"
UBUNTU_KEYRING = ("pool/main/u/ubuntu-keyring/ubuntu-keyring_2021.03.26_all.deb",
                  "0d0e7ed6b112f5d03eabf3c7eb01ebdacf9c57714b279e90495cfc58c8c4520f")  # Debian 12 packages no Ubuntu keyring

# name: (suite, architecture, the packages it holds beyond minbase)
MACHINES = {
    "bookworm-bare": ("bookworm", "amd64", ["libxml2", "zlib1g", "libicu72"]),
    "trixie-libpython": ("trixie", "amd64", ["libpython3.13", "libxml2", "zlib1g"]),
    "bullseye": ("bullseye", "amd64", ["libpython3.9", "zlib1g"]),
    "arm64-bookworm": ("bookworm", "arm64", ["python3", "libpython3.11", "python3-venv", "ca-certificates"]),
    "jammy-bare": ("jammy", "amd64", ["zlib1g"]),
}
ARCHITECTURE = {"amd64": "x86_64", "arm64": "aarch64"}
FMPY = "fmpy==0.3.32"  # the arm64 machine's FMPy-only venv
FMPY_VENV = "/opt/fmpy"


def root(name: str) -> Path:
    return CACHE / name


def why_not(name: str) -> str | None:
    """Why machine ``name`` cannot be used here, or None."""
    if os.geteuid() != 0:
        return "a chroot needs root"
    if not (root(name) / ".complete").exists():
        return f"the {name} chroot is not made ({root(name)}; python tests/chroots.py {name} makes it with debootstrap)"
    if MACHINES[name][1] == "arm64" and not Path("/proc/sys/fs/binfmt_misc/qemu-aarch64").exists():
        return "aarch64 programs do not run here: qemu-user-static's binfmt entry qemu-aarch64 is not registered"
    return None


def require(name: str) -> Path:
    import pytest

    reason = why_not(name)
    if reason:
        pytest.skip(reason)
    return root(name)


def make(name: str) -> None:
    """Make machine ``name`` unless it is made (a folder that is complete carries ``.complete``)."""
    suite, arch, packages = MACHINES[name]
    target = root(name)
    if (target / ".complete").exists():
        return
    if not shutil.which("debootstrap"):
        raise SystemExit("debootstrap is not installed (apt-get install debootstrap)")
    shutil.rmtree(target, ignore_errors=True)
    target.parent.mkdir(parents=True, exist_ok=True)
    source = ["--keyring", str(_ubuntu_keyring()), suite, str(target), UBUNTU] if suite == "jammy" else [suite, str(target), MIRROR]
    subprocess.run(["debootstrap", "--variant=minbase", f"--arch={arch}", f"--include={','.join(packages)}", *source],
                   check=True, stdout=subprocess.DEVNULL)
    if name == "trixie-libpython":  # the independent tools (fmusim, OMSimulator) link bookworm's libicu72
        _install_foreign_deb(target, "libicu72", "bookworm")
    if name == "arm64-bookworm":
        _fmpy_venv(target)
    subprocess.run(["chroot", str(target), "apt-get", "clean"], check=True)
    (target / ".complete").write_text(f"{suite} {arch} {' '.join(packages)}\n")


def _ubuntu_keyring() -> Path:
    """Ubuntu's archive keyring, from its package in Ubuntu's archive, the package's SHA-256 checked."""
    import hashlib
    import urllib.request

    keyring = CACHE / ".ubuntu-keyring" / "ubuntu-archive-keyring.gpg"
    if keyring.is_file():
        return keyring
    path, sha256 = UBUNTU_KEYRING
    with urllib.request.urlopen(f"{UBUNTU}/{path}", timeout=120) as response:
        package = response.read()
    if hashlib.sha256(package).hexdigest() != sha256:
        raise SystemExit(f"{UBUNTU}/{path} is not the package whose SHA-256 tests/chroots.py pins")
    work = keyring.parent
    work.mkdir(parents=True, exist_ok=True)
    (work / "ubuntu-keyring.deb").write_bytes(package)
    subprocess.run(["dpkg-deb", "-x", str(work / "ubuntu-keyring.deb"), str(work / "unpacked")], check=True)
    shutil.copy(work / "unpacked" / "usr" / "share" / "keyrings" / "ubuntu-archive-keyring.gpg", keyring)
    return keyring


def _install_foreign_deb(target: Path, package: str, suite: str) -> None:
    """Install ``package`` of another Debian ``suite`` into ``target``, from the archive."""
    work = CACHE / f".{package}-{suite}"
    if not any(work.glob("*.deb")):
        shutil.rmtree(work, ignore_errors=True)
        subprocess.run(["debootstrap", "--variant=minbase", "--download-only", f"--include={package}", suite, str(work), MIRROR],
                       check=True, stdout=subprocess.DEVNULL)
    deb = next((work / "var/cache/apt/archives").glob(f"{package}_*.deb"))
    shutil.copy(deb, target / "tmp" / deb.name)
    subprocess.run(["chroot", str(target), "dpkg", "-i", f"/tmp/{deb.name}"], check=True, stdout=subprocess.DEVNULL)
    (target / "tmp" / deb.name).unlink()


def _fmpy_venv(target: Path) -> None:
    """An FMPy-only venv in the arm64 machine: the wheels downloaded here for aarch64 and CPython
    3.11 (the machine's), installed inside from that folder alone."""
    wheels = target / "tmp" / "wheels"
    subprocess.run([sys.executable, "-m", "pip", "download", "--quiet", "--only-binary=:all:", "--platform", "manylinux2014_aarch64",
                    "--platform", "manylinux_2_28_aarch64", "--python-version", "3.11", "--implementation", "cp", FMPY, "-d", str(wheels)],
                   check=True)
    subprocess.run(["chroot", str(target), "/usr/bin/python3", "-m", "venv", FMPY_VENV], check=True)
    subprocess.run(["chroot", str(target), f"{FMPY_VENV}/bin/pip", "install", "--quiet", "--no-index", "--find-links", "/tmp/wheels", FMPY],
                   check=True)
    shutil.rmtree(wheels)


@contextmanager
def mounted(name: str, *folders: Path):
    """Machine ``name`` with /proc mounted (OMSimulator segfaults without it) and each of
    ``folders`` bound read-only at the same path inside; yields its root."""
    target = root(name)
    mounts, made = [], []
    try:
        subprocess.run(["mount", "-t", "proc", "proc", str(target / "proc")], check=True)
        mounts.append(target / "proc")
        for folder in folders:
            inside = target / str(Path(folder).absolute()).lstrip("/")  # the path the caller names, symlinks and all
            missing = inside
            while not missing.parent.exists():
                missing = missing.parent
            if not inside.exists():
                made.append(missing)
            inside.mkdir(parents=True, exist_ok=True)
            subprocess.run(["mount", "--bind", str(folder), str(inside)], check=True)
            subprocess.run(["mount", "-o", "remount,bind,ro", str(inside)], check=True)
            mounts.append(inside)
        yield target
    finally:
        for point in reversed(mounts):
            subprocess.run(["umount", "-l", str(point)], check=False)
        for folder in reversed(made):  # the mount points made above: the cached machine stays as it was
            if not _holds_files(folder):  # never through a mount that did not go
                shutil.rmtree(folder, ignore_errors=True)


def _holds_files(folder: Path) -> bool:
    return any(p.is_file() or p.is_symlink() for p in folder.rglob("*"))


def run(name: str, argv: list[str], cwd: str = "/tmp", env: dict[str, str] | None = None, timeout: float = 600,
        hide: tuple[str, ...] = ()) -> subprocess.CompletedProcess:
    """``argv`` inside machine ``name`` (mounted by the caller), started with nothing set but a
    plain PATH, HOME and ``env`` (as ``env -i``); ``hide``: paths inside it made empty for this
    run alone (a private mount namespace: a folder under a tmpfs, a file under /dev/null), as
    a machine without them."""
    plain = {"PATH": "/usr/local/bin:/usr/bin:/bin", "HOME": "/tmp", "LANG": "C.UTF-8", **(env or {})}
    command = ["chroot", str(root(name)), "/usr/bin/env", "-i", *(f"{k}={v}" for k, v in plain.items()),
               "/bin/sh", "-c", 'cd "$0" && exec "$@"', cwd, *argv]
    if hide:
        lines = []
        for path in hide:
            inside = root(name) / path.lstrip("/")
            lines.append(f"mount -t tmpfs none '{inside}'" if inside.is_dir() else f"mount --bind /dev/null '{inside}'")
        command = ["unshare", "-m", "--propagation", "private", "sh", "-c", "set -e\n" + "\n".join(lines) + '\nexec "$@"', "hide", *command]
    return subprocess.run(command, capture_output=True, text=True, timeout=timeout)


if __name__ == "__main__":
    for machine in sys.argv[1:] or list(MACHINES):
        print(f"chroot {machine}: {root(machine)}", flush=True)
        make(machine)
