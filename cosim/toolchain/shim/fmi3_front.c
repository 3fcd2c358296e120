/*
 * The Linux library of each of our FMI 3.0 FMUs, the one the host loads.  It brings Python into
 * the process exactly as the FMI 2.0 front (fmi2_front.c) does (python_host.inc, shared), and
 * serves the FMI 3.0 co-simulation API on top of the slave library (python_slave.c), the very
 * library and Python slave the FMI 2.0 FMUs run: one model code, two standards.
 *
 * The translation, call by call:
 * - fmi3InstantiateCoSimulation -> fmi2Instantiate (the resource path becomes a file URI); event
 *   mode and early return are not offered (hasEventMode="false"), asking for them is refused.
 * - fmi3EnterInitializationMode -> fmi2SetupExperiment + fmi2EnterInitializationMode.
 * - fmi3GetFloat64/Int32/Boolean/String and their setters -> fmi2GetReal/Integer/Boolean/String
 *   (Booleans converted between fmi3's bool and fmi2's int).  Every variable is a scalar, so
 *   nValues must equal nValueReferences.  The other types (Float32, the 8-, 16- and 64-bit and
 *   unsigned integers, Binary, Clock) have no variables here: any value reference given for them
 *   is refused by name with fmi3Error.
 * - The independent variable time (TIME_VALUE_REFERENCE, beyond the slave's value references)
 *   is this library's: the start time, then the end of each step; it cannot be set.
 * - fmi3DoStep -> fmi2DoStep; terminateSimulation and lastSuccessfulTime are the slave
 *   library's fmi2Terminated (a refused step, or a PythonFMU3 model's terminateSimulation with the
 *   step taken) and fmi2LastSuccessfulTime; no event, no early return.
 * - FMU state and its serialization: the slave library's, with this library's time beside it;
 *   fmi3Reset and fmi3Terminate: one to one.
 * - Everything else (model exchange, scheduled execution, derivatives, clocks, configuration
 *   mode, event mode): fmi3Error with a message; the modelDescription offers none of it.
 * The slave's messages name the FMI 3.0 call (fmi3DoStep, not the fmi2DoStep it was made of).
 * Statuses and messages as in the 2.0 front: the slave library's status is what the slave's
 * method answered (pythonfmu's rule, python_slave.c), and a call made of several returns the worst
 * of them; with logging off only the warnings and errors of a call that does not return fmi3OK
 * reach the host's logMessage, with logging on every message, and of what is below fmi3Error
 * only the categories the host chose, if it chose any.  FMI 3.0 messages are plain text, so nothing is escaped.
 */
#include "python_host.inc"
#include <ctype.h>
#include "fmi3Functions.h"

typedef struct State3 State3;

typedef struct {
    fmi2Component inner;
    fmi2CallbackFunctions to_inner;  /* ours, handed to the slave library (it keeps the pointer) */
    fmi3InstanceEnvironment environment;
    fmi3LogMessageCallback log;
    char *name;
    int logging_on;
    Categories chosen;               /* the categories the host chose, or none */
    double time;                     /* the independent variable: the start time, then each step's end */
} Instance3;

static void drop(Instance3 *in, State3 *state);

static void host_log(Instance3 *in, fmi3Status status, const char *category, const char *message)
{
    if (in->log) in->log(in->environment, status, category, message ? message : "");
}

/* The FMI 2.0 functions the slave library and the slaves name in their messages, as an FMI 3.0
 * host knows them (the call that made each one, above). */
static const char *const NAMES_IN_FMI3[][2] = {
    {"fmi2Instantiate", "fmi3InstantiateCoSimulation"}, {"fmi2SetupExperiment", "fmi3EnterInitializationMode"},
    {"fmi2EnterInitializationMode", "fmi3EnterInitializationMode"}, {"fmi2ExitInitializationMode", "fmi3ExitInitializationMode"},
    {"fmi2DoStep", "fmi3DoStep"}, {"fmi2Terminate", "fmi3Terminate"}, {"fmi2Reset", "fmi3Reset"},
    {"fmi2GetReal", "fmi3GetFloat64"}, {"fmi2SetReal", "fmi3SetFloat64"}, {"fmi2GetInteger", "fmi3GetInt32"},
    {"fmi2SetInteger", "fmi3SetInt32"}, {"fmi2GetBoolean", "fmi3GetBoolean"}, {"fmi2SetBoolean", "fmi3SetBoolean"},
    {"fmi2GetString", "fmi3GetString"}, {"fmi2SetString", "fmi3SetString"}, {"fmi2GetFMUstate", "fmi3GetFMUState"},
    {"fmi2SetFMUstate", "fmi3SetFMUState"}, {"fmi2FreeFMUstate", "fmi3FreeFMUState"},
    {"fmi2SerializedFMUstateSize", "fmi3SerializedFMUStateSize"}, {"fmi2SerializeFMUstate", "fmi3SerializeFMUState"},
    {"fmi2DeSerializeFMUstate", "fmi3DeserializeFMUState"},
};

/* `message` with each FMI 2.0 function name of NAMES_IN_FMI3 as FMI 3.0's, a new string; NULL
 * when it names none (or out of memory: then it goes as it is). */
static char *in_fmi3_words(const char *message)
{
    if (!strstr(message, "fmi2")) return NULL;
    size_t size = 2 * strlen(message) + 64, used = 0;  /* no name grows by more than its double */
    char *out = malloc(size);
    if (!out) return NULL;
    for (const char *p = message; *p;) {
        size_t word = 0;
        while (isalnum((unsigned char)p[word]) || p[word] == '_') ++word;
        const char *instead = NULL;
        for (size_t i = 0; word && i < sizeof NAMES_IN_FMI3 / sizeof NAMES_IN_FMI3[0]; ++i)
            if (strlen(NAMES_IN_FMI3[i][0]) == word && strncmp(p, NAMES_IN_FMI3[i][0], word) == 0) instead = NAMES_IN_FMI3[i][1];
        size_t n = word ? (instead ? strlen(instead) : word) : 1;
        memcpy(out + used, instead ? instead : p, n);
        used += n;
        p += word ? word : 1;
    }
    out[used] = '\0';
    return out;
}

static void on_inner_log(fmi2ComponentEnvironment env, fmi2String instance, fmi2Status status,
                         fmi2String category, fmi2String message, ...)
{
    (void)instance;
    Instance3 *in = (Instance3 *)env;
    if (status == fmi2Pending) status = fmi2OK;
    if (status == fmi2OK && !in->logging_on) return;
    if (!categories_pass(&in->chosen, status >= fmi2Error, category)) return;
    char *translated = message ? in_fmi3_words(message) : NULL;
    host_log(in, (fmi3Status)status, category, translated ? translated : message);
    free(translated);
}

/* The slave library's status as FMI 3.0's: the two agree from OK to Fatal, and the slave library
 * never returns fmi2Pending (its steps are never asynchronous). */
static fmi3Status settle(fmi2Status status) { return (fmi3Status)status; }

static fmi3Status worse(fmi3Status a, fmi3Status b) { return a > b ? a : b; }

static fmi3Status refuse(fmi3Instance instance, const char *format, ...)
{
    char message[1024];
    va_list args;
    va_start(args, format);
    vsnprintf(message, sizeof message, format, args);
    va_end(args);
    if (instance) host_log((Instance3 *)instance, fmi3Error, "logStatusError", message);
    return fmi3Error;
}

#define SELF ((Instance3 *)instance)
#define BEGIN Instance3 *in = SELF; adopt_thread();
#define FORWARD(call) return settle(call)

const char *fmi3GetVersion(void) { return fmi3Version; }

fmi3Status fmi3SetDebugLogging(fmi3Instance instance, fmi3Boolean loggingOn, size_t nCategories, const fmi3String categories[])
{
    SELF->logging_on = loggingOn;
    inner_fmi2SetDebugLogging(SELF->inner, loggingOn, 0, NULL);  /* whether a successful call's messages go at all */
    if (categories_choose(&SELF->chosen, loggingOn ? nCategories : 0, categories)) return fmi3OK;
    host_log(SELF, fmi3Error, "logStatusError", "fmi3SetDebugLogging: out of memory for the categories");
    return fmi3Error;
}

/* A file URI of a native path, as fmi2Instantiate takes it ('%' and spaces escaped; a Windows
 * path C:\x\ as file:///C:/x/). */
static char *file_uri(const char *path)
{
    size_t n = strlen(path);
    char *uri = malloc(3 * n + 9), *out = uri;
    if (!uri) return NULL;
    out += sprintf(out, path[0] == '/' ? "file://" : "file:///");
    for (const char *p = path; *p; ++p) {
        if (*p == '%' || *p == ' ') out += sprintf(out, "%%%02X", (unsigned char)*p);
#if defined(_WIN32)
        else if (*p == '\\') *out++ = '/';
#endif
        else *out++ = *p;
    }
    *out = '\0';
    return uri;
}

fmi3Instance fmi3InstantiateCoSimulation(fmi3String instanceName, fmi3String instantiationToken, fmi3String resourcePath,
                                         fmi3Boolean visible, fmi3Boolean loggingOn, fmi3Boolean eventModeUsed,
                                         fmi3Boolean earlyReturnAllowed, const fmi3ValueReference requiredIntermediateVariables[],
                                         size_t nRequiredIntermediateVariables, fmi3InstanceEnvironment instanceEnvironment,
                                         fmi3LogMessageCallback logMessage, fmi3IntermediateUpdateCallback intermediateUpdate)
{
    (void)earlyReturnAllowed; (void)requiredIntermediateVariables; (void)nRequiredIntermediateVariables; (void)intermediateUpdate;
    Instance3 probe = {0};
    probe.environment = instanceEnvironment;
    probe.log = logMessage;
    if (eventModeUsed) {  /* early return is only allowed, never used: no need to refuse it */
        host_log(&probe, fmi3Fatal, "logStatusFatal", "fmi3InstantiateCoSimulation: this FMU has no event mode "
                 "(hasEventMode=\"false\"): instantiate it with eventModeUsed = fmi3False");
        return NULL;
    }
    if (!resourcePath) {
        host_log(&probe, fmi3Fatal, "logStatusFatal", "fmi3InstantiateCoSimulation: no resourcePath given; this FMU "
                 "runs the Python model in its resources folder");
        return NULL;
    }
    const char *problem = acquire_inner();
    if (problem) {
        host_log(&probe, fmi3Fatal, "logStatusFatal", problem);
        return NULL;
    }
    Instance3 *in = calloc(1, sizeof *in);
    char *uri = file_uri(resourcePath), *name = strdup(instanceName ? instanceName : "");
    if (!in || !uri || !name) {
        host_log(&probe, fmi3Fatal, "logStatusFatal", "fmi3InstantiateCoSimulation: out of memory");
        free(in); free(uri); free(name);
        release_inner();
        return NULL;
    }
    *in = probe;
    in->name = name;
    in->logging_on = loggingOn;
    in->to_inner.logger = on_inner_log;  /* the slave library calls the logger alone: no memory functions */
    in->to_inner.componentEnvironment = in;
    in->inner = inner_fmi2Instantiate(in->name, fmi2CoSimulation, instantiationToken, uri, &in->to_inner, visible, loggingOn);
    free(uri);
    if (!in->inner) {
        free(in->name); free(in);
        release_inner();
        return NULL;
    }
    return in;
}

fmi3Instance fmi3InstantiateModelExchange(fmi3String instanceName, fmi3String instantiationToken, fmi3String resourcePath,
                                          fmi3Boolean visible, fmi3Boolean loggingOn, fmi3InstanceEnvironment instanceEnvironment,
                                          fmi3LogMessageCallback logMessage)
{
    (void)instanceName; (void)instantiationToken; (void)resourcePath; (void)visible; (void)loggingOn;
    if (logMessage) logMessage(instanceEnvironment, fmi3Fatal, "logStatusFatal", "this FMU supports co-simulation only");
    return NULL;
}

fmi3Instance fmi3InstantiateScheduledExecution(fmi3String instanceName, fmi3String instantiationToken, fmi3String resourcePath,
                                               fmi3Boolean visible, fmi3Boolean loggingOn, fmi3InstanceEnvironment instanceEnvironment,
                                               fmi3LogMessageCallback logMessage, fmi3ClockUpdateCallback clockUpdate,
                                               fmi3LockPreemptionCallback lockPreemption, fmi3UnlockPreemptionCallback unlockPreemption)
{
    (void)instanceName; (void)instantiationToken; (void)resourcePath; (void)visible; (void)loggingOn;
    (void)clockUpdate; (void)lockPreemption; (void)unlockPreemption;
    if (logMessage) logMessage(instanceEnvironment, fmi3Fatal, "logStatusFatal", "this FMU supports co-simulation only");
    return NULL;
}

void fmi3FreeInstance(fmi3Instance instance)
{
    if (!instance) return;  /* no thread state adopted for the last call: the slave library takes the GIL as any thread may */
    inner_fmi2FreeInstance(SELF->inner);
    categories_clear(&SELF->chosen);
    free(SELF->name);
    free(SELF);
    release_inner();
}

fmi3Status fmi3EnterInitializationMode(fmi3Instance instance, fmi3Boolean toleranceDefined, fmi3Float64 tolerance,
                                       fmi3Float64 startTime, fmi3Boolean stopTimeDefined, fmi3Float64 stopTime)
{
    BEGIN
    in->time = startTime;
    fmi3Status status = settle(inner_fmi2SetupExperiment(in->inner, toleranceDefined, tolerance, startTime, stopTimeDefined, stopTime));
    if (status > fmi3Warning) return status;
    return worse(status, settle(inner_fmi2EnterInitializationMode(in->inner)));
}

fmi3Status fmi3ExitInitializationMode(fmi3Instance instance) { BEGIN FORWARD(inner_fmi2ExitInitializationMode(in->inner)); }
fmi3Status fmi3Terminate(fmi3Instance instance) { BEGIN FORWARD(inner_fmi2Terminate(in->inner)); }
fmi3Status fmi3Reset(fmi3Instance instance) { BEGIN in->time = 0.0; FORWARD(inner_fmi2Reset(in->inner)); }

/* -- values ----------------------------------------------------------------------------------- */

/* Scalars only: one value per value reference. */
#define SCALARS(function) \
    if (nValues != nValueReferences) \
        return refuse(instance, function ": %zu values for %zu value references: every variable of this FMU is a scalar, " \
                      "so the counts must be equal", nValues, nValueReferences);

static int asks_time(const fmi3ValueReference valueReferences[], size_t nValueReferences)
{
    for (size_t i = 0; i < nValueReferences; ++i) if (valueReferences[i] == TIME_VALUE_REFERENCE) return 1;
    return 0;
}

fmi3Status fmi3GetFloat64(fmi3Instance instance, const fmi3ValueReference valueReferences[], size_t nValueReferences,
                          fmi3Float64 values[], size_t nValues)
{
    SCALARS("fmi3GetFloat64")
    BEGIN
    if (!asks_time(valueReferences, nValueReferences)) FORWARD(inner_fmi2GetReal(in->inner, valueReferences, nValueReferences, values));
    fmi3Status worst = fmi3OK;  /* time among them: one value at a time */
    for (size_t i = 0; i < nValueReferences && worst <= fmi3Warning; ++i) {
        if (valueReferences[i] == TIME_VALUE_REFERENCE) { values[i] = in->time; continue; }
        worst = worse(worst, settle(inner_fmi2GetReal(in->inner, &valueReferences[i], 1, &values[i])));
    }
    return worst;
}

fmi3Status fmi3SetFloat64(fmi3Instance instance, const fmi3ValueReference valueReferences[], size_t nValueReferences,
                          const fmi3Float64 values[], size_t nValues)
{
    SCALARS("fmi3SetFloat64")
    if (asks_time(valueReferences, nValueReferences))
        return refuse(instance, "fmi3SetFloat64: time (value reference %u) is the independent variable: it cannot be set",
                      TIME_VALUE_REFERENCE);
    BEGIN FORWARD(inner_fmi2SetReal(in->inner, valueReferences, nValueReferences, values));
}

/* The types whose values the slave library takes as they are: Int32 as fmi2Integer (both int),
 * String as fmi2String (both const char *). */
#define ONE_TO_ONE(function, ctype, slave_call) \
    fmi3Status function(fmi3Instance instance, const fmi3ValueReference valueReferences[], size_t nValueReferences, \
                        ctype values[], size_t nValues) \
    { \
        SCALARS(#function) \
        BEGIN FORWARD(slave_call(in->inner, valueReferences, nValueReferences, values)); \
    }
ONE_TO_ONE(fmi3GetInt32, fmi3Int32, inner_fmi2GetInteger)
ONE_TO_ONE(fmi3SetInt32, const fmi3Int32, inner_fmi2SetInteger)
ONE_TO_ONE(fmi3GetString, fmi3String, inner_fmi2GetString)
ONE_TO_ONE(fmi3SetString, const fmi3String, inner_fmi2SetString)
#undef ONE_TO_ONE

fmi3Status fmi3GetBoolean(fmi3Instance instance, const fmi3ValueReference valueReferences[], size_t nValueReferences,
                          fmi3Boolean values[], size_t nValues)
{
    SCALARS("fmi3GetBoolean")
    fmi2Boolean *got = calloc(nValues ? nValues : 1, sizeof *got);
    if (!got) return refuse(instance, "fmi3GetBoolean: out of memory");
    BEGIN
    fmi3Status status = settle(inner_fmi2GetBoolean(in->inner, valueReferences, nValueReferences, got));
    for (size_t i = 0; i < nValues; ++i) values[i] = got[i] != fmi2False;
    free(got);
    return status;
}

fmi3Status fmi3SetBoolean(fmi3Instance instance, const fmi3ValueReference valueReferences[], size_t nValueReferences,
                          const fmi3Boolean values[], size_t nValues)
{
    SCALARS("fmi3SetBoolean")
    fmi2Boolean *given = calloc(nValues ? nValues : 1, sizeof *given);
    if (!given) return refuse(instance, "fmi3SetBoolean: out of memory");
    for (size_t i = 0; i < nValues; ++i) given[i] = values[i] ? fmi2True : fmi2False;
    BEGIN
    fmi3Status status = settle(inner_fmi2SetBoolean(in->inner, valueReferences, nValueReferences, given));
    free(given);
    return status;
}

/* The types this FMU has no variable of: asking for none is fine, any value reference is refused. */
static fmi3Status no_such_type(fmi3Instance instance, const char *function, const char *type,
                               const fmi3ValueReference valueReferences[], size_t nValueReferences)
{
    if (nValueReferences == 0) return fmi3OK;
    return refuse(instance, "%s: value reference %u is not a %s variable: this FMU's variables are Float64, Int32 and Boolean",
                  function, valueReferences[0], type);
}

#define NO_SUCH_TYPE(type, ctype) \
    fmi3Status fmi3Get##type(fmi3Instance instance, const fmi3ValueReference valueReferences[], size_t nValueReferences, \
                             ctype values[], size_t nValues) \
    { (void)values; (void)nValues; return no_such_type(instance, "fmi3Get" #type, #type, valueReferences, nValueReferences); } \
    fmi3Status fmi3Set##type(fmi3Instance instance, const fmi3ValueReference valueReferences[], size_t nValueReferences, \
                             const ctype values[], size_t nValues) \
    { (void)values; (void)nValues; return no_such_type(instance, "fmi3Set" #type, #type, valueReferences, nValueReferences); }
NO_SUCH_TYPE(Float32, fmi3Float32)
NO_SUCH_TYPE(Int8, fmi3Int8)
NO_SUCH_TYPE(UInt8, fmi3UInt8)
NO_SUCH_TYPE(Int16, fmi3Int16)
NO_SUCH_TYPE(UInt16, fmi3UInt16)
NO_SUCH_TYPE(UInt32, fmi3UInt32)
NO_SUCH_TYPE(Int64, fmi3Int64)
NO_SUCH_TYPE(UInt64, fmi3UInt64)
#undef NO_SUCH_TYPE

fmi3Status fmi3GetBinary(fmi3Instance instance, const fmi3ValueReference valueReferences[], size_t nValueReferences,
                         size_t valueSizes[], fmi3Binary values[], size_t nValues)
{ (void)valueSizes; (void)values; (void)nValues; return no_such_type(instance, "fmi3GetBinary", "Binary", valueReferences, nValueReferences); }
fmi3Status fmi3SetBinary(fmi3Instance instance, const fmi3ValueReference valueReferences[], size_t nValueReferences,
                         const size_t valueSizes[], const fmi3Binary values[], size_t nValues)
{ (void)valueSizes; (void)values; (void)nValues; return no_such_type(instance, "fmi3SetBinary", "Binary", valueReferences, nValueReferences); }
fmi3Status fmi3GetClock(fmi3Instance instance, const fmi3ValueReference valueReferences[], size_t nValueReferences, fmi3Clock values[])
{ (void)values; return no_such_type(instance, "fmi3GetClock", "Clock", valueReferences, nValueReferences); }
fmi3Status fmi3SetClock(fmi3Instance instance, const fmi3ValueReference valueReferences[], size_t nValueReferences, const fmi3Clock values[])
{ (void)values; return no_such_type(instance, "fmi3SetClock", "Clock", valueReferences, nValueReferences); }

/* -- stepping ----------------------------------------------------------------------------------- */

fmi3Status fmi3DoStep(fmi3Instance instance, fmi3Float64 currentCommunicationPoint, fmi3Float64 communicationStepSize,
                      fmi3Boolean noSetFMUStatePriorToCurrentPoint, fmi3Boolean *eventHandlingNeeded,
                      fmi3Boolean *terminateSimulation, fmi3Boolean *earlyReturn, fmi3Float64 *lastSuccessfulTime)
{
    BEGIN
    fmi3Status status = settle(inner_fmi2DoStep(in->inner, currentCommunicationPoint, communicationStepSize,
                                                    noSetFMUStatePriorToCurrentPoint));
    fmi2Boolean terminated = fmi2False;  /* the slave library knows both without Python */
    fmi2Real last = currentCommunicationPoint + communicationStepSize;
    if (inner_fmi2GetBooleanStatus(in->inner, fmi2Terminated, &terminated) != fmi2OK) terminated = fmi2False;
    if (status != fmi3OK && status != fmi3Warning) {
        if (inner_fmi2GetRealStatus(in->inner, fmi2LastSuccessfulTime, &last) != fmi2OK) last = currentCommunicationPoint;
    }
    if (eventHandlingNeeded) *eventHandlingNeeded = fmi3False;
    if (earlyReturn) *earlyReturn = fmi3False;
    if (terminateSimulation) *terminateSimulation = terminated ? fmi3True : fmi3False;
    if (lastSuccessfulTime) *lastSuccessfulTime = last;
    if (status <= fmi3Discard) in->time = last;
    return status;
}

/* -- FMU state ---------------------------------------------------------------------------------- */

/* A state is the slave library's with this library's time beside it; serialized, the slave
 * library's bytes followed by the time's eight.  The library keeps a list of the states it
 * handed out (as python_slave.c does: a state may be restored into another instance of the FMU),
 * so that a pointer that is none of them is refused instead of followed, including fmusim
 * 0.0.39's habit of giving fmi3FreeFMUState the state itself. */
struct State3 {
    fmi2FMUstate inner;
    double time;
    struct State3 *next;
};

static State3 *states = NULL;
static plat_mutex states_lock = PLAT_MUTEX_INIT;

static State3 *ours(Instance3 *in, const void *state)
{
    (void)in;
    plat_lock(&states_lock);
    State3 *found = NULL;
    for (State3 *s = states; s && state && !found; s = s->next) if (s == state) found = s;
    plat_unlock(&states_lock);
    return found;
}

static void drop(Instance3 *in, State3 *state)  /* unlinks and frees, the slave library's state with it */
{
    plat_lock(&states_lock);
    for (State3 **link = &states; *link; link = &(*link)->next) {
        if (*link == state) { *link = state->next; break; }
    }
    plat_unlock(&states_lock);
    if (state->inner) inner_fmi2FreeFMUstate(in->inner, &state->inner);
    free(state);
}

static fmi3Status not_ours(Instance3 *in, const char *function)
{
    return refuse(in, "%s: the FMU state given is not one this FMU handed out (or it was freed)", function);
}

/* The state *FMUState names (which must be ours) or a new one, linked in; NULL on a refusal. */
static State3 *state_for(Instance3 *in, fmi3FMUState *FMUState, const char *function, fmi3Status *status)
{
    if (!FMUState) { *status = refuse(in, "%s: no place for the state given", function); return NULL; }
    if (*FMUState) {
        State3 *state = ours(in, *FMUState);
        if (!state) *status = not_ours(in, function);
        return state;
    }
    State3 *state = calloc(1, sizeof *state);
    if (!state) { *status = refuse(in, "%s: out of memory", function); return NULL; }
    plat_lock(&states_lock);
    state->next = states;
    states = state;
    plat_unlock(&states_lock);
    return state;
}

/* The state given, which must be one this library handed out, and the call begun; else refused by name. */
#define OUR_STATE(function) State3 *state = ours(SELF, FMUState); if (!state) return not_ours(SELF, function); BEGIN

fmi3Status fmi3GetFMUState(fmi3Instance instance, fmi3FMUState *FMUState)
{
    fmi3Status status = fmi3Error;
    State3 *state = state_for(SELF, FMUState, "fmi3GetFMUState", &status);
    if (!state) return status;
    BEGIN
    int fresh = !*FMUState;
    status = settle(inner_fmi2GetFMUstate(in->inner, &state->inner));
    if (status > fmi3Warning) {
        if (fresh) drop(in, state);
        return status;
    }
    state->time = in->time;
    *FMUState = state;
    return status;
}

fmi3Status fmi3SetFMUState(fmi3Instance instance, fmi3FMUState FMUState)
{
    OUR_STATE("fmi3SetFMUState")
    fmi3Status status = settle(inner_fmi2SetFMUstate(in->inner, state->inner));
    if (status <= fmi3Warning) in->time = state->time;
    return status;
}

fmi3Status fmi3FreeFMUState(fmi3Instance instance, fmi3FMUState *FMUState)
{
    if (!FMUState) return fmi3OK;
    BEGIN
    State3 *mistaken = ours(in, (void *)FMUState);  /* compared only: nothing read through it */
    if (mistaken) {
        drop(in, mistaken);
        /* freed as the host meant it: fmi3OK (fmusim stops at anything else), the note for a host that logs */
        if (in->logging_on)
            host_log(in, fmi3OK, "logAll", "fmi3FreeFMUState was given the FMU state itself, not the address of "
                     "the variable holding it; the state is freed, the variable still points to it");
        return fmi3OK;
    }
    if (!*FMUState) return fmi3OK;
    State3 *state = ours(in, *FMUState);
    if (!state) return not_ours(in, "fmi3FreeFMUState");
    drop(in, state);
    *FMUState = NULL;
    return fmi3OK;
}

fmi3Status fmi3SerializedFMUStateSize(fmi3Instance instance, fmi3FMUState FMUState, size_t *size)
{
    OUR_STATE("fmi3SerializedFMUStateSize")
    fmi3Status status = settle(inner_fmi2SerializedFMUstateSize(in->inner, state->inner, size));
    if (status <= fmi3Warning) *size += sizeof(double);
    return status;
}

fmi3Status fmi3SerializeFMUState(fmi3Instance instance, fmi3FMUState FMUState, fmi3Byte serializedState[], size_t size)
{
    OUR_STATE("fmi3SerializeFMUState")
    size_t inner_size = 0;
    fmi3Status status = settle(inner_fmi2SerializedFMUstateSize(in->inner, state->inner, &inner_size));
    if (status > fmi3Warning) return status;
    if (inner_size + sizeof(double) > size)
        return refuse(instance, "fmi3SerializeFMUState: a buffer of %zu bytes is smaller than the %zu fmi3SerializedFMUStateSize said",
                      size, inner_size + sizeof(double));
    status = worse(status, settle(inner_fmi2SerializeFMUstate(in->inner, state->inner, (fmi2Byte *)serializedState, inner_size)));
    if (status > fmi3Warning) return status;
    memcpy(serializedState + inner_size, &state->time, sizeof(double));
    return status;
}

fmi3Status fmi3DeserializeFMUState(fmi3Instance instance, const fmi3Byte serializedState[], size_t size, fmi3FMUState *FMUState)
{
    if (size < sizeof(double))
        return refuse(instance, "fmi3DeserializeFMUState: %zu bytes are not a serialized state of this FMU", size);
    fmi3Status status = fmi3Error;
    State3 *state = state_for(SELF, FMUState, "fmi3DeserializeFMUState", &status);
    if (!state) return status;
    BEGIN
    int fresh = !*FMUState;
    status = settle(inner_fmi2DeSerializeFMUstate(in->inner, (const fmi2Byte *)serializedState, size - sizeof(double),
                                                      &state->inner));
    if (status > fmi3Warning) {
        if (fresh) drop(in, state);
        return status;
    }
    memcpy(&state->time, serializedState + size - sizeof(double), sizeof(double));
    *FMUState = state;
    return status;
}

/* -- what this FMU does not offer (its modelDescription says so) ---------------------------------- */

/* Each function's name and its parameters: defined from this one table, each refused by name.
 * (Their parameters go unused: -Wall does not ask for them.) */
#define UNSUPPORTED_FUNCTIONS(X) \
    X(fmi3EnterEventMode, (fmi3Instance instance)) \
    X(fmi3EnterStepMode, (fmi3Instance instance)) \
    X(fmi3EnterConfigurationMode, (fmi3Instance instance)) \
    X(fmi3ExitConfigurationMode, (fmi3Instance instance)) \
    X(fmi3EvaluateDiscreteStates, (fmi3Instance instance)) \
    X(fmi3EnterContinuousTimeMode, (fmi3Instance instance)) \
    X(fmi3GetNumberOfVariableDependencies, (fmi3Instance instance, fmi3ValueReference valueReference, size_t *nDependencies)) \
    X(fmi3GetVariableDependencies, (fmi3Instance instance, fmi3ValueReference dependent, size_t elementIndicesOfDependent[], \
                                    fmi3ValueReference independents[], size_t elementIndicesOfIndependents[], \
                                    fmi3DependencyKind dependencyKinds[], size_t nDependencies)) \
    X(fmi3GetDirectionalDerivative, (fmi3Instance instance, const fmi3ValueReference unknowns[], size_t nUnknowns, \
                                     const fmi3ValueReference knowns[], size_t nKnowns, const fmi3Float64 seed[], size_t nSeed, \
                                     fmi3Float64 sensitivity[], size_t nSensitivity)) \
    X(fmi3GetAdjointDerivative, (fmi3Instance instance, const fmi3ValueReference unknowns[], size_t nUnknowns, \
                                 const fmi3ValueReference knowns[], size_t nKnowns, const fmi3Float64 seed[], size_t nSeed, \
                                 fmi3Float64 sensitivity[], size_t nSensitivity)) \
    X(fmi3GetIntervalDecimal, (fmi3Instance instance, const fmi3ValueReference valueReferences[], size_t nValueReferences, \
                               fmi3Float64 intervals[], fmi3IntervalQualifier qualifiers[])) \
    X(fmi3GetIntervalFraction, (fmi3Instance instance, const fmi3ValueReference valueReferences[], size_t nValueReferences, \
                                fmi3UInt64 counters[], fmi3UInt64 resolutions[], fmi3IntervalQualifier qualifiers[])) \
    X(fmi3GetShiftDecimal, (fmi3Instance instance, const fmi3ValueReference valueReferences[], size_t nValueReferences, \
                            fmi3Float64 shifts[])) \
    X(fmi3GetShiftFraction, (fmi3Instance instance, const fmi3ValueReference valueReferences[], size_t nValueReferences, \
                             fmi3UInt64 counters[], fmi3UInt64 resolutions[])) \
    X(fmi3SetIntervalDecimal, (fmi3Instance instance, const fmi3ValueReference valueReferences[], size_t nValueReferences, \
                               const fmi3Float64 intervals[])) \
    X(fmi3SetIntervalFraction, (fmi3Instance instance, const fmi3ValueReference valueReferences[], size_t nValueReferences, \
                                const fmi3UInt64 counters[], const fmi3UInt64 resolutions[])) \
    X(fmi3SetShiftDecimal, (fmi3Instance instance, const fmi3ValueReference valueReferences[], size_t nValueReferences, \
                            const fmi3Float64 shifts[])) \
    X(fmi3SetShiftFraction, (fmi3Instance instance, const fmi3ValueReference valueReferences[], size_t nValueReferences, \
                             const fmi3UInt64 counters[], const fmi3UInt64 resolutions[])) \
    X(fmi3UpdateDiscreteStates, (fmi3Instance instance, fmi3Boolean *discreteStatesNeedUpdate, fmi3Boolean *terminateSimulation, \
                                 fmi3Boolean *nominalsOfContinuousStatesChanged, fmi3Boolean *valuesOfContinuousStatesChanged, \
                                 fmi3Boolean *nextEventTimeDefined, fmi3Float64 *nextEventTime)) \
    X(fmi3CompletedIntegratorStep, (fmi3Instance instance, fmi3Boolean noSetFMUStatePriorToCurrentPoint, \
                                    fmi3Boolean *enterEventMode, fmi3Boolean *terminateSimulation)) \
    X(fmi3SetTime, (fmi3Instance instance, fmi3Float64 time)) \
    X(fmi3SetContinuousStates, (fmi3Instance instance, const fmi3Float64 continuousStates[], size_t nContinuousStates)) \
    X(fmi3GetContinuousStateDerivatives, (fmi3Instance instance, fmi3Float64 derivatives[], size_t nContinuousStates)) \
    X(fmi3GetEventIndicators, (fmi3Instance instance, fmi3Float64 eventIndicators[], size_t nEventIndicators)) \
    X(fmi3GetContinuousStates, (fmi3Instance instance, fmi3Float64 continuousStates[], size_t nContinuousStates)) \
    X(fmi3GetNominalsOfContinuousStates, (fmi3Instance instance, fmi3Float64 nominals[], size_t nContinuousStates)) \
    X(fmi3GetNumberOfEventIndicators, (fmi3Instance instance, size_t *nEventIndicators)) \
    X(fmi3GetNumberOfContinuousStates, (fmi3Instance instance, size_t *nContinuousStates)) \
    X(fmi3GetOutputDerivatives, (fmi3Instance instance, const fmi3ValueReference valueReferences[], size_t nValueReferences, \
                                 const fmi3Int32 orders[], fmi3Float64 values[], size_t nValues)) \
    X(fmi3ActivateModelPartition, (fmi3Instance instance, fmi3ValueReference clockReference, fmi3Float64 activationTime))

#define REFUSED(function, parameters) \
    fmi3Status function parameters \
    { return refuse(instance, "%s is not supported by this FMU (a co-simulation FMU without event mode)", #function); }
UNSUPPORTED_FUNCTIONS(REFUSED)
#undef REFUSED
