/*
 * The library of each of our FMI 2.0 FMUs, the one the host loads: it brings the Python the model
 * runs in, then serves every FMI call through the slave library's interface (slave_api.h;
 * python_slave.c, shipped beside it as <modelIdentifier>.python.so, runs the Python slave), in
 * FMI 2.0's words: the resource URI read as a path, the status queries answered from the slave
 * library's time and termination, what the FMU does not offer refused by name.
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
 * 4. Model exchange, for an FMU whose model offers it (its description then has a ModelExchange
 *    element): fmi2Instantiate with fmi2ModelExchange, and the model exchange calls forwarded to
 *    the slave library's (python_slave_exchange.inc), each refused on an instance made for the
 *    other interface, as fmi2DoStep is on one made for model exchange.
 * 5. Statuses and messages.  The slave library's status is pythonfmu's: what the slave's method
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
#include "fmi2Functions.h"

typedef struct {
    void *inner;
    fmi2CallbackFunctions host;      /* the host's callbacks */
    char *name;
    fmi2Boolean logging_on;
    Categories chosen;               /* the categories the host chose, or none */
    int model_exchange;              /* instantiated as fmi2ModelExchange */
} Shim;

/* FMI 2.0's words for the slave library's messages. */
static const SlaveNames NAMES = {
    "fmi2", "fmi2Instantiate", "fmi2SetupExperiment", "fmi2EnterInitializationMode", "fmi2ExitInitializationMode",
    "fmi2Terminate", "fmi2Reset", "fmi2DoStep", "fmi2GetReal", "fmi2SetReal", "fmi2GetInteger", "fmi2SetInteger",
    "fmi2GetBoolean", "fmi2SetBoolean", "fmi2GetString", "fmi2SetString", "fmi2GetFMUstate", "fmi2SetFMUstate",
    "fmi2FreeFMUstate", "fmi2SerializedFMUstateSize", "fmi2SerializeFMUstate", "fmi2DeSerializeFMUstate",
    "fmi2SetTime", {"fmi2GetContinuousStates", "fmi2SetContinuousStates", "fmi2GetDerivatives", "fmi2GetEventIndicators",
    "fmi2GetNominalsOfContinuousStates"}, "fmi2EnterEventMode", "fmi2EnterContinuousTimeMode", "fmi2NewDiscreteStates",
    "fmi2CompletedIntegratorStep",
};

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

static void on_inner_log(void *env, const char *instance, int status, const char *category, const char *message)
{
    Shim *shim = (Shim *)env;
    if (status == fmi2OK && !shim->logging_on) return;
    if (!categories_pass(&shim->chosen, status >= fmi2Error, category)) return;
    forward_log(&shim->host, instance, (fmi2Status)status, category, message);
}

static int hex(char ch) { return ch >= '0' && ch <= '9' ? ch - '0' : ch >= 'a' && ch <= 'f' ? ch - 'a' + 10 : ch >= 'A' && ch <= 'F' ? ch - 'A' + 10 : -1; }

/* fmuResourceLocation (file:///path, file:/path, file://localhost/path, %-escapes) -> a path;
 * NULL with the reason in *problem. */
static char *resource_path(const char *uri, const char **problem)
{
    *problem = "no fmuResourceLocation given";
    if (!uri) return NULL;
    const char *p = uri;
    if (strncmp(p, "file://localhost/", 17) == 0) p += 16;
    else if (strncmp(p, "file:///", 8) == 0) p += 7;
    else if (strncmp(p, "file:/", 6) == 0) p += 5;
#if defined(_WIN32)
    if (p[0] == '/' && p[1] && p[2] == ':') ++p;  /* file:///C:/... is C:/... */
#endif
    char *path = malloc(strlen(p) + 1), *out = path;
    if (!path) { *problem = "out of memory"; return NULL; }
    for (; *p; ++p) {
        if (*p == '%' && hex(p[1]) >= 0 && hex(p[2]) >= 0) { *out++ = (char)(hex(p[1]) * 16 + hex(p[2])); p += 2; }
        else *out++ = *p;
    }
    *out = '\0';
    size_t n = strlen(path);
    while (n > 1 && path[n - 1] == '/') path[--n] = '\0';
    return path;
}


#define SHIM ((Shim *)c)
#define BEGIN Shim *shim = SHIM; adopt_thread();
#define FORWARD(call) return (fmi2Status)(call)

const char *fmi2GetTypesPlatform(void) { return fmi2TypesPlatform; }
const char *fmi2GetVersion(void) { return fmi2Version; }

fmi2Component fmi2Instantiate(fmi2String instanceName, fmi2Type fmuType, fmi2String fmuGUID,
                              fmi2String fmuResourceLocation, const fmi2CallbackFunctions *functions,
                              fmi2Boolean visible, fmi2Boolean loggingOn)
{
    (void)fmuGUID;
    if (fmuType != fmi2CoSimulation && fmuType != fmi2ModelExchange) {
        forward_log(functions, instanceName, fmi2Fatal, "logStatusFatal", "fmi2Instantiate: fmuType is neither fmi2CoSimulation nor fmi2ModelExchange");
        return NULL;
    }
    const char *no_resources = "";
    char *resources = resource_path(fmuResourceLocation, &no_resources);
    if (!resources) {
        forward_log(functions, instanceName, fmi2Fatal, "logStatusFatal", no_resources);
        return NULL;
    }
    const char *problem = acquire_inner();
    if (problem) {
        forward_log(functions, instanceName, fmi2Fatal, "logStatusFatal", problem);
        free(resources);
        return NULL;
    }
    Shim *shim = functions ? calloc(1, sizeof *shim) : NULL;
    char *name = shim ? strdup(instanceName ? instanceName : "") : NULL;
    if (!name) {
        if (functions) forward_log(functions, instanceName, fmi2Fatal, "logStatusFatal", "fmi2Instantiate: out of memory");
        free(shim); free(resources);
        release_inner();
        return NULL;
    }
    shim->host = *functions;
    shim->name = name;
    shim->logging_on = loggingOn;
    shim->model_exchange = fmuType == fmi2ModelExchange;
    shim->inner = slave_instantiate(instanceName, resources, visible, loggingOn, on_inner_log, shim, &NAMES, fmuType == fmi2ModelExchange);
    free(resources);
    if (!shim->inner) {
        free(shim->name); free(shim);
        release_inner();
        return NULL;
    }
    return shim;
}

void fmi2FreeInstance(fmi2Component c)
{
    if (!c) return;  /* no thread state adopted for the last call: the slave library takes the GIL as any thread may */
    slave_free(SHIM->inner);
    categories_clear(&SHIM->chosen);
    free(SHIM->name);
    free(SHIM);
    release_inner();
}

fmi2Status fmi2SetDebugLogging(fmi2Component c, fmi2Boolean loggingOn, size_t nCategories, const fmi2String categories[])
{
    SHIM->logging_on = loggingOn;
    slave_set_logging(SHIM->inner, loggingOn);  /* whether a successful call's messages go at all */
    if (categories_choose(&SHIM->chosen, loggingOn ? nCategories : 0, categories)) return fmi2OK;
    forward_log(&SHIM->host, "", fmi2Error, "logStatusError", "fmi2SetDebugLogging: out of memory for the categories");
    return fmi2Error;
}

fmi2Status fmi2SetupExperiment(fmi2Component c, fmi2Boolean toleranceDefined, fmi2Real tolerance,
                               fmi2Real startTime, fmi2Boolean stopTimeDefined, fmi2Real stopTime)
{ BEGIN FORWARD(slave_setup(shim->inner, toleranceDefined, tolerance, startTime, stopTimeDefined, stopTime)); }

fmi2Status fmi2EnterInitializationMode(fmi2Component c) { BEGIN FORWARD(slave_enter_initialization(shim->inner)); }
fmi2Status fmi2ExitInitializationMode(fmi2Component c) { BEGIN FORWARD(slave_exit_initialization(shim->inner)); }
fmi2Status fmi2Terminate(fmi2Component c) { BEGIN FORWARD(slave_terminate(shim->inner)); }
fmi2Status fmi2Reset(fmi2Component c) { BEGIN FORWARD(slave_reset(shim->inner)); }

/* fmi2Integer is int and fmi2String const char *, as the slave library takes them; fmi2Boolean
 * is int too. */
#define GETSET(name, type, call) \
    fmi2Status name(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, type value[]) \
    { BEGIN FORWARD(call(shim->inner, vr, nvr, value)); }
GETSET(fmi2GetReal, fmi2Real, slave_get_real)
GETSET(fmi2GetInteger, fmi2Integer, slave_get_integer)
GETSET(fmi2GetBoolean, fmi2Boolean, slave_get_boolean)
GETSET(fmi2GetString, fmi2String, slave_get_string)
GETSET(fmi2SetReal, const fmi2Real, slave_set_real)
GETSET(fmi2SetInteger, const fmi2Integer, slave_set_integer)
GETSET(fmi2SetBoolean, const fmi2Boolean, slave_set_boolean)
GETSET(fmi2SetString, const fmi2String, slave_set_string)
#undef GETSET

fmi2Status fmi2GetFMUstate(fmi2Component c, fmi2FMUstate *state) { BEGIN FORWARD(slave_get_state(shim->inner, state)); }
fmi2Status fmi2SetFMUstate(fmi2Component c, fmi2FMUstate state) { BEGIN FORWARD(slave_set_state(shim->inner, state)); }
fmi2Status fmi2FreeFMUstate(fmi2Component c, fmi2FMUstate *state) { BEGIN FORWARD(slave_free_state(shim->inner, state)); }
fmi2Status fmi2SerializedFMUstateSize(fmi2Component c, fmi2FMUstate state, size_t *size)
{ BEGIN FORWARD(slave_state_size(shim->inner, state, size)); }
fmi2Status fmi2SerializeFMUstate(fmi2Component c, fmi2FMUstate state, fmi2Byte bytes[], size_t size)
{ BEGIN FORWARD(slave_serialize_state(shim->inner, state, (unsigned char *)bytes, size)); }
fmi2Status fmi2DeSerializeFMUstate(fmi2Component c, const fmi2Byte bytes[], size_t size, fmi2FMUstate *state)
{ BEGIN FORWARD(slave_deserialize_state(shim->inner, (const unsigned char *)bytes, size, state)); }

fmi2Status fmi2DoStep(fmi2Component c, fmi2Real currentCommunicationPoint, fmi2Real communicationStepSize, fmi2Boolean noSetFMUStatePriorToCurrentPoint)
{
    (void)noSetFMUStatePriorToCurrentPoint;
    BEGIN
    if (shim->model_exchange) {
        on_inner_log(shim, shim->name, fmi2Error, "logStatusError", "fmi2DoStep: this instance was instantiated as "
                     "fmi2ModelExchange, which its host integrates (fmi2SetTime, fmi2GetDerivatives, ...)");
        return fmi2Error;
    }
    FORWARD(slave_do_step(shim->inner, currentCommunicationPoint, communicationStepSize));
}
fmi2Status fmi2CancelStep(fmi2Component c) { (void)c; return fmi2Error; }  /* fmi2DoStep never returns fmi2Pending */

/* -- model exchange (an FMU whose model offers it: its description has a ModelExchange element) ---- */

/* A model exchange call on an instance made for co-simulation: refused by name, as the standard's
 * state machine has no place for it. */
static fmi2Status not_exchange(fmi2Component c, const char *function)
{
    char message[256];
    snprintf(message, sizeof message, "%s: this instance was instantiated as fmi2CoSimulation; model exchange calls need "
             "one instantiated as fmi2ModelExchange", function);
    on_inner_log(SHIM, SHIM->name, fmi2Error, "logStatusError", message);
    return fmi2Error;
}
#define EXCHANGE BEGIN if (!shim->model_exchange) return not_exchange(c, __func__);  /* the calling function's own name */

fmi2Status fmi2SetTime(fmi2Component c, fmi2Real time) { EXCHANGE FORWARD(slave_set_time(shim->inner, time)); }
fmi2Status fmi2SetContinuousStates(fmi2Component c, const fmi2Real x[], size_t nx)
{ EXCHANGE FORWARD(slave_vector(shim->inner, SLAVE_SET_STATES, (fmi2Real *)x, nx)); }  /* read, never written */
fmi2Status fmi2GetContinuousStates(fmi2Component c, fmi2Real x[], size_t nx) { EXCHANGE FORWARD(slave_vector(shim->inner, SLAVE_STATES, x, nx)); }
fmi2Status fmi2GetDerivatives(fmi2Component c, fmi2Real derivatives[], size_t nx)
{ EXCHANGE FORWARD(slave_vector(shim->inner, SLAVE_DERIVATIVES, derivatives, nx)); }
fmi2Status fmi2GetEventIndicators(fmi2Component c, fmi2Real indicators[], size_t ni)
{ EXCHANGE FORWARD(slave_vector(shim->inner, SLAVE_EVENT_INDICATORS, indicators, ni)); }
fmi2Status fmi2GetNominalsOfContinuousStates(fmi2Component c, fmi2Real nominals[], size_t nx)
{ EXCHANGE FORWARD(slave_vector(shim->inner, SLAVE_NOMINALS, nominals, nx)); }
fmi2Status fmi2EnterEventMode(fmi2Component c) { EXCHANGE FORWARD(slave_enter_mode(shim->inner, 1)); }
fmi2Status fmi2EnterContinuousTimeMode(fmi2Component c) { EXCHANGE FORWARD(slave_enter_mode(shim->inner, 0)); }

fmi2Status fmi2NewDiscreteStates(fmi2Component c, fmi2EventInfo *info)
{
    EXCHANGE
    SlaveEvents events;
    int status = slave_update_discrete_states(shim->inner, &events);
    info->newDiscreteStatesNeeded = events.need_update ? fmi2True : fmi2False;
    info->terminateSimulation = events.terminate ? fmi2True : fmi2False;
    info->nominalsOfContinuousStatesChanged = events.nominals_changed ? fmi2True : fmi2False;
    info->valuesOfContinuousStatesChanged = events.values_changed ? fmi2True : fmi2False;
    info->nextEventTimeDefined = events.next_event_defined ? fmi2True : fmi2False;
    info->nextEventTime = events.next_event_time;
    return (fmi2Status)status;
}

fmi2Status fmi2CompletedIntegratorStep(fmi2Component c, fmi2Boolean noSetFMUStatePriorToCurrentPoint, fmi2Boolean *enterEventMode,
                                       fmi2Boolean *terminateSimulation)
{
    (void)noSetFMUStatePriorToCurrentPoint;
    EXCHANGE
    int enter = 0, terminate = 0, status = slave_completed_integrator_step(shim->inner, &enter, &terminate);
    *enterEventMode = enter ? fmi2True : fmi2False;
    *terminateSimulation = terminate ? fmi2True : fmi2False;
    return (fmi2Status)status;
}

/* -- what our FMUs do not offer (their modelDescription says so) --------------------------------- */

static fmi2Status unsupported(fmi2Component c, const char *function)
{
    char message[256];
    snprintf(message, sizeof message, "%s is not supported by this FMU", function);
    on_inner_log(SHIM, SHIM->name, fmi2Error, "logStatusError", message);
    return fmi2Error;
}

fmi2Status fmi2GetDirectionalDerivative(fmi2Component c, const fmi2ValueReference vUnknown[], size_t nUnknown,
                                        const fmi2ValueReference vKnown[], size_t nKnown, const fmi2Real dvKnown[], fmi2Real dvUnknown[])
{ (void)vUnknown; (void)nUnknown; (void)vKnown; (void)nKnown; (void)dvKnown; (void)dvUnknown; return unsupported(c, "fmi2GetDirectionalDerivative"); }
fmi2Status fmi2SetRealInputDerivatives(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, const fmi2Integer order[], const fmi2Real value[])
{ (void)vr; (void)nvr; (void)order; (void)value; return unsupported(c, "fmi2SetRealInputDerivatives"); }
fmi2Status fmi2GetRealOutputDerivatives(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, const fmi2Integer order[], fmi2Real value[])
{ (void)vr; (void)nvr; (void)order; (void)value; return unsupported(c, "fmi2GetRealOutputDerivatives"); }

/* After a refused step (fmi2Discard) a master asks whether the slave wants to terminate and when
 * it last stepped successfully; nothing else is known (no step is ever pending): fmi2Discard. */
fmi2Status fmi2GetStatus(fmi2Component c, const fmi2StatusKind s, fmi2Status *value) { (void)c; (void)s; (void)value; return fmi2Discard; }
fmi2Status fmi2GetIntegerStatus(fmi2Component c, const fmi2StatusKind s, fmi2Integer *value) { (void)c; (void)s; (void)value; return fmi2Discard; }
fmi2Status fmi2GetStringStatus(fmi2Component c, const fmi2StatusKind s, fmi2String *value) { (void)c; (void)s; (void)value; return fmi2Discard; }

fmi2Status fmi2GetRealStatus(fmi2Component c, const fmi2StatusKind s, fmi2Real *value)
{
    if (s != fmi2LastSuccessfulTime) return fmi2Discard;
    *value = slave_time(SHIM->inner);
    return fmi2OK;
}

fmi2Status fmi2GetBooleanStatus(fmi2Component c, const fmi2StatusKind s, fmi2Boolean *value)
{
    if (s != fmi2Terminated) return fmi2Discard;
    *value = slave_terminated(SHIM->inner) ? fmi2True : fmi2False;
    return fmi2OK;
}
