/*
 * A native host that holds a Python of its own, as MATLAB (and so Simulink) can: it loads a
 * libpython privately (dlopen RTLD_LOCAL), starts it and runs Python code, then drives one FMU
 * exactly as fmi_host.c does (its main, included below), then runs Python code again, importing
 * extension modules it had not imported before, and finalizes its interpreter.
 *
 *   private_python_host LIBPYTHON UNZIPDIR MODEL_ID GUID STEPS STEP [p:VR=V] [i:VR=V] [o:VR]
 *
 * stdout: "host Python X.Y.Z before", fmi_host's lines, "host Python X.Y.Z after: [1.5] {"a": 1}"
 * (or "after: ImportError: ..." where its private libpython cannot load extension modules) and
 * "finalized 0".  Exit code: fmi_host's, or 3 when the host's own Python failed.
 */
#include <dlfcn.h>
#include <stdio.h>

#define main fmi_host_main
#include "fmi_host.c"
#undef main

typedef void (*InitializeEx)(int);
typedef int (*RunSimpleString)(const char *);
typedef void *(*SaveThread)(void);
typedef void (*RestoreThread)(void *);
typedef int (*FinalizeEx)(void);

#define BIND(type, name, symbol) type name = (type)dlsym(python, symbol); \
    if (!name) { fprintf(stderr, "the libpython lacks %s\n", symbol); return 3; }

int main(int argc, char **argv)
{
    if (argc < 7) { fprintf(stderr, "usage: %s LIBPYTHON UNZIPDIR MODEL_ID GUID STEPS STEP [...]\n", argv[0]); return 1; }
    void *python = dlopen(argv[1], RTLD_NOW | RTLD_LOCAL);
    if (!python) { fprintf(stderr, "dlopen: %s\n", dlerror()); return 3; }
    BIND(InitializeEx, initialize, "Py_InitializeEx")
    BIND(RunSimpleString, run, "PyRun_SimpleString")
    BIND(SaveThread, save, "PyEval_SaveThread")
    BIND(RestoreThread, restore, "PyEval_RestoreThread")
    BIND(FinalizeEx, finalize, "Py_FinalizeEx")
    initialize(0);
    if (run("import sys; print('host Python', sys.version.split()[0], 'before'); sys.stdout.flush()") != 0) return 3;
    void *state = save();  /* the host's Python idles while the FMU runs, as between MATLAB commands */
    fflush(stdout);
    int status = fmi_host_main(argc - 1, argv + 1);
    fflush(stdout);
    restore(state);
    if (run("import sys\n"
            "try:\n"
            "    import array, json\n"
            "    print('host Python', sys.version.split()[0], 'after:', array.array('d', [1.5]).tolist(), json.dumps({'a': 1}))\n"
            "except ImportError as e:\n"
            "    print('host Python', sys.version.split()[0], 'after: ImportError:', e)\n"
            "sys.stdout.flush()") != 0) return 3;
    printf("finalized %d\n", finalize());
    return status;
}
