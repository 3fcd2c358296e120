/*
 * The Linux library of each of our FMUs, the one the host loads: it brings the Python the model
 * runs in, then forwards every FMI call to python_slave.c (shipped beside it as
 * <modelIdentifier>.python.so, which runs the Python slave) and makes the statuses honest.
 *
 * 1. Python for a host that has none.  The slave library leaves the Python C-API unresolved: it
 *    runs in the interpreter of the process that loads it.  A Python host (FMPy, libcosimpy) has
 *    one.  A native host (OMSimulator's command line, Dymola, Simulink, a C program) has none, so
 *    before the slave library is loaded this one finds a libpython of the version the FMU was
 *    built for - the one named by the environment variable LIBPYTHON_VARIABLE if set, else the
 *    one recorded at build time, else the same soname in the usual places - loads it with
 *    RTLD_GLOBAL so that the slave library resolves against it, sets the Python home that
 *    interpreter needs (unless PYTHONHOME is set) and starts it without signal handlers (the
 *    host's Ctrl-C stays the host's).  When nothing fits, fmi2Instantiate fails with a message
 *    naming what was tried, the Python version needed and the variable.
 * 2. One interpreter per process, never finalized.  Every FMU carries its own copy of these
 *    libraries; whichever comes first starts the interpreter and none finalizes it (pythonfmu's
 *    library did, when its last instance went, and with two FMUs in one native process the one
 *    freed first killed the interpreter the other was still using).
 * 3. One Python thread state per host thread, kept.  The first call from a thread that has none
 *    (any native host's thread) gives it one that stays, so that each later call only takes the
 *    GIL (creating and destroying a thread state around every call was half the cost of a step).
 * 4. Honest statuses.  The slaves report a problem by logging it with status fmi2Error and
 *    returning normally; this library returns the worse of the slave library's status and the
 *    worst status logged during the call, and forwards warnings and errors to the host even when
 *    debug logging is off (the standard asks for a message whenever a function does not return
 *    fmi2OK); fmi2OK messages only when the host enabled logging.
 * The build defines PYTHON_VERSION ("3.11"), PYTHON_LIBRARY and PYTHON_HOME (python_build.h).
 */
#define _GNU_SOURCE
#include <dlfcn.h>
#include <pthread.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>
#include <wchar.h>

#include "fmi2Functions.h"
#include "python_build.h"

#define LIBPYTHON_VARIABLE "APIDSM_COSIM_LIBPYTHON"
#define PYTHON_SONAME "libpython" PYTHON_VERSION ".so.1.0"

#define INNER_SUFFIX ".python.so"

typedef struct {
    fmi2Component inner;
    fmi2CallbackFunctions host;      /* the host's callbacks */
    fmi2CallbackFunctions to_inner;  /* ours, handed to the slave library (it keeps the pointer) */
    fmi2Boolean logging_on;
    fmi2Status logged;               /* the worst status logged during the current call */
} Shim;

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
    void (*SetPythonHome)(const wchar_t *);  /* optional: deprecated since 3.11 */
} py;
static int python_ready = 0;

static int bind_python(void *handle)
{
    py.IsInitialized = (int (*)(void))dlsym(handle, "Py_IsInitialized");
    py.InitializeEx = (void (*)(int))dlsym(handle, "Py_InitializeEx");
    py.SaveThread = (void *(*)(void))dlsym(handle, "PyEval_SaveThread");
    py.GetThisThreadState = (void *(*)(void))dlsym(handle, "PyGILState_GetThisThreadState");
    py.GILStateEnsure = (int (*)(void))dlsym(handle, "PyGILState_Ensure");
    py.GetVersion = (const char *(*)(void))dlsym(handle, "Py_GetVersion");
    py.SetPythonHome = (void (*)(const wchar_t *))dlsym(handle, "Py_SetPythonHome");
    return py.IsInitialized && py.InitializeEx && py.SaveThread && py.GetThisThreadState && py.GILStateEnsure && py.GetVersion;
}

static void append(char *buffer, size_t size, const char *text)
{
    size_t used = strlen(buffer);
    if (used + 1 < size) snprintf(buffer + used, size - used, "%s", text);
}

/* dlopen one candidate; on success its C-API is bound and its version is the one built for. */
static void *try_libpython(const char *path, char *tried, size_t size)
{
    void *lib = dlopen(path, RTLD_NOW | RTLD_GLOBAL);
    if (tried[0]) append(tried, size, ", ");
    append(tried, size, path);
    if (!lib) {
        append(tried, size, " (not found)");
        return NULL;
    }
    if (!bind_python(lib)) {
        append(tried, size, " (not a libpython)");
        dlclose(lib);
        return NULL;
    }
    const char *version = py.GetVersion();
    size_t n = strlen(PYTHON_VERSION);
    if (strncmp(version, PYTHON_VERSION, n) != 0 || version[n] != '.') {
        char found[64];
        snprintf(found, sizeof found, " (Python %.*s)", (int)strcspn(version, " "), version);
        append(tried, size, found);
        dlclose(lib);
        return NULL;
    }
    return lib;
}

static int is_python_home(const char *prefix)
{
    char os_py[4096];
    struct stat st;
    snprintf(os_py, sizeof os_py, "%s/lib/python" PYTHON_VERSION "/os.py", prefix);
    return stat(os_py, &st) == 0;
}

/* The home of the libpython this process uses: the recorded one when that library is it,
 * else the nearest folder above the library holding lib/pythonX.Y/os.py. */
static void set_python_home(void)
{
    static char home[4096];
    static wchar_t home_w[4096];
    Dl_info info;
    char real[4096];
    if (getenv("PYTHONHOME")) return;  /* the user's choice; Python reads it itself */
    home[0] = '\0';
    if (dladdr((void *)py.GetVersion, &info) && info.dli_fname && realpath(info.dli_fname, real)) {
        char recorded[4096];
        if (realpath(PYTHON_LIBRARY, recorded) && strcmp(recorded, real) == 0 && is_python_home(PYTHON_HOME)) {
            snprintf(home, sizeof home, "%s", PYTHON_HOME);
        } else {
            for (int up = 0; up < 3 && !home[0]; ++up) {
                char *slash = strrchr(real, '/');
                if (!slash || slash == real) break;
                *slash = '\0';
                if (is_python_home(real)) snprintf(home, sizeof home, "%s", real);
            }
        }
    }
    if (!home[0]) return;  /* let the interpreter find its home from its own build settings */
    if (py.SetPythonHome && mbstowcs(home_w, home, sizeof home_w / sizeof home_w[0]) != (size_t)-1) {
        py.SetPythonHome(home_w);
    } else {
        setenv("PYTHONHOME", home, 0);
    }
}

/* Make a running interpreter available to the slave library; returns NULL or why not. */
static const char *ensure_python(void)
{
    static char problem[8192];
    if (python_ready) return NULL;
    if (!bind_python(RTLD_DEFAULT)) {  /* no Python in the process yet: a native host */
        char tried[4096] = "";
        const char *override = getenv(LIBPYTHON_VARIABLE);
        void *lib = NULL;
        if (override && override[0]) {
            lib = try_libpython(override, tried, sizeof tried);
        } else {
            static const char *const places[] = {
                PYTHON_LIBRARY, PYTHON_SONAME, "/usr/local/lib/" PYTHON_SONAME,
                "/usr/lib/x86_64-linux-gnu/" PYTHON_SONAME, "/usr/lib64/" PYTHON_SONAME, "/usr/lib/" PYTHON_SONAME,
            };
            for (size_t i = 0; !lib && i < sizeof places / sizeof places[0]; ++i)
                if (places[i][0]) lib = try_libpython(places[i], tried, sizeof tried);
        }
        if (!lib) {
            snprintf(problem, sizeof problem,
                     "this FMU runs its model in Python " PYTHON_VERSION " and found no libpython" PYTHON_VERSION
                     " to load: tried %s; set " LIBPYTHON_VARIABLE " to the path of libpython" PYTHON_VERSION ".so", tried);
            return problem;
        }
    }
    if (!py.IsInitialized()) {  /* our own interpreter (or a preloaded, unstarted libpython) */
        set_python_home();
        py.InitializeEx(0);    /* 0: no signal handlers; the host keeps its own */
        py.SaveThread();       /* release the GIL, keep this thread's state */
    }
    python_ready = 1;
    return NULL;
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

/* The message is a printf format (the standard's rule).  The slave library passes the plain text
 * as the message; the shim escapes its '%' so that a formatting host prints the text as it is.  (Hosts
 * that show the format unformatted, as FMPy does, then show '%%' for '%'.) */
static void forward_log(const fmi2CallbackFunctions *host, fmi2String instance, fmi2Status status, fmi2String category, fmi2String message)
{
    if (!host || !host->logger) return;
    if (!message) message = "";
    if (!strchr(message, '%')) {
        host->logger(host->componentEnvironment, instance, status, category, message);
        return;
    }
    size_t n = strlen(message);
    char *escaped = malloc(2 * n + 1), *out = escaped;
    if (!escaped) return;
    for (const char *in = message; *in; ++in) {
        if (*in == '%') *out++ = '%';
        *out++ = *in;
    }
    *out = '\0';
    host->logger(host->componentEnvironment, instance, status, category, escaped);
    free(escaped);
}

static void on_inner_log(fmi2ComponentEnvironment env, fmi2String instance, fmi2Status status,
                         fmi2String category, fmi2String message, ...)
{
    Shim *shim = (Shim *)env;
    if (status > shim->logged && status != fmi2Pending) shim->logged = status;
    if (status == fmi2OK && !shim->logging_on) return;
    forward_log(&shim->host, instance, status, category, message);
}

static fmi2Status settle(Shim *shim, fmi2Status status)
{
    if (shim->logged > status) status = shim->logged;
    shim->logged = fmi2OK;
    return status;
}

#define SHIM ((Shim *)c)
#define BEGIN Shim *shim = SHIM; shim->logged = fmi2OK; adopt_thread();
#define FORWARD(call) return settle(shim, call)

const char *fmi2GetTypesPlatform(void) { return fmi2TypesPlatform; }
const char *fmi2GetVersion(void) { return fmi2Version; }

fmi2Component fmi2Instantiate(fmi2String instanceName, fmi2Type fmuType, fmi2String fmuGUID,
                              fmi2String fmuResourceLocation, const fmi2CallbackFunctions *functions,
                              fmi2Boolean visible, fmi2Boolean loggingOn)
{
    pthread_mutex_lock(&lib_lock);
    const char *problem = ensure_python();
    if (!problem) {
        adopt_thread();
        problem = load_inner();
    }
    if (!problem) ++live_instances;
    pthread_mutex_unlock(&lib_lock);
    if (problem) {
        forward_log(functions, instanceName, fmi2Fatal, "logStatusFatal", problem);
        return NULL;
    }
    Shim *shim = functions ? calloc(1, sizeof *shim) : NULL;
    if (!shim) {
        release_inner();
        return NULL;
    }
    shim->host = *functions;
    shim->to_inner = *functions;
    shim->to_inner.logger = on_inner_log;
    shim->to_inner.componentEnvironment = shim;
    shim->logging_on = loggingOn;
    /* logging on for the slave library: the shim filters instead, so errors always arrive. */
    shim->inner = inner_fmi2Instantiate(instanceName, fmuType, fmuGUID, fmuResourceLocation, &shim->to_inner, visible, fmi2True);
    if (!shim->inner) {
        free(shim);
        release_inner();
        return NULL;
    }
    return shim;
}

void fmi2FreeInstance(fmi2Component c)
{
    if (!c) return;
    adopt_thread();
    inner_fmi2FreeInstance(SHIM->inner);
    free(SHIM);
    release_inner();
}

fmi2Status fmi2SetDebugLogging(fmi2Component c, fmi2Boolean loggingOn, size_t nCategories, const fmi2String categories[])
{
    (void)nCategories; (void)categories;
    SHIM->logging_on = loggingOn;
    return fmi2OK;
}

fmi2Status fmi2SetupExperiment(fmi2Component c, fmi2Boolean toleranceDefined, fmi2Real tolerance,
                               fmi2Real startTime, fmi2Boolean stopTimeDefined, fmi2Real stopTime)
{ BEGIN FORWARD(inner_fmi2SetupExperiment(shim->inner, toleranceDefined, tolerance, startTime, stopTimeDefined, stopTime)); }

fmi2Status fmi2EnterInitializationMode(fmi2Component c) { BEGIN FORWARD(inner_fmi2EnterInitializationMode(shim->inner)); }
fmi2Status fmi2ExitInitializationMode(fmi2Component c) { BEGIN FORWARD(inner_fmi2ExitInitializationMode(shim->inner)); }
fmi2Status fmi2Terminate(fmi2Component c) { BEGIN FORWARD(inner_fmi2Terminate(shim->inner)); }
fmi2Status fmi2Reset(fmi2Component c) { BEGIN FORWARD(inner_fmi2Reset(shim->inner)); }

#define GETSET(name, type) \
    fmi2Status name(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, type value[]) \
    { BEGIN FORWARD(inner_##name(shim->inner, vr, nvr, value)); }
GETSET(fmi2GetReal, fmi2Real)
GETSET(fmi2GetInteger, fmi2Integer)
GETSET(fmi2GetBoolean, fmi2Boolean)
GETSET(fmi2GetString, fmi2String)
GETSET(fmi2SetReal, const fmi2Real)
GETSET(fmi2SetInteger, const fmi2Integer)
GETSET(fmi2SetBoolean, const fmi2Boolean)
GETSET(fmi2SetString, const fmi2String)
#undef GETSET

fmi2Status fmi2GetFMUstate(fmi2Component c, fmi2FMUstate *state) { BEGIN FORWARD(inner_fmi2GetFMUstate(shim->inner, state)); }
fmi2Status fmi2SetFMUstate(fmi2Component c, fmi2FMUstate state) { BEGIN FORWARD(inner_fmi2SetFMUstate(shim->inner, state)); }
fmi2Status fmi2FreeFMUstate(fmi2Component c, fmi2FMUstate *state) { BEGIN FORWARD(inner_fmi2FreeFMUstate(shim->inner, state)); }
fmi2Status fmi2SerializedFMUstateSize(fmi2Component c, fmi2FMUstate state, size_t *size)
{ BEGIN FORWARD(inner_fmi2SerializedFMUstateSize(shim->inner, state, size)); }
fmi2Status fmi2SerializeFMUstate(fmi2Component c, fmi2FMUstate state, fmi2Byte bytes[], size_t size)
{ BEGIN FORWARD(inner_fmi2SerializeFMUstate(shim->inner, state, bytes, size)); }
fmi2Status fmi2DeSerializeFMUstate(fmi2Component c, const fmi2Byte bytes[], size_t size, fmi2FMUstate *state)
{ BEGIN FORWARD(inner_fmi2DeSerializeFMUstate(shim->inner, bytes, size, state)); }

fmi2Status fmi2GetDirectionalDerivative(fmi2Component c, const fmi2ValueReference vUnknown[], size_t nUnknown,
                                        const fmi2ValueReference vKnown[], size_t nKnown, const fmi2Real dvKnown[], fmi2Real dvUnknown[])
{ BEGIN FORWARD(inner_fmi2GetDirectionalDerivative(shim->inner, vUnknown, nUnknown, vKnown, nKnown, dvKnown, dvUnknown)); }
fmi2Status fmi2SetRealInputDerivatives(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, const fmi2Integer order[], const fmi2Real value[])
{ BEGIN FORWARD(inner_fmi2SetRealInputDerivatives(shim->inner, vr, nvr, order, value)); }
fmi2Status fmi2GetRealOutputDerivatives(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, const fmi2Integer order[], fmi2Real value[])
{ BEGIN FORWARD(inner_fmi2GetRealOutputDerivatives(shim->inner, vr, nvr, order, value)); }

fmi2Status fmi2DoStep(fmi2Component c, fmi2Real currentCommunicationPoint, fmi2Real communicationStepSize, fmi2Boolean noSetFMUStatePriorToCurrentPoint)
{ BEGIN FORWARD(inner_fmi2DoStep(shim->inner, currentCommunicationPoint, communicationStepSize, noSetFMUStatePriorToCurrentPoint)); }
fmi2Status fmi2CancelStep(fmi2Component c) { BEGIN FORWARD(inner_fmi2CancelStep(shim->inner)); }

fmi2Status fmi2GetStatus(fmi2Component c, const fmi2StatusKind s, fmi2Status *value) { BEGIN FORWARD(inner_fmi2GetStatus(shim->inner, s, value)); }
fmi2Status fmi2GetRealStatus(fmi2Component c, const fmi2StatusKind s, fmi2Real *value) { BEGIN FORWARD(inner_fmi2GetRealStatus(shim->inner, s, value)); }
fmi2Status fmi2GetIntegerStatus(fmi2Component c, const fmi2StatusKind s, fmi2Integer *value) { BEGIN FORWARD(inner_fmi2GetIntegerStatus(shim->inner, s, value)); }
fmi2Status fmi2GetBooleanStatus(fmi2Component c, const fmi2StatusKind s, fmi2Boolean *value) { BEGIN FORWARD(inner_fmi2GetBooleanStatus(shim->inner, s, value)); }
fmi2Status fmi2GetStringStatus(fmi2Component c, const fmi2StatusKind s, fmi2String *value) { BEGIN FORWARD(inner_fmi2GetStringStatus(shim->inner, s, value)); }
