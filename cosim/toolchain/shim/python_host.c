/*
 * What both front libraries share (status_shim.c for FMI 2.0, fmi3_shim.c for FMI 3.0; each
 * includes this file): bringing the Python the model runs in into the process, one interpreter
 * per process and one thread state per host thread, and loading the slave library
 * (python_slave.c, shipped as <modelIdentifier>.python.so beside the front library), whose FMI
 * 2.0 functions both fronts call.  See status_shim.c for the rules.
 */
#define _GNU_SOURCE
#include <dlfcn.h>
#include <gnu/libc-version.h>
#include <link.h>
#include <pthread.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>
#include <wchar.h>

#include "fmi2Functions.h"
#include "python_build.h"

#define OLDEST_MINOR 10  /* the stable ABI python_slave.c is built for */
#define NEWEST_MINOR 19  /* the newest version looked for */
#if defined(__aarch64__)
#define MULTIARCH_LIB "/usr/lib/aarch64-linux-gnu"
#else
#define MULTIARCH_LIB "/usr/lib/x86_64-linux-gnu"
#endif

static void *inner_lib = NULL;
static int live_instances = 0;  /* the slave library is unloaded with the last instance */
static pthread_mutex_t lib_lock = PTHREAD_MUTEX_INITIALIZER;

/* Every FMI 2.0 co-simulation function of the slave library, as one list: declared and bound from it. */
#define FMI2_FUNCTIONS(X) \
    X(fmi2GetTypesPlatform) \
    X(fmi2GetVersion) \
    X(fmi2SetDebugLogging) \
    X(fmi2Instantiate) \
    X(fmi2FreeInstance) \
    X(fmi2SetupExperiment) \
    X(fmi2EnterInitializationMode) \
    X(fmi2ExitInitializationMode) \
    X(fmi2Terminate) \
    X(fmi2Reset) \
    X(fmi2GetReal) \
    X(fmi2GetInteger) \
    X(fmi2GetBoolean) \
    X(fmi2GetString) \
    X(fmi2SetReal) \
    X(fmi2SetInteger) \
    X(fmi2SetBoolean) \
    X(fmi2SetString) \
    X(fmi2GetFMUstate) \
    X(fmi2SetFMUstate) \
    X(fmi2FreeFMUstate) \
    X(fmi2SerializedFMUstateSize) \
    X(fmi2SerializeFMUstate) \
    X(fmi2DeSerializeFMUstate) \
    X(fmi2GetDirectionalDerivative) \
    X(fmi2SetRealInputDerivatives) \
    X(fmi2GetRealOutputDerivatives) \
    X(fmi2DoStep) \
    X(fmi2CancelStep) \
    X(fmi2GetStatus) \
    X(fmi2GetRealStatus) \
    X(fmi2GetIntegerStatus) \
    X(fmi2GetBooleanStatus) \
    X(fmi2GetStringStatus)

#define INNER(name) static name##TYPE *inner_##name = NULL;
FMI2_FUNCTIONS(INNER)
#undef INNER

/* -- What this FMU knows of its build ------------------------------------------------------- */

/* The library is the same prebuilt file in every FMU; what differs per build is written by the
 * build into <modelIdentifier>.python.cfg beside it (BUILD_SUFFIX), one "key=value" a line:
 * self_contained (1: run only the Python the FMU carries), python_minor (the build's CPython,
 * looked for first) and python_library (the build's libpython; for a self-contained FMU the one
 * it carries, relative to this folder).  Without the file: a default FMU of no preferred version. */
static struct {
    int read;
    int self_contained;
    int minor;
    char library[4096];
    char glibc_floor[32];  /* a self-contained FMU: the newest glibc its carried Python needs */
} build;

/* The folder of this library (the FMU's binaries/<platform>), without the trailing slash. */
static int own_folder(char *folder, size_t size)
{
    Dl_info info;
    if (!dladdr((void *)&own_folder, &info) || !info.dli_fname) return 0;
    snprintf(folder, size, "%s", info.dli_fname);
    char *slash = strrchr(folder, '/');
    if (!slash) return 0;
    *slash = '\0';
    return 1;
}

static void read_build(void)
{
    if (build.read) return;
    build.read = 1;
    build.minor = -1;
    Dl_info info;
    if (!dladdr((void *)&read_build, &info) || !info.dli_fname) return;
    size_t n = strlen(info.dli_fname);
    if (n < 3 || strcmp(info.dli_fname + n - 3, ".so") != 0) return;
    char path[4200];
    snprintf(path, sizeof path, "%.*s" BUILD_SUFFIX, (int)(n - 3), info.dli_fname);
    FILE *file = fopen(path, "r");
    if (!file) return;
    char line[4200];
    while (fgets(line, sizeof line, file)) {
        line[strcspn(line, "\r\n")] = '\0';
        char *value = strchr(line, '=');
        if (line[0] == '#' || !value) continue;
        *value++ = '\0';
        if (strcmp(line, "self_contained") == 0) build.self_contained = atoi(value) == 1;
        else if (strcmp(line, "python_minor") == 0) build.minor = atoi(value);
        else if (strcmp(line, "python_library") == 0) snprintf(build.library, sizeof build.library, "%s", value);
        else if (strcmp(line, "glibc_floor") == 0) snprintf(build.glibc_floor, sizeof build.glibc_floor, "%s", value);
    }
    fclose(file);
}

/* "2.31" -> 2031; 0 for what is not a version. */
static long version_number(const char *text)
{
    int major = 0, minor = 0;
    return sscanf(text, "%d.%d", &major, &minor) == 2 ? major * 1000L + minor : 0;
}

/* -- Python for the process ------------------------------------------------------------------ */

/* The few C-API functions this library calls, bound with dlsym: it links against no libpython,
 * so it loads in any host. */
static struct {
    int (*IsInitialized)(void);
    void (*InitializeEx)(int);
    void *(*SaveThread)(void);
    void *(*GetThisThreadState)(void);
    int (*GILStateEnsure)(void);
    const char *(*GetVersion)(void);
    void (*SetPythonHome)(const wchar_t *);  /* deprecated since 3.11, present to 3.13 at least */
    int (*RunString)(const char *, void *);   /* PyRun_SimpleStringFlags */
} py;
static void *python_handle = NULL;  /* where py was bound from */
static int python_ready = 0;

static int bind_python(void *handle)
{
    python_handle = handle;
    py.IsInitialized = (int (*)(void))dlsym(handle, "Py_IsInitialized");
    py.InitializeEx = (void (*)(int))dlsym(handle, "Py_InitializeEx");
    py.SaveThread = (void *(*)(void))dlsym(handle, "PyEval_SaveThread");
    py.GetThisThreadState = (void *(*)(void))dlsym(handle, "PyGILState_GetThisThreadState");
    py.GILStateEnsure = (int (*)(void))dlsym(handle, "PyGILState_Ensure");
    py.GetVersion = (const char *(*)(void))dlsym(handle, "Py_GetVersion");
    py.SetPythonHome = (void (*)(const wchar_t *))dlsym(handle, "Py_SetPythonHome");
    py.RunString = (int (*)(const char *, void *))dlsym(handle, "PyRun_SimpleStringFlags");
    return py.IsInitialized && py.InitializeEx && py.SaveThread && py.GetThisThreadState && py.GILStateEnsure && py.GetVersion;
}

static void append(char *buffer, size_t size, const char *format, ...)
{
    size_t used = strlen(buffer);
    if (used + 1 >= size) return;
    va_list args;
    va_start(args, format);
    vsnprintf(buffer + used, size - used, format, args);
    va_end(args);
}

/* The minor version of the bound interpreter ("3.12.1 (main, ...)" -> 12), or -1. */
static int bound_minor(void)
{
    int major = 0, minor = -1;
    return sscanf(py.GetVersion(), "%d.%d", &major, &minor) == 2 && major == 3 ? minor : -1;
}

/* The Python home of a libpython: the nearest folder above it holding lib/python3.M/os.py. */
static int home_of(const char *library, int minor, char *home, size_t size)
{
    char real[4096];
    if (!realpath(library, real)) return 0;
    for (int up = 0; up < 4; ++up) {
        char *slash = strrchr(real, '/');
        if (!slash || slash == real) return 0;
        *slash = '\0';
        char landmark[4200];
        struct stat st;
        snprintf(landmark, sizeof landmark, "%s/lib/python3.%d/os.py", real, minor);
        if (stat(landmark, &st) == 0) {
            snprintf(home, size, "%s", real);
            return 1;
        }
    }
    return 0;
}

/* Bytecode where the user's cache belongs, for a standard library that has none (a distribution's
 * libpython without its python3 package ships only sources: compiling what a slave imports cost
 * about 400 ms at every start, measured in Debian 13).  Where the standard library has its .pyc
 * (a full install, a self-contained FMU) nothing changes; otherwise the interpreter writes and
 * reads bytecode under $XDG_CACHE_HOME/apidsm-cosim/pycache (~/.cache/...) by the sources'
 * absolute paths, never beside them (the FMU's folder, the system's).  PYTHONDONTWRITEBYTECODE
 * set to anything turns it off, as it does for Python itself. */
static const char BYTECODE_CACHE[] =
    "def _cosim_pycache():\n"
    "    import os, sys\n"
    "    stdlib = os.path.dirname(getattr(os, '__file__', None) or '')\n"
    "    own = os.path.join(stdlib, '__pycache__', 'os.' + sys.implementation.cache_tag + '.pyc')\n"
    "    if not stdlib or os.environ.get('PYTHONDONTWRITEBYTECODE') or os.path.exists(own):\n"
    "        return\n"
    "    base = os.environ.get('XDG_CACHE_HOME') or os.path.join(os.path.expanduser('~'), '.cache')\n"
    "    if os.path.isabs(base):\n"
    "        sys.pycache_prefix = os.path.join(base, 'apidsm-cosim', 'pycache')\n"
    "        sys.dont_write_bytecode = False\n"
    "try:\n"
    "    _cosim_pycache()\n"
    "except Exception:\n"
    "    pass\n"
    "del _cosim_pycache\n";

/* The interpreter we start ourselves reads nothing from the host's environment (a PYTHONHOME or
 * PYTHONPATH set for another Python would break it), no site-packages, and writes no bytecode
 * into the FMU's folder (only into the user's cache, see above); its home is the one found
 * beside its library. */
static void start_python(const char *home)
{
    static wchar_t home_w[4096];
    static const char *const flags[] = {"Py_IgnoreEnvironmentFlag", "Py_NoSiteFlag", "Py_NoUserSiteDirectory", "Py_DontWriteBytecodeFlag"};
    for (size_t i = 0; i < sizeof flags / sizeof flags[0]; ++i) {
        int *flag = (int *)dlsym(python_handle, flags[i]);
        if (flag) *flag = 1;
    }
    if (mbstowcs(home_w, home, sizeof home_w / sizeof home_w[0]) != (size_t)-1) py.SetPythonHome(home_w);
    py.InitializeEx(0);  /* 0: no signal handlers; the host keeps its own */
    if (py.RunString) py.RunString(BYTECODE_CACHE, NULL);  /* whatever fails there leaves bytecode off */
    py.SaveThread();     /* release the GIL, keep this thread's state */
}

/* A libpython to run in: loaded, of version 3.10 or newer, with its standard library found.
 * Returns its handle (bound, and promoted to RTLD_GLOBAL unless only describing) or NULL, with
 * the reason of a refusal appended to `refused`.  `quiet`: a missing file is not worth a word. */
static void *candidate(const char *path, int quiet, int describe, char *home, size_t home_size, char *refused, size_t size)
{
    void *lib = dlopen(path, RTLD_NOW | RTLD_LOCAL);
    if (!lib) {
        struct stat st;
        const char *why = dlerror();
        if (stat(path, &st) != 0 || !S_ISREG(st.st_mode)) {  /* a missing file (or /dev/null over one) */
            if (!quiet) append(refused, size, "%s%s (not found)", refused[0] ? "; " : "", path);
        } else {
            append(refused, size, "%s%s (does not load: %s)", refused[0] ? "; " : "", path, why ? why : "?");
        }
        return NULL;
    }
    const char *why = NULL;
    char found[128] = "";
    int minor = -1;
    Dl_info info;
    const char *where = path;  /* the file itself, also when found by its soname */
    if (!bind_python(lib)) {
        why = "not a libpython";
    } else {
        if (dladdr((void *)py.GetVersion, &info) && info.dli_fname) where = info.dli_fname;
        if ((minor = bound_minor()) < OLDEST_MINOR) {
            snprintf(found, sizeof found, "Python %.*s, older than 3.%d", (int)strcspn(py.GetVersion(), " "), py.GetVersion(), OLDEST_MINOR);
            why = found;
        } else if (!py.SetPythonHome) {
            why = "its Python has no Py_SetPythonHome to set its home with";
        } else if (!home_of(where, minor, home, home_size)) {
            snprintf(found, sizeof found, "Python 3.%d, but no lib/python3.%d/os.py above it", minor, minor);
            why = found;
        }
    }
    if (why) {
        if (!strstr(refused, where)) append(refused, size, "%s%s (%s)", refused[0] ? "; " : "", where, why);
        dlclose(lib);
        return NULL;
    }
    if (describe) return lib;
    void *global = dlopen(path, RTLD_NOW | RTLD_GLOBAL);  /* the same library, now visible to the slave library */
    dlclose(lib);
    return global;
}

/* The prefixes of the python3 programs on PATH (or the default path): <prefix>/bin/python3. */
static void python_prefixes(char prefixes[][4096], int *n, int max)
{
    const char *path = getenv("PATH");
    char copy[8192];
    snprintf(copy, sizeof copy, "%s", path && path[0] ? path : "/usr/local/bin:/usr/bin:/bin");
    for (char *dir = strtok(copy, ":"); dir && *n < max; dir = strtok(NULL, ":")) {
        char program[4200], real[4096];
        snprintf(program, sizeof program, "%s/python3", dir);
        if (!realpath(program, real)) continue;
        for (int up = 0; up < 2; ++up) {
            char *slash = strrchr(real, '/');
            if (slash) *slash = '\0';
        }
        int seen = 0;
        for (int i = 0; i < *n; ++i) seen |= strcmp(prefixes[i], real) == 0;
        if (!seen && real[0]) snprintf(prefixes[(*n)++], 4096, "%s", real);
    }
}

/* The machine's libpython, by the order documented in the README: the build's version first (the
 * one this FMU's bytecode is for, and the one its numbers were checked with), then the newer
 * versions down to 3.10 (a newer CPython is the likelier to be the machine's current one), then
 * the older ones, only to name them when nothing fits; each in the build's own location, the
 * dynamic linker's path (LD_LIBRARY_PATH, its cache, /lib, /usr/lib), the usual folders, and the
 * lib folder of each python3 on PATH. */
static void *machine_python(int describe, char *home, size_t home_size, char *refused, size_t size)
{
    static const char *const folders[] = {"/usr/local/lib", MULTIARCH_LIB, "/usr/lib64", "/usr/lib"};
    char prefixes[8][4096];
    int n_prefixes = 0;
    python_prefixes(prefixes, &n_prefixes, 8);
    int minors[NEWEST_MINOR + 1], n = 0;
    if (build.minor >= 0) minors[n++] = build.minor;
    for (int m = NEWEST_MINOR; m >= 6; --m) if (m != build.minor) minors[n++] = m;
    for (int i = 0; i < n; ++i) {
        char soname[64], path[4200];
        snprintf(soname, sizeof soname, "libpython3.%d.so.1.0", minors[i]);
        void *lib = NULL;
        if (minors[i] == build.minor && build.library[0]) lib = candidate(build.library, 1, describe, home, home_size, refused, size);
        if (!lib) lib = candidate(soname, 1, describe, home, home_size, refused, size);
        for (size_t f = 0; !lib && f < sizeof folders / sizeof folders[0]; ++f) {
            snprintf(path, sizeof path, "%.4000s/%s", folders[f], soname);
            lib = candidate(path, 1, describe, home, home_size, refused, size);
        }
        for (int p = 0; !lib && p < n_prefixes; ++p) {
            snprintf(path, sizeof path, "%.4000s/lib/%s", prefixes[p], soname);
            lib = candidate(path, 1, describe, home, home_size, refused, size);
        }
        if (lib) return lib;
    }
    return NULL;
}

/* The libpython this FMU brings into a process that has none: the one it carries (a
 * self-contained build), or the one LIBPYTHON_VARIABLE names, or the machine's.  Returns the
 * bound handle or NULL with the whole explanation in `problem`. */
static void *own_python(int describe, char *home, size_t home_size, char *problem, size_t size)
{
    char refused[4096] = "";
    void *lib = NULL;
    read_build();
    if (build.self_contained) {
        char folder[4096], path[8400];
        if (!own_folder(folder, sizeof folder)) {
            snprintf(problem, size, "cannot locate the FMU's own library");
            return NULL;
        }
        const char *machine = gnu_get_libc_version();
        if (version_number(machine) < version_number(build.glibc_floor)) {
            snprintf(problem, size, "this self-contained FMU carries CPython 3.%d, built for glibc %s or newer, and this machine "
                     "has glibc %s: use the default build of this FMU (cosim build) with the machine's CPython 3.%d or newer, or "
                     "build it self-contained on a machine whose glibc is %s or older", build.minor, build.glibc_floor, machine,
                     OLDEST_MINOR, machine);
            return NULL;
        }
        snprintf(path, sizeof path, "%s/%s", folder, build.library);
        if ((lib = candidate(path, 0, describe, home, home_size, refused, sizeof refused))) return lib;
        snprintf(problem, size, "this self-contained FMU runs its model in the Python it carries, and that is missing or "
                 "damaged: %s; extract the FMU again, whole", refused);
        return NULL;
    }
    const char *override = getenv(LIBPYTHON_VARIABLE);
    if (override && override[0]) {
        if ((lib = candidate(override, 0, describe, home, home_size, refused, sizeof refused))) return lib;
        snprintf(problem, size, "this FMU runs its model in CPython 3.%d or newer; " LIBPYTHON_VARIABLE " names %s; "
                 "point it at a libpython3.X.so of 3.%d or newer, or unset it", OLDEST_MINOR, refused, OLDEST_MINOR);
        return NULL;
    }
    if ((lib = machine_python(describe, home, home_size, refused, sizeof refused))) return lib;
    char first[4200] = "";
    if (build.minor >= 0)
        snprintf(first, sizeof first, "libpython3.%d (the build's) and ", build.minor);
    snprintf(problem, size,
             "this FMU runs its model in CPython 3.%d or newer and found none on this machine: it looked for "
             "%slibpython3.%d to 3.%d in the build's location (%s), the dynamic linker's "
             "path, /usr/local/lib, " MULTIARCH_LIB ", /usr/lib64, /usr/lib and beside each python3 on PATH%s%s. "
             "Install CPython 3.%d or newer with its shared library (libpython3.X.so.1.0), or use a self-contained "
             "build of this FMU (cosim build --self-contained), which carries its own; or set " LIBPYTHON_VARIABLE
             " to the path of a libpython", OLDEST_MINOR, first, NEWEST_MINOR, OLDEST_MINOR,
             build.library[0] ? build.library : "none recorded", refused[0] ? "; refused: " : "", refused, OLDEST_MINOR);
    return NULL;
}

/* A libpython the host loaded privately (RTLD_LOCAL, as MATLAB does), found among the loaded
 * objects.  A second interpreter beside it would take over its symbols for every extension
 * module it imports later (measured: free(): invalid pointer at its next `import array`), and
 * one in a link-map namespace of its own (dlmopen) shares the thread's pthread keys with the
 * host's libc (measured: a crash in PyGILState_Ensure), so our FMUs run in the host's. */
static int find_private(struct dl_phdr_info *info, size_t size, void *data)
{
    (void)size;
    const char *base = info->dlpi_name ? strrchr(info->dlpi_name, '/') : NULL;
    if (base && strncmp(base + 1, "libpython3.", 11) == 0) {
        snprintf((char *)data, 4096, "%s", info->dlpi_name);
        return 1;
    }
    return 0;
}

/* Start the bound libpython, which the process holds but nobody started, as our own (its home
 * found above it); returns NULL or why not. */
static const char *start_held(char *problem, size_t size)
{
    char home[4096];
    Dl_info info;
    const char *file = dladdr((void *)py.GetVersion, &info) && info.dli_fname ? info.dli_fname : "a libpython";
    if (!py.SetPythonHome || !home_of(file, bound_minor(), home, sizeof home)) {
        snprintf(problem, size, "the process holds %s, which nobody started, and its standard library (lib/python3.%d/os.py) "
                 "is not to be found above it", file, bound_minor());
        return problem;
    }
    start_python(home);
    return NULL;
}

/* Make a running interpreter available to the slave library; returns NULL or why not. */
static const char *ensure_python(void)
{
    static char problem[8192];
    char home[4096] = "", private_lib[4096] = "";
    if (python_ready) return NULL;
    if (bind_python(RTLD_DEFAULT)) {  /* the process's own Python: a Python host, or a preloaded libpython */
        if (bound_minor() < OLDEST_MINOR) goto too_old;
    } else if (dl_iterate_phdr(find_private, private_lib)) {  /* the host's own, private libpython */
        void *lib = dlopen(private_lib, RTLD_NOW | RTLD_NOLOAD);
        if (!lib || !bind_python(lib)) {
            snprintf(problem, sizeof problem, "the process holds %s privately, and it is not a usable libpython", private_lib);
            return problem;
        }
        if (bound_minor() < OLDEST_MINOR) goto too_old;
        if (!dlopen(private_lib, RTLD_NOW | RTLD_NOLOAD | RTLD_GLOBAL)) {  /* the slave library resolves against it */
            snprintf(problem, sizeof problem, "cannot make the process's %s visible to this FMU: %s", private_lib, dlerror());
            return problem;
        }
    } else {  /* a native host: our own interpreter */
        if (!own_python(0, home, sizeof home, problem, sizeof problem)) return problem;
        start_python(home);
    }
    if (!py.IsInitialized() && start_held(problem, sizeof problem)) return problem;  /* held, not started: ours now */
    python_ready = 1;
    return NULL;
too_old:
    snprintf(problem, sizeof problem, "this process already runs Python %.*s, and this FMU needs CPython 3.%d or newer in the "
             "process that loads it; use a host of Python 3.%d or newer, or load the FMU in a process of its own",
             (int)strcspn(py.GetVersion(), " "), py.GetVersion(), OLDEST_MINOR, OLDEST_MINOR);
    return problem;
}

/* What a native host on this machine gets, for `cosim host-env`: "LIBRARY\nHOME" of the
 * interpreter this FMU would start, or "\n" and the reason it would not start.  Nothing is
 * started; the candidates are only opened, privately, and closed again. */
const char *cosim_native_python(void)
{
    static char answer[8200];
    char home[4096] = "", problem[8192] = "";
    pthread_mutex_lock(&lib_lock);
    __typeof__(py) in_use = py;  /* an interpreter this library already runs in stays bound */
    void *in_use_handle = python_handle;
    void *lib = own_python(1, home, sizeof home, problem, sizeof problem);
    if (lib) {
        Dl_info info;
        const char *path = dladdr((void *)py.GetVersion, &info) && info.dli_fname ? info.dli_fname : "?";
        snprintf(answer, sizeof answer, "%s\n%s\n%.*s", path, home, (int)strcspn(py.GetVersion(), " "), py.GetVersion());
        dlclose(lib);
    } else {
        snprintf(answer, sizeof answer, "\n%s", problem);
    }
    py = in_use;
    python_handle = in_use_handle;
    pthread_mutex_unlock(&lib_lock);
    return answer;
}

/* Give the calling thread a Python thread state that stays, once per thread (see 3. above). */
static __thread int thread_adopted = 0;
static inline void adopt_thread(void)
{
    if (thread_adopted) return;
    if (!py.GetThisThreadState()) {
        py.GILStateEnsure();  /* creates the thread state and takes the GIL ... */
        py.SaveThread();      /* ... which goes again, while the state stays */
    }
    thread_adopted = 1;
}

/* Load the slave library from the folder this library was loaded from.  Returns NULL or an
 * explanation of the failure. */
static const char *load_inner(void)
{
    static char problem[4096];
    Dl_info info;
    if (inner_lib) return NULL;
    if (!dladdr((void *)&load_inner, &info) || !info.dli_fname) return "cannot locate the FMU's own library";
    size_t n = strlen(info.dli_fname);
    if (n < 3 || strcmp(info.dli_fname + n - 3, ".so") != 0) return "the FMU's library name does not end in .so";
    char *path = malloc(n - 3 + sizeof INNER_SUFFIX);
    if (!path) return "out of memory";
    memcpy(path, info.dli_fname, n - 3);
    strcpy(path + n - 3, INNER_SUFFIX);
    void *lib = dlopen(path, RTLD_NOW | RTLD_LOCAL);
    if (!lib) {
        snprintf(problem, sizeof problem, "cannot load %s: %s", path, dlerror());
        free(path);
        return problem;
    }
    free(path);
#define BIND(name) \
    if (!(inner_##name = (name##TYPE *)dlsym(lib, #name))) { \
        snprintf(problem, sizeof problem, "the slave library lacks %s", #name); \
        dlclose(lib); \
        return problem; \
    }
    FMI2_FUNCTIONS(BIND)
#undef BIND
    inner_lib = lib;
    return NULL;
}

/* One instance more: Python running in the process, this thread adopted, the slave library
 * loaded; NULL, or why not (then nothing is counted).  Every instantiation of either front. */
static const char *acquire_inner(void)
{
    pthread_mutex_lock(&lib_lock);
    const char *problem = ensure_python();
    if (!problem) {
        adopt_thread();
        problem = load_inner();
    }
    if (!problem) ++live_instances;
    pthread_mutex_unlock(&lib_lock);
    return problem;
}

/* One instance fewer; the last one out releases the slave library. */
static void release_inner(void)
{
    pthread_mutex_lock(&lib_lock);
    if (--live_instances == 0 && inner_lib) {
        dlclose(inner_lib);
        inner_lib = NULL;
    }
    pthread_mutex_unlock(&lib_lock);
}
