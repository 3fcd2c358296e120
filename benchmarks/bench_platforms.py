"""What the prebuilt libraries cost and give on other machines: the install, the wheel, the first
instantiation in real Debian userlands (tests/chroots.py), and aarch64 against x86_64.

    python benchmarks/bench_platforms.py [--repeat 7] [--json FILE]   (as root, the chroots made)

install from source    a new venv, ``pip install`` of a copy of the project (pip's cache as it is:
                       the dependencies' download is not ours), and the developers' rebuild of every
                       library: ``pip install ziglang==<pin>`` without pip's cache (the toolchain's
                       download) and ``python -m cosim.toolchain.prebuilt``
wheel                  ``pip wheel --no-deps .``: its size, and the libraries' share of it
first instantiation    the whole process of tests/native/fmi_host.c (built by zig for glibc 2.17),
                       started with nothing set inside each chroot, that loads the plant FMU,
                       instantiates and initializes it and reads its outputs once; medians over
                       --repeat runs, the variants interleaved run by run:
                         bookworm, no Python        the self-contained FMU
                         trixie, libpython only     the default FMU: no bytecode at all (the
                                                    cache turned off), the second start with the
                                                    user's bytecode cache, and the same machine
                                                    with its standard library's .pyc (compiled by
                                                    pyenv's CPython 3.13, bound over it)
                         arm64 bookworm (qemu)      the default FMI 2.0 FMU for aarch64 (emulated:
                                                    a figure of this machine, not of an ARM board)
aarch64 vs x86_64      the paper's closed loop over 10 s in a C host on each: the largest
                       difference of q and of tau
"""
from __future__ import annotations

import argparse
import json
import os
import shutil
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

HERE = Path(__file__).resolve().parent
ROOT = HERE.parent
sys.path.insert(0, str(ROOT))
sys.path.insert(0, str(ROOT / "tests"))

import chroots  # noqa: E402
import machines  # noqa: E402
import numpy as np  # noqa: E402
from fmpy import extract, read_model_description  # noqa: E402
from native_hosts import compile_host, fmpy_loop, native_loop  # noqa: E402
from test_chroots import in_chroot  # noqa: E402
from test_no_compiler import project_copy  # noqa: E402

from cosim.toolchain.build import build_all  # noqa: E402
from cosim.toolchain.prebuilt import ZIG_VERSION  # noqa: E402


def timed(argv, **kwargs) -> float:
    start = time.perf_counter()
    subprocess.run(argv, check=True, capture_output=True, **kwargs)
    return time.perf_counter() - start


def install_figures(work: Path) -> dict[str, float]:
    source = project_copy(work / "source")
    base = getattr(sys, "_base_executable", sys.executable)
    subprocess.run([base, "-m", "venv", str(work / "venv")], check=True)
    pip = [str(work / "venv" / "bin" / "python"), "-m", "pip", "install", "--quiet"]
    figures = {"install from source [s]": timed([*pip, str(source)])}
    subprocess.run([base, "-m", "venv", str(work / "zig")], check=True)
    figures["ziglang download and install [s]"] = timed([str(work / "zig" / "bin" / "python"), "-m", "pip", "install", "--quiet",
                                                         "--no-cache-dir", f"ziglang=={ZIG_VERSION}"])
    figures["rebuild of every library [s]"] = timed([sys.executable, "-m", "cosim.toolchain.prebuilt", "--check"], cwd=ROOT)
    subprocess.run([base, "-m", "pip", "wheel", "--quiet", "--no-deps", str(source), "-w", str(work / "wheel")], check=True)
    (wheel,) = (work / "wheel").glob("*.whl")
    import zipfile

    libraries = sum(i.compress_size for i in zipfile.ZipFile(wheel).infolist() if i.filename.endswith(".so"))
    figures["wheel [MB]"] = wheel.stat().st_size / 1e6
    figures["of which the prebuilt libraries, zipped [MB]"] = libraries / 1e6
    return figures


def start_argv(host: Path, unzipped: str, fmu: Path) -> list[str]:
    md = read_model_description(str(fmu))
    return [str(host), unzipped, md.coSimulation.modelIdentifier, md.guid, "0", "0.001", "o:0"]


def chroot_start(name: str, host: Path, fmu: Path, env=None, bind=()) -> float:
    """One whole process of ``host`` on ``fmu`` inside chroot ``name`` (mounted around it)."""
    unzipped = extract(str(fmu))
    try:
        with chroots.mounted(name, host.parent, Path(unzipped)):
            for source, target in bind:
                subprocess.run(["mount", "--bind", str(source), str(chroots.root(name) / target)], check=True)
            try:
                start = time.perf_counter()
                done = chroots.run(name, start_argv(host, unzipped, fmu), cwd=unzipped, env=env)
                elapsed = time.perf_counter() - start
            finally:
                for _, target in bind:
                    subprocess.run(["umount", str(chroots.root(name) / target)], check=False)
        if done.returncode != 0:
            raise RuntimeError(f"{name}: {done.stderr[-2000:]}")
        return elapsed
    finally:
        shutil.rmtree(unzipped, ignore_errors=True)


def compiled_stdlib(work: Path) -> Path | None:
    """trixie's standard library with its .pyc, compiled by pyenv's CPython 3.13, or None."""
    prefix = machines.python_prefix("3.13")
    if prefix is None:
        return None
    copy = work / "python3.13"
    shutil.copytree(chroots.root("trixie-libpython") / "usr/lib/python3.13", copy, symlinks=True)
    subprocess.run([str(prefix / "bin" / "python3.13"), "-m", "compileall", "-q", "-j0", str(copy)], check=False, capture_output=True)
    return copy


def start_figures(work: Path, repeat: int) -> dict[str, float]:
    hosts = {arch: compile_host(work, "fmi_host", arch) for arch in ("x86_64", "aarch64")}
    fmus = {"default": build_all(work / "default", names=("TwoLinkArm",))[0],
            "self-contained": build_all(work / "self-contained", names=("TwoLinkArm",), self_contained=True)[0],
            "aarch64": build_all(work / "aarch64", names=("TwoLinkArm",), arch="aarch64")[0]}
    home = chroots.root("trixie-libpython") / "tmp" / "bench-home"
    stdlib = compiled_stdlib(work)
    variants = {}
    if chroots.why_not("bookworm-bare") is None:
        variants["bookworm, no Python: self-contained [ms]"] = lambda: chroot_start("bookworm-bare", hosts["x86_64"], fmus["self-contained"])
    if chroots.why_not("trixie-libpython") is None:
        off = {"HOME": "/tmp/bench-home", "PYTHONDONTWRITEBYTECODE": "1"}
        variants["trixie, libpython only: no bytecode [ms]"] = lambda: chroot_start("trixie-libpython", hosts["x86_64"], fmus["default"], off)

        def cached():
            chroot_start("trixie-libpython", hosts["x86_64"], fmus["default"], {"HOME": "/tmp/bench-home"})  # the first start fills it
            return chroot_start("trixie-libpython", hosts["x86_64"], fmus["default"], {"HOME": "/tmp/bench-home"})

        variants["trixie, libpython only: second start, the user's cache [ms]"] = cached
        if stdlib is not None:
            variants["trixie with the standard library's .pyc [ms]"] = lambda: chroot_start(
                "trixie-libpython", hosts["x86_64"], fmus["default"], off, bind=[(stdlib, "usr/lib/python3.13")])
    if chroots.why_not("arm64-bookworm") is None:
        variants["arm64 bookworm under qemu: default [ms]"] = lambda: chroot_start("arm64-bookworm", hosts["aarch64"], fmus["aarch64"])
    times = {name: [] for name in variants}
    for _ in range(repeat):
        for name, run in variants.items():
            shutil.rmtree(home, ignore_errors=True)
            home.mkdir(parents=True)
            times[name].append(run() * 1e3)
    shutil.rmtree(home, ignore_errors=True)
    figures = {name: statistics.median(t) for name, t in times.items()}
    cached_key, compiled_key = "trixie, libpython only: second start, the user's cache [ms]", "trixie with the standard library's .pyc [ms]"
    if cached_key in figures and compiled_key in figures:
        figures["second start with the cache / start with the .pyc"] = figures[cached_key] / figures[compiled_key]
    return figures


def arm_figures(work: Path) -> dict[str, float]:
    if chroots.why_not("arm64-bookworm") is not None:
        return {}
    host = compile_host(work, "loop_host", "aarch64")
    arm = {p.stem: p for p in build_all(work / "arm-loop", names=("TwoLinkArm", "APIDSMController"), arch="aarch64")}
    x86 = {p.stem: p for p in build_all(work / "x86-loop", names=("TwoLinkArm", "APIDSMController"))}
    rows, done = native_loop(host, arm["TwoLinkArm"], arm["APIDSMController"], runner=in_chroot("arm64-bookworm"), steps=10_000)
    if done.returncode != 0:
        raise RuntimeError(done.stderr[-2000:])
    ours, reference = np.array(rows[0]), np.array(fmpy_loop(x86["TwoLinkArm"], x86["APIDSMController"], steps=10_000))
    return {"aarch64 vs x86_64 over 10 s: largest |q difference| [rad]": float(np.max(np.abs(ours[:, 1:3] - reference[:, 1:3]))),
            "aarch64 vs x86_64 over 10 s: largest |tau difference| [N m]": float(np.max(np.abs(ours[:, 5:] - reference[:, 5:]))),
            "rows bit-identical [of 10001]": float(np.sum(np.all(ours == reference, axis=1)))}


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeat", type=int, default=7)
    parser.add_argument("--json", help="write the figures here too")
    args = parser.parse_args(argv)
    if os.geteuid() != 0:
        raise SystemExit("the chroots need root")
    figures = {}
    with tempfile.TemporaryDirectory(prefix="bench-platforms-") as work:
        work = Path(work)
        (work / "install").mkdir()
        figures.update(install_figures(work / "install"))
        figures.update(start_figures(work, args.repeat))
        figures.update(arm_figures(work))
    width = max(map(len, figures))
    for name, value in figures.items():
        print(f"{name:<{width}}  {value:.3g}")
    if args.json:
        Path(args.json).write_text(json.dumps(figures, indent=2) + "\n")
    return 0


if __name__ == "__main__":
    sys.exit(main())
