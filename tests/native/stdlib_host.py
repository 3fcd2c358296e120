"""A Python FMI host that needs nothing but the standard library (ctypes), for running an FMU in
an interpreter where neither this project nor FMPy is installed (``python -I -S``).

    python -I -S stdlib_host.py UNZIPDIR MODEL_ID GUID STEPS STEP [p:VR=V ...] [i:VR=V ...] [o:VR ...]

Same arguments and output as fmi_host.c: one line per communication point, %.17g.
"""
import ctypes
import sys

LOGGER = ctypes.CFUNCTYPE(None, ctypes.c_void_p, ctypes.c_char_p, ctypes.c_int, ctypes.c_char_p, ctypes.c_char_p)
ALLOCATE = ctypes.CFUNCTYPE(ctypes.c_void_p, ctypes.c_size_t, ctypes.c_size_t)
FREE = ctypes.CFUNCTYPE(None, ctypes.c_void_p)


class Callbacks(ctypes.Structure):
    _fields_ = [("logger", LOGGER), ("allocateMemory", ALLOCATE), ("freeMemory", FREE),
                ("stepFinished", ctypes.c_void_p), ("componentEnvironment", ctypes.c_void_p)]


def main(argv):
    unzip, model, guid, steps, h = argv[1], argv[2], argv[3], int(argv[4]), float(argv[5])
    lib = ctypes.CDLL(f"{unzip}/binaries/linux64/{model}.so")
    libc = ctypes.CDLL(None)
    libc.calloc.restype = ctypes.c_void_p
    libc.calloc.argtypes = [ctypes.c_size_t, ctypes.c_size_t]
    libc.free.argtypes = [ctypes.c_void_p]
    callbacks = Callbacks(LOGGER(lambda env, inst, status, cat, msg: sys.stderr.write(f"[{status}] {msg.decode()}\n")),
                          ALLOCATE(libc.calloc), FREE(libc.free), None, None)
    lib.fmi2Instantiate.restype = ctypes.c_void_p
    lib.fmi2Instantiate.argtypes = [ctypes.c_char_p, ctypes.c_int, ctypes.c_char_p, ctypes.c_char_p,
                                    ctypes.POINTER(Callbacks), ctypes.c_int, ctypes.c_int]
    c = ctypes.c_void_p(lib.fmi2Instantiate(b"stdlib", 1, guid.encode(), f"file://{unzip}/resources".encode(),
                                            ctypes.byref(callbacks), 0, 0))
    if not c.value:
        sys.exit("fmi2Instantiate returned NULL")

    def check(status, what):
        if status > 1:
            sys.exit(f"{what} returned status {status}")

    def reals(pairs):
        return (ctypes.c_uint * len(pairs))(*[vr for vr, _ in pairs]), len(pairs), (ctypes.c_double * len(pairs))(*[v for _, v in pairs])

    lib.fmi2SetupExperiment.argtypes = [ctypes.c_void_p, ctypes.c_int, ctypes.c_double, ctypes.c_double, ctypes.c_int, ctypes.c_double]
    lib.fmi2DoStep.argtypes = [ctypes.c_void_p, ctypes.c_double, ctypes.c_double, ctypes.c_int]
    parameters = [(int(a[2:].split("=")[0]), float(a.split("=")[1])) for a in argv[6:] if a.startswith("p:")]
    inputs = [(int(a[2:].split("=")[0]), float(a.split("=")[1])) for a in argv[6:] if a.startswith("i:")]
    outputs = [(int(a[2:]), 0.0) for a in argv[6:] if a.startswith("o:")]
    check(lib.fmi2SetupExperiment(c, 0, 0.0, 0.0, 1, steps * h), "fmi2SetupExperiment")
    check(lib.fmi2EnterInitializationMode(c), "fmi2EnterInitializationMode")
    if parameters:
        check(lib.fmi2SetReal(c, *reals(parameters)), "fmi2SetReal")
    check(lib.fmi2ExitInitializationMode(c), "fmi2ExitInitializationMode")
    set_in, get_out = reals(inputs), reals(outputs)
    for k in range(steps + 1):
        t = k * h
        if inputs:
            check(lib.fmi2SetReal(c, *set_in), "fmi2SetReal")
        check(lib.fmi2GetReal(c, *get_out), "fmi2GetReal")
        print(" ".join(f"{v:.17g}" for v in [t, *get_out[2]]))
        if k < steps:
            check(lib.fmi2DoStep(c, t, h, 1), "fmi2DoStep")
    check(lib.fmi2Terminate(c), "fmi2Terminate")
    lib.fmi2FreeInstance(c)


if __name__ == "__main__":
    main(sys.argv)
