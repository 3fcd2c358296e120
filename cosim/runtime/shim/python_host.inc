/*
 * What both front libraries share (fmi2_front.c for FMI 2.0, fmi3_front.c for FMI 3.0; each
 * includes this file): bringing the Python the model runs in into the process, one interpreter
 * per process and one thread state per host thread, and loading the slave library
 * (python_slave.c, shipped as <modelIdentifier>.python.so, or .python.dll, beside the front
 * library), whose interface (slave_api.h) both fronts call.  See fmi2_front.c for the rules.  The
 * system calls are platform.h's; where a machine keeps its Python is python_find_posix.inc's or
 * python_find_windows.inc's.
 */
#define _GNU_SOURCE
#include "platform.h"

#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "slave_api.h"
#include "python_build.h"

#define OLDEST_MINOR 10  /* the stable ABI python_slave.c is built for */
#define NEWEST_MINOR 19  /* the newest version looked for */

static void *inner_lib = NULL;
static int live_instances = 0;  /* the slave library is unloaded with the last instance */
static plat_mutex lib_lock = PLAT_MUTEX_INIT;

/* The slave library's interface (slave_api.h), bound from it when the first instance comes: each
 * function a pointer of its own name. */
#define POINTER(name, result, parameters) static name##TYPE *name = NULL;
SLAVE_FUNCTIONS(POINTER)
#undef POINTER

/* -- What this FMU knows of its build ------------------------------------------------------- */

/* The library is the same prebuilt file in every FMU; what differs per build is written by the
 * build into <modelIdentifier>.python.cfg beside it (BUILD_SUFFIX), one "key=value" a line:
 * self_contained (1: run only the Python the FMU carries), python_minor (the build's CPython,
 * looked for first), python_library (the build's libpython; for a self-contained FMU the one it
 * carries, relative to this folder) and glibc_floor (a self-contained FMU: the newest glibc its
 * carried Python needs) and builder (the command that builds it, for the advice of the messages:
 * "cosim build", or "cosim build-fmu" for a user's model).  Without the file: a default FMU of no
 * preferred version. */
static struct {
    int read;
    int self_contained;
    int minor;
    char library[4096];
    char glibc_floor[32];
    char builder[64];
} build;

/* This library's own file, and its folder (the FMU's binaries/<platform>), without the separator. */
static int own_file(char *path, size_t size) { return plat_path_of((const void *)&own_file, path, size); }

static int own_folder(char *folder, size_t size)
{
    if (!own_file(folder, size)) return 0;
    char *separator = plat_last_separator(folder);
    if (!separator) return 0;
    *separator = '\0';
    return 1;
}

/* `path` with this library's suffix (.so, .dll) replaced by `suffix`; 0 when it has not that suffix. */
static int beside_own_file(const char *suffix, char *path, size_t size)
{
    char own[4096];
    size_t n, k = strlen(PLAT_LIBRARY_SUFFIX);
    if (!own_file(own, sizeof own) || (n = strlen(own)) < k || strcmp(own + n - k, PLAT_LIBRARY_SUFFIX) != 0) return 0;
    return (size_t)snprintf(path, size, "%.*s%s", (int)(n - k), own, suffix) < size;
}

static void read_build(void)
{
    if (build.read) return;
    build.read = 1;
    build.minor = -1;
    snprintf(build.builder, sizeof build.builder, "cosim build");
    char path[4200];
    if (!beside_own_file(BUILD_SUFFIX, path, sizeof path)) return;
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
        else if (strcmp(line, "builder") == 0) snprintf(build.builder, sizeof build.builder, "%s", value);
    }
    fclose(file);
}

/* "2.31" -> 2031; 0 for what is not a version. */
static long version_number(const char *text)
{
    int major = 0, minor = 0;
    return text && sscanf(text, "%d.%d", &major, &minor) == 2 ? major * 1000L + minor : 0;
}

/* -- Python for the process ------------------------------------------------------------------ */

/* The few C-API functions this library calls, bound by name: it links against no libpython,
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
    py.IsInitialized = (int (*)(void))plat_symbol(handle, "Py_IsInitialized");
    py.InitializeEx = (void (*)(int))plat_symbol(handle, "Py_InitializeEx");
    py.SaveThread = (void *(*)(void))plat_symbol(handle, "PyEval_SaveThread");
    py.GetThisThreadState = (void *(*)(void))plat_symbol(handle, "PyGILState_GetThisThreadState");
    py.GILStateEnsure = (int (*)(void))plat_symbol(handle, "PyGILState_Ensure");
    py.GetVersion = (const char *(*)(void))plat_symbol(handle, "Py_GetVersion");
    py.SetPythonHome = (void (*)(const wchar_t *))plat_symbol(handle, "Py_SetPythonHome");
    py.RunString = (int (*)(const char *, void *))plat_symbol(handle, "PyRun_SimpleStringFlags");
    return py.IsInitialized && py.InitializeEx && py.SaveThread && py.GetThisThreadState && py.GILStateEnsure && py.GetVersion;
}

/* `format` at the end of the text in `buffer`, cut to its `size` (a full buffer stays as it is). */
static void append(char *buffer, size_t size, const char *format, ...)
{
    size_t used = strlen(buffer);  /* < size: the text ends within the buffer */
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

/* The file the bound interpreter came from, or `otherwise`. */
static const char *bound_file(char *path, size_t size, const char *otherwise)
{
    return plat_path_of((const void *)py.GetVersion, path, size) ? path : otherwise;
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
        int *flag = (int *)plat_symbol(python_handle, flags[i]);
        if (flag) *flag = 1;
    }
    if (plat_widen(home, home_w, sizeof home_w / sizeof home_w[0])) py.SetPythonHome(home_w);
    py.InitializeEx(0);  /* 0: no signal handlers; the host keeps its own */
    if (py.RunString) py.RunString(BYTECODE_CACHE, NULL);  /* whatever fails there leaves bytecode off */
    py.SaveThread();     /* release the GIL, keep this thread's state */
}

static void *candidate(const char *path, int quiet, int describe, char *home, size_t home_size, char *refused, size_t size);

/* A libpython whose own path does not resolve (realpath failed): its folder cannot be known. */
#define UNRESOLVED "Python 3.%d, but its own path does not resolve, so its standard library (3.%d) cannot be looked for"

/* Where a machine keeps its Python: home_of, stable_abi_ready, machine_python, process_python and
 * the words for them. */
#if defined(_WIN32)
#include "python_find_windows.inc"
#else
#include "python_find_posix.inc"
#endif

/* A libpython to run in: loaded, of version 3.10 or newer, with its standard library found.
 * Returns its handle (bound, and made visible to the slave library unless only describing) or
 * NULL, with the reason of a refusal appended to `refused`.  `quiet`: a missing file is not
 * worth a word. */
static void *candidate(const char *path, int quiet, int describe, char *home, size_t home_size, char *refused, size_t size)
{
    void *lib = plat_load(path, 0);
    if (!lib) {
        const char *why = plat_error();
        if (plat_is_file(path)) append(refused, size, "%s%s (does not load: %s)", refused[0] ? "; " : "", path, why);
        else if (!quiet) append(refused, size, "%s%s (not found)", refused[0] ? "; " : "", path);
        return NULL;
    }
    const char *why = NULL;
    char found[128] = "", file[4096];
    int minor = -1, at_home = 0;
    const char *where = path;  /* the file itself, also when found by its name alone */
    if (!bind_python(lib)) {
        why = "not a libpython";
    } else {
        where = bound_file(file, sizeof file, path);
        if ((minor = bound_minor()) < OLDEST_MINOR) {
            snprintf(found, sizeof found, "Python %.*s, older than 3.%d", (int)strcspn(py.GetVersion(), " "), py.GetVersion(), OLDEST_MINOR);
            why = found;
        } else if (!py.SetPythonHome) {
            why = "its Python has no Py_SetPythonHome to set its home with";
        } else if ((at_home = home_of(where, minor, home, home_size)) <= 0) {
            snprintf(found, sizeof found, at_home < 0 ? UNRESOLVED : MISSING_STDLIB, minor, minor);
            why = found;
        }
    }
    if (why) {
        if (!strstr(refused, where)) append(refused, size, "%s%s (%s)", refused[0] ? "; " : "", where, why);
        plat_unload(lib);
        return NULL;
    }
    if (describe) return lib;
    void *global = plat_load(path, 1);  /* the same library, now visible to the slave library */
    plat_unload(lib);
    return global;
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
        const char *machine = plat_libc_version();
        if (machine && version_number(machine) < version_number(build.glibc_floor)) {
            snprintf(problem, size, "this self-contained FMU carries CPython 3.%d, built for glibc %s or newer, and this machine "
                     "has glibc %s: use the default build of this FMU (%s) with the machine's CPython 3.%d or newer, or "
                     "build it self-contained on a machine whose glibc is %s or older", build.minor, build.glibc_floor, machine,
                     build.builder, OLDEST_MINOR, machine);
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
                 "point it at a " PYTHON_LIBRARY_WORDS " of 3.%d or newer, or unset it", OLDEST_MINOR, refused, OLDEST_MINOR);
        return NULL;
    }
    if ((lib = machine_python(describe, home, home_size, refused, sizeof refused))) return lib;
    char first[64] = "";
    if (build.minor >= 0) snprintf(first, sizeof first, PYTHON_LIBRARY_NAME " (the build's) and ", build.minor);
    snprintf(problem, size,
             "this FMU runs its model in CPython 3.%d or newer and found none on this machine: it looked for "
             "%s" PYTHON_LIBRARY_NAME " to 3.%d in the build's location (%s), " MACHINE_PLACES "%s%s. "
             "Install CPython 3.%d or newer with its shared library (" PYTHON_LIBRARY_WORDS "), or use a self-contained "
             "build of this FMU (%s --self-contained), which carries its own; or set " LIBPYTHON_VARIABLE
             " to the path of a " PYTHON_LIBRARY_WORDS, OLDEST_MINOR, first, NEWEST_MINOR, OLDEST_MINOR,
             build.library[0] ? build.library : "none recorded", refused[0] ? "; refused: " : "", refused, OLDEST_MINOR,
             build.builder);
    return NULL;
}

/* Start the bound libpython, which the process holds but nobody started, as our own (its home
 * found beside it); returns NULL or why not. */
static const char *start_held(char *problem, size_t size)
{
    char home[4096], path[4096];
    const char *file = bound_file(path, sizeof path, "a libpython");
    int at_home = py.SetPythonHome ? home_of(file, bound_minor(), home, sizeof home) : 0;
    if (at_home <= 0) {
        char missing[160];
        snprintf(missing, sizeof missing, at_home < 0 ? UNRESOLVED : MISSING_STDLIB, bound_minor(), bound_minor());
        snprintf(problem, size, "the process holds %s, which nobody started: %s", file, missing);
        return problem;
    }
    start_python(home);
    return NULL;
}

/* Make a running interpreter available to the slave library; returns NULL or why not. */
static const char *ensure_python(void)
{
    static char problem[8192];
    char home[4096] = "", path[4096];
    if (python_ready) return NULL;
    int held = process_python(problem, sizeof problem);  /* a Python host's, a preloaded or a private one */
    if (held < 0) return problem;
    if (held && bound_minor() < OLDEST_MINOR) {
        snprintf(problem, sizeof problem, "this process already runs Python %.*s, and this FMU needs CPython 3.%d or newer in "
                 "the process that loads it; use a host of Python 3.%d or newer, or load the FMU in a process of its own",
                 (int)strcspn(py.GetVersion(), " "), py.GetVersion(), OLDEST_MINOR, OLDEST_MINOR);
        return problem;
    }
    if (!held) {  /* a native host: our own interpreter */
        if (!own_python(0, home, sizeof home, problem, sizeof problem)) return problem;
        start_python(home);
    }
    if (!stable_abi_ready(bound_file(path, sizeof path, ""), problem, sizeof problem)) return problem;
    if (!py.IsInitialized() && start_held(problem, sizeof problem)) return problem;  /* held, not started: ours now */
    python_ready = 1;
    return NULL;
}

/* What a native host on this machine gets, for `cosim host-env`: "LIBRARY\nHOME" of the
 * interpreter this FMU would start, or "\n" and the reason it would not start.  Nothing is
 * started; the candidates are only opened, privately, and closed again. */
PLAT_EXPORT const char *cosim_native_python(void)
{
    static char answer[8200];
    char home[4096] = "", problem[8192] = "", path[4096];
    plat_lock(&lib_lock);
    __typeof__(py) in_use = py;  /* an interpreter this library already runs in stays bound */
    void *in_use_handle = python_handle;
    void *lib = own_python(1, home, sizeof home, problem, sizeof problem);
    if (lib) {
        snprintf(answer, sizeof answer, "%s\n%s\n%.*s", bound_file(path, sizeof path, "?"), home, (int)strcspn(py.GetVersion(), " "),
                 py.GetVersion());
        plat_unload(lib);
    } else {
        snprintf(answer, sizeof answer, "\n%s", problem);
    }
    py = in_use;
    python_handle = in_use_handle;
    plat_unlock(&lib_lock);
    return answer;
}

/* Give the calling thread a Python thread state that stays, once per thread (see 3. above). */
static PLAT_THREAD_LOCAL int thread_adopted = 0;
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
    static char problem[4600];
    char path[4200];
    if (inner_lib) return NULL;
    if (!beside_own_file(INNER_SUFFIX, path, sizeof path)) return "cannot locate the FMU's own library (or its name does not end in "
                                                                   PLAT_LIBRARY_SUFFIX ")";
    void *lib = plat_load(path, 0);
    if (!lib) {
        snprintf(problem, sizeof problem, "cannot load %s: %s", path, plat_error());
        return problem;
    }
#define BIND(name, result, parameters) \
    if (!(name = (name##TYPE *)plat_symbol(lib, #name))) { \
        snprintf(problem, sizeof problem, "the slave library lacks %s", #name); \
        plat_unload(lib); \
        return problem; \
    }
    SLAVE_FUNCTIONS(BIND)
#undef BIND
    inner_lib = lib;
    return NULL;
}

/* One instance more: Python running in the process, this thread adopted, the slave library
 * loaded; NULL, or why not (then nothing is counted).  Every instantiation of either front. */
static const char *acquire_inner(void)
{
    plat_lock(&lib_lock);
    const char *problem = ensure_python();
    if (!problem) {
        adopt_thread();
        problem = load_inner();
    }
    if (!problem) ++live_instances;
    plat_unlock(&lib_lock);
    return problem;
}

/* One instance fewer; the last one out releases the slave library. */
static void release_inner(void)
{
    plat_lock(&lib_lock);
    if (--live_instances == 0 && inner_lib) {
        plat_unload(inner_lib);
        inner_lib = NULL;
    }
    plat_unlock(&lib_lock);
}

/* -- The log categories a host chose ------------------------------------------------------------
 * fmi2SetDebugLogging / fmi3SetDebugLogging with logging on and nCategories > 0 choose the
 * categories whose debug messages (every status below Error) reach the host; none chosen, or
 * logging switched off, none are chosen again (every category, as before any choice).  An error
 * reaches the host whatever its category: it explains a failed call. */
typedef struct { char **names; size_t n; } Categories;

static void categories_clear(Categories *chosen)
{
    for (size_t i = 0; i < chosen->n; ++i) free(chosen->names[i]);
    free(chosen->names);
    chosen->names = NULL;
    chosen->n = 0;
}

/* 1, or 0 when out of memory (then none is chosen). */
static int categories_choose(Categories *chosen, size_t n, const char *const names[])
{
    categories_clear(chosen);
    if (!n || !names) return 1;
    if (!(chosen->names = calloc(n, sizeof *chosen->names))) return 0;
    for (; chosen->n < n; ++chosen->n) {
        if (!(chosen->names[chosen->n] = strdup(names[chosen->n] ? names[chosen->n] : ""))) {
            categories_clear(chosen);
            return 0;
        }
    }
    return 1;
}

static int categories_pass(const Categories *chosen, int is_error, const char *category)
{
    if (is_error || !chosen->n) return 1;
    for (size_t i = 0; i < chosen->n; ++i) if (category && strcmp(chosen->names[i], category) == 0) return 1;
    return 0;
}
