/*
 * The Linux library of each of our FMUs, the one the host loads: it brings the Python the model
 * runs in, then forwards every FMI call to python_slave.c (shipped beside it as
 * <modelIdentifier>.python.so, which runs the Python slave) and makes the statuses honest.
 *
 * 1. Python for a host that has none.  The slave library leaves the Python C-API unresolved: it
 *    runs in the interpreter of the process that loads it (the stable ABI of 3.10, so any CPython
 *    3.10 or newer).  A Python host (FMPy, libcosimpy) has one.  A host that loaded a libpython
 *    privately (RTLD_LOCAL) has one too, which is made visible and used (see find_private).  A
 *    native host (OMSimulator's command line, Dymola, Simulink, a C program) has none, so before
 *    the slave library is loaded this one loads a libpython with RTLD_GLOBAL: the one a
 *    self-contained build carries (binaries/linux64/python/), else the one LIBPYTHON_VARIABLE
 *    names, else the machine's (machine_python: the build's version first, then any other from
 *    3.10 on).  It starts it with its home found beside the library, reading nothing from the
 *    host's environment, without site-packages and without signal handlers (the host's Ctrl-C
 *    stays the host's).  When nothing fits, fmi2Instantiate fails with a message naming what was
 *    looked for and refused, and the ways out.
 * 2. One interpreter per process, never finalized.  Every FMU carries its own copy of these
 *    libraries; whichever comes first starts the interpreter and none finalizes it (pythonfmu's
 *    library did, when its last instance went, and with two FMUs in one native process the one
 *    freed first killed the interpreter the other was still using).
 * 3. One Python thread state per host thread, kept.  The first call from a thread that has none
 *    (any native host's thread) gives it one that stays, so that each later call only takes the
 *    GIL (creating and destroying a thread state around every call was half the cost of a step).
 * 4. Statuses and messages.  The slave library's status is pythonfmu's: what the slave's method
 *    answered, never what it logged (python_slave.c), and this library passes it on.  With debug
 *    logging off the slave library hands on only the messages of a call that does not return
 *    fmi2OK (the standard asks for a message then), and of those this library forwards the
 *    warnings and errors; with logging on, every message, and when the host chose categories, of
 *    what is below fmi2Error only those categories.
 * The build writes python_build.h: PYTHON_MINOR (11), PYTHON_LIBRARY, PYTHON_BUNDLED (the
 * carried libpython, relative to this library's folder), LIBPYTHON_VARIABLE and INNER_SUFFIX;
 * a self-contained build defines SELF_CONTAINED.
 */
#include "python_host.inc"

typedef struct {
    fmi2Component inner;
    fmi2CallbackFunctions host;      /* the host's callbacks */
    fmi2CallbackFunctions to_inner;  /* ours, handed to the slave library (it keeps the pointer) */
    fmi2Boolean logging_on;
    Categories chosen;               /* the categories the host chose, or none */
} Shim;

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
    if (!escaped) {
        host->logger(host->componentEnvironment, instance, status, category, "(no memory left for the text of this message)");
        return;
    }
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
    if (status == fmi2OK && !shim->logging_on) return;
    if (!categories_pass(&shim->chosen, status >= fmi2Error, category)) return;
    forward_log(&shim->host, instance, status, category, message);
}

#define SHIM ((Shim *)c)
#define BEGIN Shim *shim = SHIM; adopt_thread();
#define FORWARD(call) return call

const char *fmi2GetTypesPlatform(void) { return fmi2TypesPlatform; }
const char *fmi2GetVersion(void) { return fmi2Version; }

fmi2Component fmi2Instantiate(fmi2String instanceName, fmi2Type fmuType, fmi2String fmuGUID,
                              fmi2String fmuResourceLocation, const fmi2CallbackFunctions *functions,
                              fmi2Boolean visible, fmi2Boolean loggingOn)
{
    const char *problem = acquire_inner();
    if (problem) {
        forward_log(functions, instanceName, fmi2Fatal, "logStatusFatal", problem);
        return NULL;
    }
    Shim *shim = functions ? calloc(1, sizeof *shim) : NULL;
    if (!shim) {
        if (functions) forward_log(functions, instanceName, fmi2Fatal, "logStatusFatal", "fmi2Instantiate: out of memory");
        release_inner();
        return NULL;
    }
    shim->host = *functions;
    shim->to_inner = *functions;
    shim->to_inner.logger = on_inner_log;
    shim->to_inner.componentEnvironment = shim;
    shim->logging_on = loggingOn;
    shim->inner = inner_fmi2Instantiate(instanceName, fmuType, fmuGUID, fmuResourceLocation, &shim->to_inner, visible, loggingOn);
    if (!shim->inner) {
        free(shim);
        release_inner();
        return NULL;
    }
    return shim;
}

void fmi2FreeInstance(fmi2Component c)
{
    if (!c) return;  /* no thread state adopted for the last call: the slave library takes the GIL as any thread may */
    inner_fmi2FreeInstance(SHIM->inner);
    categories_clear(&SHIM->chosen);
    free(SHIM);
    release_inner();
}

fmi2Status fmi2SetDebugLogging(fmi2Component c, fmi2Boolean loggingOn, size_t nCategories, const fmi2String categories[])
{
    SHIM->logging_on = loggingOn;
    inner_fmi2SetDebugLogging(SHIM->inner, loggingOn, 0, NULL);  /* whether a successful call's messages go at all */
    if (categories_choose(&SHIM->chosen, loggingOn ? nCategories : 0, categories)) return fmi2OK;
    forward_log(&SHIM->host, "", fmi2Error, "logStatusError", "fmi2SetDebugLogging: out of memory for the categories");
    return fmi2Error;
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
