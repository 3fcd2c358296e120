"""The hot loop in C (loop.c), prebuilt for each Linux architecture and for Windows
(cosim/toolchain/prebuilt.py) and shipped in the package as ``lib/<arch>-linux/loop.so`` and
``lib/x86_64-windows/loop.dll``.

``library()`` gives the loaded library, or None with the reason where the package has none for
this machine (macOS, another architecture) or it does not load; the master then runs its
Python loop, which makes the same calls with the same results.  Nothing is compiled at run time.
"""
from __future__ import annotations

import ctypes
from pathlib import Path

SOURCE = Path(__file__).with_name("loop.c")

# why cosim_run_block returned (loop.c's enum; tests/test_native_loop.py compares them)
BLOCK_FULL, DONE, STOPPED, TRANSFER_FAILED, NOT_FINITE, STEP_FAILED = range(6)
RETURNED_EARLY = -1  # STEP_FAILED's status when fmi3DoStep returned early (loop.c's define)
TERMINATE_ASKED = -2  # STEP_FAILED's status when fmi3DoStep succeeded and asked to end the simulation (loop.c's define)

TRANSFER = ctypes.CFUNCTYPE(ctypes.c_int, ctypes.c_void_p, ctypes.POINTER(ctypes.c_uint), ctypes.c_size_t,
                            ctypes.POINTER(ctypes.c_double))
STEP = ctypes.CFUNCTYPE(ctypes.c_int, ctypes.c_void_p, ctypes.c_double, ctypes.c_double, ctypes.c_int)


TRANSFER3 = ctypes.CFUNCTYPE(ctypes.c_int, ctypes.c_void_p, ctypes.POINTER(ctypes.c_uint), ctypes.c_size_t,
                             ctypes.POINTER(ctypes.c_double), ctypes.c_size_t)
STEP3 = ctypes.CFUNCTYPE(ctypes.c_int, ctypes.c_void_p, ctypes.c_double, ctypes.c_double, ctypes.c_bool,
                         ctypes.POINTER(ctypes.c_bool), ctypes.POINTER(ctypes.c_bool), ctypes.POINTER(ctypes.c_bool),
                         ctypes.POINTER(ctypes.c_double))


class Op(ctypes.Structure):
    _fields_ = [("is_get", ctypes.c_int), ("f", ctypes.c_void_p), ("c", ctypes.c_void_p),
                ("vr", ctypes.c_void_p), ("n", ctypes.c_size_t), ("values", ctypes.c_void_p), ("slots", ctypes.c_void_p),
                ("fmi3", ctypes.c_int), ("nvalues", ctypes.c_size_t)]


class Stepper(ctypes.Structure):
    _fields_ = [("f", ctypes.c_void_p), ("c", ctypes.c_void_p), ("fmi3", ctypes.c_int), ("event", ctypes.c_void_p),
                ("terminate", ctypes.c_void_p), ("early", ctypes.c_void_p), ("last", ctypes.c_void_p)]


class Control(ctypes.Structure):
    _fields_ = [("stop", ctypes.c_int), ("seq", ctypes.c_uint), ("running", ctypes.c_int), ("running_t", ctypes.c_double),
                ("running_since", ctypes.c_double), ("rows_done", ctypes.c_long), ("what", ctypes.c_int),
                ("index", ctypes.c_int), ("status", ctypes.c_int), ("k", ctypes.c_long)]


class Loop(ctypes.Structure):
    """One run, as cosim_run_block takes it."""

    _fields_ = [("ops", ctypes.c_void_p), ("nops", ctypes.c_int), ("steppers", ctypes.c_void_p), ("nsteppers", ctypes.c_int),
                ("slots", ctypes.c_void_p), ("record", ctypes.c_void_p), ("nrecord", ctypes.c_int), ("rows", ctypes.c_void_p),
                ("capacity", ctypes.c_long), ("k0", ctypes.c_long), ("n", ctypes.c_long), ("t0", ctypes.c_double), ("h", ctypes.c_double),
                ("watch", ctypes.c_int), ("resume", ctypes.c_int), ("ctl", ctypes.c_void_p)]


_loaded: tuple | None = None
_csv: list = []  # [the CSV formatter, or None], once looked up


def architecture() -> str:
    """This machine's processor as the libraries' folders name it: x86_64, aarch64 (Windows and
    macOS say AMD64 and arm64), or what the system says."""
    import platform

    machine = platform.machine().lower()
    return {"amd64": "x86_64", "arm64": "aarch64"}.get(machine, machine)


def _machine() -> str:
    """This machine's folder of prebuilt libraries (cosim/toolchain/shim.py's naming), or ""."""
    import sys

    if sys.platform.startswith("linux"):
        return f"{architecture()}-linux"
    return f"{architecture()}-windows" if sys.platform == "win32" else ""


LIBRARY_FOLDER = Path(__file__).with_name("lib")


def library():
    """(the loaded library or None, why not) - built and loaded once per process."""
    global _loaded
    if _loaded is None:
        _loaded = _load()
    return _loaded


def csv_rows():
    """loop.c's cosim_csv_rows, called with the GIL held (it calls CPython's own float
    formatting), with CPython's PyOS_double_to_string and PyMem_Free bound: a function of
    (rows, nrows, width, k0, t0, h, start, step, places, out, capacity); or None without the
    C loop's library."""
    if not _csv:
        run, _ = library()
        if run is None:
            _csv.append(None)
        else:
            function = declared_csv_rows(run._library_path)
            repr_, release = (ctypes.cast(getattr(ctypes.pythonapi, name), ctypes.c_void_p).value
                              for name in ("PyOS_double_to_string", "PyMem_Free"))
            _csv.append(lambda *args: function(*args, repr_, release))
    return _csv[0]


def declared_csv_rows(path: str):
    """cosim_csv_rows of the C loop's library at ``path``, declared; called with the GIL held
    (PyDLL: it calls CPython's float formatting)."""
    function = ctypes.PyDLL(path).cosim_csv_rows
    function.restype = ctypes.c_long
    function.argtypes = [ctypes.c_void_p, ctypes.c_long, ctypes.c_int, ctypes.c_long, ctypes.c_double, ctypes.c_double,
                         ctypes.c_longlong, ctypes.c_longlong, ctypes.c_int, ctypes.c_void_p, ctypes.c_long,
                         ctypes.c_void_p, ctypes.c_void_p]
    return function


def _load():
    platform = _machine()
    target = LIBRARY_FOLDER / platform / ("loop.dll" if platform.endswith("-windows") else "loop.so")
    if not platform or not target.is_file():
        import platform as system
        import sys

        return None, f"the package has no C loop for this machine ({sys.platform} {system.machine()})"
    try:
        lib = ctypes.CDLL(str(target))
    except OSError as exc:
        return None, f"the C loop does not load: {exc}"
    run = lib.cosim_run_block
    run.restype = ctypes.c_long
    run.argtypes = [ctypes.POINTER(Loop)]
    run._library_path = str(target)
    lib.cosim_rows_done.restype, lib.cosim_rows_done.argtypes = ctypes.c_long, [ctypes.POINTER(Control)]
    lib.cosim_running.restype = ctypes.c_int
    lib.cosim_running.argtypes = [ctypes.POINTER(Control), ctypes.POINTER(ctypes.c_double), ctypes.POINTER(ctypes.c_double)]
    lib.cosim_stop.restype, lib.cosim_stop.argtypes = None, [ctypes.POINTER(Control)]
    _threads.update(rows_done=lib.cosim_rows_done, running=lib.cosim_running, stop=lib.cosim_stop)
    return run, ""


# What another thread reads or asks of a running loop, through loop.c's atomics (its functions,
# once the library is loaded: a Control exists only then).
_threads: dict = {}


def rows_done(control: Control) -> int:
    """The rows of the current block complete in the buffer (load-acquire: each row whole)."""
    return _threads["rows_done"](ctypes.byref(control))


def running(control: Control) -> tuple[int, float, float]:
    """(index of the component stepping or -1, its time, its monotonic start), read as one."""
    t, since = ctypes.c_double(), ctypes.c_double()
    j = _threads["running"](ctypes.byref(control), ctypes.byref(t), ctypes.byref(since))
    return j, t.value, since.value


def request_stop(control: Control) -> None:
    """Ask the loop to end after the row of the current point (store-release)."""
    _threads["stop"](ctypes.byref(control))


def address(function, prototype, keep: list) -> int:
    """The C address of ``function``: a ctypes function's own, or that of a callback made for a
    Python callable standing in for one (a model exchange component's integration, a test's
    spy), which gets its arguments as ctypes objects again, as the raw functions take them (the
    callback is kept alive in ``keep``)."""
    if isinstance(function, ctypes._CFuncPtr):
        return ctypes.cast(function, ctypes.c_void_p).value
    kinds = prototype._argtypes_

    def adapter(*args):
        return function(*(kind(a) if kind in _SIMPLE else a for kind, a in zip(kinds, args)))

    callback = prototype(adapter)
    keep.append(callback)
    return ctypes.cast(callback, ctypes.c_void_p).value


_SIMPLE = (ctypes.c_void_p, ctypes.c_size_t, ctypes.c_double)
