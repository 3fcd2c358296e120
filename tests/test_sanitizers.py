"""The C libraries under AddressSanitizer and UndefinedBehaviorSanitizer: the fronts, the slave
library and the master's C loop compiled by the machine's gcc with both sanitizers
(cosim.toolchain.prebuilt.build_here), put in our FMUs in place of the shipped ones, and driven
as users drive them: every FMI call of both standards in a Python host (the cycles of
tests/test_leaks.py), the closed loop in a native host started with nothing set but the
sanitizer's own option, and the master's C loop writing its CSV.  A write past an allocation, a
read of freed memory, an overflow of a signed number or a misaligned access ends the process with
the sanitizer's report; a stack variable read before anything wrote it holds a pattern no run
survives; and the numbers must be the shipped libraries'.  What no test of the shipped build can
see (a heap block two bytes short that glibc's rounding hides, a leftover on the stack that
happens to be plausible) ends here."""
import os
import shutil
import subprocess
import sys
from pathlib import Path

import pytest
from fmi_helpers import with_binaries
from fmpy import read_model_description
from native_hosts import compile_host, fmpy_loop, native_loop
from test_leaks import PROBE

from cosim.toolchain import prebuilt
from cosim.toolchain.shim import MACHINE, PREBUILT, TARGETS

pytestmark = [pytest.mark.slow, pytest.mark.skipif(not sys.platform.startswith("linux"), reason="the sanitizer builds are Linux's")]

# and every stack variable that no code writes filled with a pattern (0xFE bytes): a read of one
# then shows (a time of -7e16 s, a string that runs off its array) where the shipped build's stack
# would hand over a plausible leftover
SANITIZE = ("-O1", "-g", "-fno-omit-frame-pointer", "-fsanitize=address,undefined", "-fno-sanitize-recover=all",
            "-ftrivial-auto-var-init=pattern")
# leaks are not asked for: an embedded interpreter keeps what it allocated until the process ends
ASAN_OPTIONS = "detect_leaks=0:abort_on_error=0:exitcode=86"
UBSAN_OPTIONS = "print_stacktrace=1:halt_on_error=1:exitcode=86"
REPORTS = ("ERROR: AddressSanitizer", "runtime error:", "ERROR: LeakSanitizer")


def _runtime() -> str:
    """The path of gcc's ASan runtime, which a host that is not built with it must preload."""
    if not shutil.which("gcc"):
        pytest.skip("the sanitizer builds need gcc (apt-get install gcc)")
    path = subprocess.run(["gcc", "-print-file-name=libasan.so"], capture_output=True, text=True).stdout.strip()
    if not os.path.isabs(path) or not Path(path).exists():
        pytest.skip("gcc has no AddressSanitizer runtime here (apt-get install libasan8)")
    return path


@pytest.fixture(scope="module")
def sanitized(tmp_path_factory) -> Path:
    """The libraries of today's sources, built with both sanitizers (laid out as the package)."""
    _runtime()
    out = tmp_path_factory.mktemp("sanitized")
    prebuilt.build_here(out, "gcc", SANITIZE)
    return out


def with_libraries(fmu: Path, libraries: Path, out: Path) -> Path:
    """A copy of ``fmu`` in ``out`` whose front and slave library for this machine are the ones
    under ``libraries``; nothing else of it changed."""
    target = TARGETS[f"{MACHINE}-linux"]
    lib = libraries / PREBUILT.relative_to(prebuilt.ROOT) / target.name  # as prebuilt.LIBRARIES lays them out
    md = read_model_description(str(fmu))
    version = 3 if md.fmiVersion.startswith("3") else 2
    stem = f"binaries/{target.folder(version)}/{md.coSimulation.modelIdentifier}"
    return with_binaries(fmu, out, {stem + target.suffix: (lib / target.front_file(version)).read_bytes(),
                                    f"{stem}.python{target.suffix}": (lib / target.slave_file).read_bytes()})


def sanitizer_environment(preload: str | None) -> dict[str, str]:
    env = {"ASAN_OPTIONS": ASAN_OPTIONS, "UBSAN_OPTIONS": UBSAN_OPTIONS}
    return {**env, "LD_PRELOAD": preload} if preload else env


def assert_clean(done: subprocess.CompletedProcess) -> None:
    found = [r for r in REPORTS if r in done.stderr]
    assert done.returncode == 0 and not found, f"exit {done.returncode}, {found}:\n{done.stderr[-6000:]}"


def test_every_fmi_call_of_both_standards_in_a_python_host(sanitized, toy_fmus, toy_fmus3, fmus, fmus3, tmp_path):
    """The cycles of the leak test (instantiations refused and made, the slow and the fast path,
    states saved, serialized, restored and freed, a buffer too small, the log with a '%'), twice,
    for toy FMUs and a paper FMU of both standards, all alive in one process."""
    chosen = [f[name] for f in (toy_fmus, toy_fmus3) for name in ("Chatty", "Gain", "Integrator")]
    chosen += [fmus["APIDSMController"], fmus3["TwoLinkArm"]]
    copies = [with_libraries(path, sanitized, tmp_path / f"{i}") for i, path in enumerate(chosen)]
    env = {"PATH": os.environ["PATH"], **sanitizer_environment(_runtime())}
    done = subprocess.run([sys.executable, "-I", "-c", PROBE, "2", *map(str, copies)], cwd=tmp_path, env=env,
                          capture_output=True, text=True, timeout=600)
    assert_clean(done)


@pytest.mark.parametrize("thread", ["main", "other"])
def test_the_closed_loop_in_a_native_host_with_nothing_set(sanitized, fmus, tmp_path, thread, monkeypatch):
    """tests/native/loop_host.c built with the sanitizers too, started with only their option set:
    the FMUs start the machine's Python themselves (python_find_posix.inc, python_host.inc), run
    the paper's loop through the payload's pick-up, twice in one process, and give FMPy's numbers."""
    _runtime()
    monkeypatch.setenv("CC", "gcc " + " ".join(SANITIZE))
    host = compile_host(tmp_path, "loop_host")
    plant, ctrl = (with_libraries(fmus[name], sanitized, tmp_path / name) for name in ("TwoLinkArm", "APIDSMController"))
    rows, done = native_loop(host, plant, ctrl, loops=2, thread=thread, env=sanitizer_environment(None), steps=600)
    assert_clean(done)
    expected = fmpy_loop(fmus["TwoLinkArm"], fmus["APIDSMController"], steps=600)
    assert rows == [expected, expected]


MASTER = """
import runpy, sys
from pathlib import Path
import cosim.master.native as native
native.LIBRARY_FOLDER = Path(sys.argv[1])
sys.argv = ["cosim", *sys.argv[2:]]
runpy.run_module("cosim", run_name="__main__")
"""


def test_the_masters_c_loop_and_its_csv_writer(sanitized, fmus, tmp_path):
    """The paper's run (C loop, a step watchdog reading when each step began, the CSV formatter)
    on the sanitized loop library and FMUs writes the shipped build's file byte for byte."""
    fmu_dir = tmp_path / "fmus"
    for path in fmus.values():
        with_libraries(path, sanitized, fmu_dir)
    args = ["run", "--stop-time", "1", "--step-timeout", "60", "--quiet", "--fmu-dir"]  # the watchdog reads the steps' starts
    env = {"PATH": os.environ["PATH"], **sanitizer_environment(_runtime())}
    done = subprocess.run([sys.executable, "-c", MASTER, str(sanitized / "master" / "native" / "lib"), *args, str(fmu_dir),
                           "--output", str(tmp_path / "sanitized.csv")], cwd=tmp_path, env=env, capture_output=True, text=True,
                          timeout=600)
    assert_clean(done)
    shipped = subprocess.run([sys.executable, "-m", "cosim", *args, str(Path(next(iter(fmus.values()))).parent), "--output",
                              str(tmp_path / "shipped.csv")], cwd=tmp_path, capture_output=True, text=True, timeout=600)
    assert shipped.returncode == 0, shipped.stderr
    assert (tmp_path / "sanitized.csv").read_bytes() == (tmp_path / "shipped.csv").read_bytes()
