/*
 * The library of each of our FMI 3.0 FMUs, the one the host loads.  It brings Python into the
 * process exactly as the FMI 2.0 front (fmi2_front.c) does (python_host.inc, shared), and serves
 * the FMI 3.0 co-simulation API through the slave library's interface (slave_api.h;
 * python_slave.c), the very library and Python slave the FMI 2.0 FMUs run: one model code, two
 * standards, and the slave library's messages in FMI 3.0's words (SlaveNames).
 *
 * The calls:
 * - fmi3InstantiateCoSimulation -> slave_instantiate with the resource path; event mode and early
 *   return are not offered (hasEventMode="false"), asking for them is refused.
 * - fmi3EnterInitializationMode -> slave_setup + slave_enter_initialization.
 * - fmi3GetFloat64/Int32/Boolean/String and their setters -> slave_get_real/integer/boolean/string
 *   (Booleans converted between fmi3's bool and the slave library's int).  Every variable is a scalar, so
 *   nValues must equal nValueReferences.  The other types (Float32, the 8-, 16- and 64-bit and
 *   unsigned integers, Binary, Clock) have no variables here: any value reference given for them
 *   is refused by name with fmi3Error.
 * - The independent variable time (TIME_VALUE_REFERENCE, beyond the slave's value references)
 *   is the slave library's time (slave_time: the start time, then the end of each step); it
 *   cannot be set.
 * - fmi3DoStep -> slave_do_step; terminateSimulation and lastSuccessfulTime are the slave
 *   library's slave_terminated (a refused step, or a PythonFMU3 model's terminateSimulation with
 *   the step taken) and slave_time; no event, no early return.
 * - FMU state and its serialization: the slave library's (which keeps the time with each state);
 *   fmi3Reset and fmi3Terminate: one to one.
 * - fmi3InstantiateModelExchange, for an FMU whose model offers it (its description then has a
 *   ModelExchange element), and the model exchange calls, forwarded to the slave library's
 *   (python_slave_exchange.inc); each refused on an instance made for the other interface, as
 *   fmi3DoStep is on a model exchange one.  fmi3GetNumberOf... count what the model answers.
 * - Everything else (scheduled execution, derivatives, clocks, configuration mode, event mode in
 *   co-simulation): fmi3Error with a message; the modelDescription offers none of it.
 * Statuses and messages as in the 2.0 front: the slave library's status is what the slave's
 * method answered (pythonfmu's rule, python_slave.c), and a call made of several returns the worst
 * of them; with logging off only the warnings and errors of a call that does not return fmi3OK
 * reach the host's logMessage, with logging on every message, and of what is below fmi3Error
 * only the categories the host chose, if it chose any.  FMI 3.0 messages are plain text, so nothing is escaped.
 */
#include "python_host.inc"
#include <ctype.h>
#include "fmi3Functions.h"

typedef struct {
    void *inner;
    fmi3InstanceEnvironment environment;
    fmi3LogMessageCallback log;
    char *name;
    int logging_on;
    Categories chosen;               /* the categories the host chose, or none */
    int model_exchange;              /* made by fmi3InstantiateModelExchange */
} Instance3;

/* FMI 3.0's words for the slave library's messages, with the instantiation's function of each interface. */
#define FMI3_NAMES(instantiate) { \
    "fmi3", instantiate, "fmi3EnterInitializationMode", "fmi3EnterInitializationMode", \
    "fmi3ExitInitializationMode", "fmi3Terminate", "fmi3Reset", "fmi3DoStep", "fmi3GetFloat64", "fmi3SetFloat64", \
    "fmi3GetInt32", "fmi3SetInt32", "fmi3GetBoolean", "fmi3SetBoolean", "fmi3GetString", "fmi3SetString", \
    "fmi3GetFMUState", "fmi3SetFMUState", "fmi3FreeFMUState", "fmi3SerializedFMUStateSize", "fmi3SerializeFMUState", \
    "fmi3DeserializeFMUState", "fmi3SetTime", {"fmi3GetContinuousStates", "fmi3SetContinuousStates", \
    "fmi3GetContinuousStateDerivatives", "fmi3GetEventIndicators", "fmi3GetNominalsOfContinuousStates"}, "fmi3EnterEventMode", \
    "fmi3EnterContinuousTimeMode", "fmi3UpdateDiscreteStates", "fmi3CompletedIntegratorStep", }
static const SlaveNames NAMES = FMI3_NAMES("fmi3InstantiateCoSimulation"), NAMES_ME = FMI3_NAMES("fmi3InstantiateModelExchange");
#undef FMI3_NAMES

static void host_log(Instance3 *in, fmi3Status status, const char *category, const char *message)
{
    if (in->log) in->log(in->environment, status, category, message ? message : "");
}

static void on_inner_log(void *env, const char *instance, int status, const char *category, const char *message)
{
    (void)instance;
    Instance3 *in = (Instance3 *)env;
    if (status == SLAVE_PENDING) status = SLAVE_OK;
    if (status == SLAVE_OK && !in->logging_on) return;
    if (!categories_pass(&in->chosen, status >= SLAVE_ERROR, category)) return;
    host_log(in, (fmi3Status)status, category, message);
}

/* The slave library's status as FMI 3.0's: the two agree from OK to Fatal, and the slave library
 * never returns SLAVE_PENDING (its steps are never asynchronous). */
static fmi3Status settle(int status) { return (fmi3Status)status; }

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
    slave_set_logging(SELF->inner, loggingOn);  /* whether a successful call's messages go at all */
    if (categories_choose(&SELF->chosen, loggingOn ? nCategories : 0, categories)) return fmi3OK;
    host_log(SELF, fmi3Error, "logStatusError", "fmi3SetDebugLogging: out of memory for the categories");
    return fmi3Error;
}

/* An instance for either interface (`function` names it in the messages); NULL with the reason logged. */
static fmi3Instance instantiate(const char *function, fmi3String instanceName, fmi3String resourcePath, fmi3Boolean visible,
                                fmi3Boolean loggingOn, fmi3InstanceEnvironment instanceEnvironment, fmi3LogMessageCallback logMessage,
                                int model_exchange)
{
    Instance3 probe = {0};
    probe.environment = instanceEnvironment;
    probe.log = logMessage;
    if (!resourcePath) {
        char message[256];
        snprintf(message, sizeof message, "%s: no resourcePath given; this FMU runs the Python model in its resources folder", function);
        host_log(&probe, fmi3Fatal, "logStatusFatal", message);
        return NULL;
    }
    const char *problem = acquire_inner();
    if (problem) {
        host_log(&probe, fmi3Fatal, "logStatusFatal", problem);
        return NULL;
    }
    Instance3 *in = calloc(1, sizeof *in);
    char *name = strdup(instanceName ? instanceName : "");
    if (!in || !name) {
        char message[256];
        snprintf(message, sizeof message, "%s: out of memory", function);
        host_log(&probe, fmi3Fatal, "logStatusFatal", message);
        free(in); free(name);
        release_inner();
        return NULL;
    }
    *in = probe;
    in->name = name;
    in->logging_on = loggingOn;
    in->model_exchange = model_exchange;
    in->inner = slave_instantiate(in->name, resourcePath, visible, loggingOn, on_inner_log, in, model_exchange ? &NAMES_ME : &NAMES,
                                  model_exchange);
    if (!in->inner) {
        free(in->name); free(in);
        release_inner();
        return NULL;
    }
    return in;
}

fmi3Instance fmi3InstantiateCoSimulation(fmi3String instanceName, fmi3String instantiationToken, fmi3String resourcePath,
                                         fmi3Boolean visible, fmi3Boolean loggingOn, fmi3Boolean eventModeUsed,
                                         fmi3Boolean earlyReturnAllowed, const fmi3ValueReference requiredIntermediateVariables[],
                                         size_t nRequiredIntermediateVariables, fmi3InstanceEnvironment instanceEnvironment,
                                         fmi3LogMessageCallback logMessage, fmi3IntermediateUpdateCallback intermediateUpdate)
{
    (void)earlyReturnAllowed; (void)requiredIntermediateVariables; (void)nRequiredIntermediateVariables; (void)intermediateUpdate;
    (void)instantiationToken;
    if (eventModeUsed) {  /* early return is only allowed, never used: no need to refuse it */
        Instance3 probe = {0};
        probe.environment = instanceEnvironment;
        probe.log = logMessage;
        host_log(&probe, fmi3Fatal, "logStatusFatal", "fmi3InstantiateCoSimulation: this FMU has no event mode "
                 "(hasEventMode=\"false\"): instantiate it with eventModeUsed = fmi3False");
        return NULL;
    }
    return instantiate("fmi3InstantiateCoSimulation", instanceName, resourcePath, visible, loggingOn, instanceEnvironment, logMessage, 0);
}

fmi3Instance fmi3InstantiateModelExchange(fmi3String instanceName, fmi3String instantiationToken, fmi3String resourcePath,
                                          fmi3Boolean visible, fmi3Boolean loggingOn, fmi3InstanceEnvironment instanceEnvironment,
                                          fmi3LogMessageCallback logMessage)
{
    (void)instantiationToken;
    return instantiate("fmi3InstantiateModelExchange", instanceName, resourcePath, visible, loggingOn, instanceEnvironment, logMessage, 1);
}

fmi3Instance fmi3InstantiateScheduledExecution(fmi3String instanceName, fmi3String instantiationToken, fmi3String resourcePath,
                                               fmi3Boolean visible, fmi3Boolean loggingOn, fmi3InstanceEnvironment instanceEnvironment,
                                               fmi3LogMessageCallback logMessage, fmi3ClockUpdateCallback clockUpdate,
                                               fmi3LockPreemptionCallback lockPreemption, fmi3UnlockPreemptionCallback unlockPreemption)
{
    (void)instanceName; (void)instantiationToken; (void)resourcePath; (void)visible; (void)loggingOn;
    (void)clockUpdate; (void)lockPreemption; (void)unlockPreemption;
    if (logMessage) logMessage(instanceEnvironment, fmi3Fatal, "logStatusFatal", "fmi3InstantiateScheduledExecution: this FMU offers "
                               "no scheduled execution (co-simulation, and model exchange where its model offers it)");
    return NULL;
}

void fmi3FreeInstance(fmi3Instance instance)
{
    if (!instance) return;  /* no thread state adopted for the last call: the slave library takes the GIL as any thread may */
    slave_free(SELF->inner);
    categories_clear(&SELF->chosen);
    free(SELF->name);
    free(SELF);
    release_inner();
}

fmi3Status fmi3EnterInitializationMode(fmi3Instance instance, fmi3Boolean toleranceDefined, fmi3Float64 tolerance,
                                       fmi3Float64 startTime, fmi3Boolean stopTimeDefined, fmi3Float64 stopTime)
{
    BEGIN
    fmi3Status status = settle(slave_setup(in->inner, toleranceDefined, tolerance, startTime, stopTimeDefined, stopTime));
    if (status > fmi3Warning) return status;
    return worse(status, settle(slave_enter_initialization(in->inner)));
}

fmi3Status fmi3ExitInitializationMode(fmi3Instance instance) { BEGIN FORWARD(slave_exit_initialization(in->inner)); }
fmi3Status fmi3Terminate(fmi3Instance instance) { BEGIN FORWARD(slave_terminate(in->inner)); }
fmi3Status fmi3Reset(fmi3Instance instance) { BEGIN FORWARD(slave_reset(in->inner)); }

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
    if (!asks_time(valueReferences, nValueReferences)) FORWARD(slave_get_real(in->inner, valueReferences, nValueReferences, values));
    fmi3Status worst = fmi3OK;  /* time among them: one value at a time */
    for (size_t i = 0; i < nValueReferences && worst <= fmi3Warning; ++i) {
        if (valueReferences[i] == TIME_VALUE_REFERENCE) { values[i] = slave_time(in->inner); continue; }
        worst = worse(worst, settle(slave_get_real(in->inner, &valueReferences[i], 1, &values[i])));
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
    BEGIN FORWARD(slave_set_real(in->inner, valueReferences, nValueReferences, values));
}

/* The types whose values the slave library takes as they are: Int32 (int), String (const char *). */
#define ONE_TO_ONE(function, ctype, slave_call) \
    fmi3Status function(fmi3Instance instance, const fmi3ValueReference valueReferences[], size_t nValueReferences, \
                        ctype values[], size_t nValues) \
    { \
        SCALARS(#function) \
        BEGIN FORWARD(slave_call(in->inner, valueReferences, nValueReferences, values)); \
    }
ONE_TO_ONE(fmi3GetInt32, fmi3Int32, slave_get_integer)
ONE_TO_ONE(fmi3SetInt32, const fmi3Int32, slave_set_integer)
ONE_TO_ONE(fmi3GetString, fmi3String, slave_get_string)
ONE_TO_ONE(fmi3SetString, const fmi3String, slave_set_string)
#undef ONE_TO_ONE

fmi3Status fmi3GetBoolean(fmi3Instance instance, const fmi3ValueReference valueReferences[], size_t nValueReferences,
                          fmi3Boolean values[], size_t nValues)
{
    SCALARS("fmi3GetBoolean")
    int *got = calloc(nValues ? nValues : 1, sizeof *got);
    if (!got) return refuse(instance, "fmi3GetBoolean: out of memory");
    BEGIN
    fmi3Status status = settle(slave_get_boolean(in->inner, valueReferences, nValueReferences, got));
    for (size_t i = 0; i < nValues; ++i) values[i] = got[i] != 0;
    free(got);
    return status;
}

fmi3Status fmi3SetBoolean(fmi3Instance instance, const fmi3ValueReference valueReferences[], size_t nValueReferences,
                          const fmi3Boolean values[], size_t nValues)
{
    SCALARS("fmi3SetBoolean")
    int *given = calloc(nValues ? nValues : 1, sizeof *given);
    if (!given) return refuse(instance, "fmi3SetBoolean: out of memory");
    for (size_t i = 0; i < nValues; ++i) given[i] = values[i] ? 1 : 0;
    BEGIN
    fmi3Status status = settle(slave_set_boolean(in->inner, valueReferences, nValueReferences, given));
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
    (void)noSetFMUStatePriorToCurrentPoint;
    BEGIN
    if (in->model_exchange) return refuse(instance, "fmi3DoStep: this instance was made by fmi3InstantiateModelExchange, which "
                                                    "its host integrates (fmi3SetTime, fmi3GetContinuousStateDerivatives, ...)");
    fmi3Status status = settle(slave_do_step(in->inner, currentCommunicationPoint, communicationStepSize));
    if (eventHandlingNeeded) *eventHandlingNeeded = fmi3False;
    if (earlyReturn) *earlyReturn = fmi3False;
    if (terminateSimulation) *terminateSimulation = slave_terminated(in->inner) ? fmi3True : fmi3False;  /* both known without Python */
    if (lastSuccessfulTime) *lastSuccessfulTime = slave_time(in->inner);
    return status;
}

/* -- FMU state: the slave library's, time and all ------------------------------------------------ */

fmi3Status fmi3GetFMUState(fmi3Instance instance, fmi3FMUState *FMUState) { BEGIN FORWARD(slave_get_state(in->inner, FMUState)); }
fmi3Status fmi3SetFMUState(fmi3Instance instance, fmi3FMUState FMUState) { BEGIN FORWARD(slave_set_state(in->inner, FMUState)); }
fmi3Status fmi3FreeFMUState(fmi3Instance instance, fmi3FMUState *FMUState) { BEGIN FORWARD(slave_free_state(in->inner, FMUState)); }
fmi3Status fmi3SerializedFMUStateSize(fmi3Instance instance, fmi3FMUState FMUState, size_t *size)
{ BEGIN FORWARD(slave_state_size(in->inner, FMUState, size)); }
fmi3Status fmi3SerializeFMUState(fmi3Instance instance, fmi3FMUState FMUState, fmi3Byte serializedState[], size_t size)
{ BEGIN FORWARD(slave_serialize_state(in->inner, FMUState, serializedState, size)); }
fmi3Status fmi3DeserializeFMUState(fmi3Instance instance, const fmi3Byte serializedState[], size_t size, fmi3FMUState *FMUState)
{ BEGIN FORWARD(slave_deserialize_state(in->inner, serializedState, size, FMUState)); }

/* -- model exchange (an FMU whose model offers it: its description has a ModelExchange element) ---- */

#define EXCHANGE /* the calling function's own name in the message */ \
    BEGIN if (!in->model_exchange) return refuse(instance, "%s: this instance was made by fmi3InstantiateCoSimulation; model " \
                                                 "exchange calls need one made by fmi3InstantiateModelExchange", __func__);

fmi3Status fmi3SetTime(fmi3Instance instance, fmi3Float64 time) { EXCHANGE FORWARD(slave_set_time(in->inner, time)); }
fmi3Status fmi3SetContinuousStates(fmi3Instance instance, const fmi3Float64 continuousStates[], size_t nContinuousStates)
{ EXCHANGE FORWARD(slave_vector(in->inner, SLAVE_SET_STATES, (fmi3Float64 *)continuousStates, nContinuousStates)); }
fmi3Status fmi3GetContinuousStates(fmi3Instance instance, fmi3Float64 continuousStates[], size_t nContinuousStates)
{ EXCHANGE FORWARD(slave_vector(in->inner, SLAVE_STATES, continuousStates, nContinuousStates)); }
fmi3Status fmi3GetContinuousStateDerivatives(fmi3Instance instance, fmi3Float64 derivatives[], size_t nContinuousStates)
{ EXCHANGE FORWARD(slave_vector(in->inner, SLAVE_DERIVATIVES, derivatives, nContinuousStates)); }
fmi3Status fmi3GetEventIndicators(fmi3Instance instance, fmi3Float64 eventIndicators[], size_t nEventIndicators)
{ EXCHANGE FORWARD(slave_vector(in->inner, SLAVE_EVENT_INDICATORS, eventIndicators, nEventIndicators)); }
fmi3Status fmi3GetNominalsOfContinuousStates(fmi3Instance instance, fmi3Float64 nominals[], size_t nContinuousStates)
{ EXCHANGE FORWARD(slave_vector(in->inner, SLAVE_NOMINALS, nominals, nContinuousStates)); }
fmi3Status fmi3GetNumberOfContinuousStates(fmi3Instance instance, size_t *nContinuousStates)
{ EXCHANGE FORWARD(slave_count(in->inner, SLAVE_STATES, nContinuousStates)); }
fmi3Status fmi3GetNumberOfEventIndicators(fmi3Instance instance, size_t *nEventIndicators)
{ EXCHANGE FORWARD(slave_count(in->inner, SLAVE_EVENT_INDICATORS, nEventIndicators)); }
fmi3Status fmi3EnterEventMode(fmi3Instance instance) { EXCHANGE FORWARD(slave_enter_mode(in->inner, 1)); }
fmi3Status fmi3EnterContinuousTimeMode(fmi3Instance instance)
{ EXCHANGE FORWARD(slave_enter_mode(in->inner, 0)); }

fmi3Status fmi3UpdateDiscreteStates(fmi3Instance instance, fmi3Boolean *discreteStatesNeedUpdate, fmi3Boolean *terminateSimulation,
                                    fmi3Boolean *nominalsOfContinuousStatesChanged, fmi3Boolean *valuesOfContinuousStatesChanged,
                                    fmi3Boolean *nextEventTimeDefined, fmi3Float64 *nextEventTime)
{
    EXCHANGE
    SlaveEvents events;
    int status = slave_update_discrete_states(in->inner, &events);
    *discreteStatesNeedUpdate = events.need_update != 0;
    *terminateSimulation = events.terminate != 0;
    *nominalsOfContinuousStatesChanged = events.nominals_changed != 0;
    *valuesOfContinuousStatesChanged = events.values_changed != 0;
    *nextEventTimeDefined = events.next_event_defined != 0;
    *nextEventTime = events.next_event_time;
    return settle(status);
}

fmi3Status fmi3CompletedIntegratorStep(fmi3Instance instance, fmi3Boolean noSetFMUStatePriorToCurrentPoint, fmi3Boolean *enterEventMode,
                                       fmi3Boolean *terminateSimulation)
{
    (void)noSetFMUStatePriorToCurrentPoint;
    EXCHANGE
    int enter = 0, terminate = 0, status = slave_completed_integrator_step(in->inner, &enter, &terminate);
    *enterEventMode = enter != 0;
    *terminateSimulation = terminate != 0;
    return settle(status);
}
#undef EXCHANGE

/* -- what this FMU does not offer (its modelDescription says so) ---------------------------------- */

/* Each function's name and its parameters: defined from this one table, each refused by name.
 * (Their parameters go unused: -Wall does not ask for them.) */
#define UNSUPPORTED_FUNCTIONS(X) \
    X(fmi3EnterStepMode, (fmi3Instance instance)) \
    X(fmi3EnterConfigurationMode, (fmi3Instance instance)) \
    X(fmi3ExitConfigurationMode, (fmi3Instance instance)) \
    X(fmi3EvaluateDiscreteStates, (fmi3Instance instance)) \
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
    X(fmi3GetOutputDerivatives, (fmi3Instance instance, const fmi3ValueReference valueReferences[], size_t nValueReferences, \
                                 const fmi3Int32 orders[], fmi3Float64 values[], size_t nValues)) \
    X(fmi3ActivateModelPartition, (fmi3Instance instance, fmi3ValueReference clockReference, fmi3Float64 activationTime))

#define REFUSED(function, parameters) \
    fmi3Status function parameters \
    { return refuse(instance, "%s is not supported by this FMU (no event mode in co-simulation, no clocks, no derivatives)", #function); }
UNSUPPORTED_FUNCTIONS(REFUSED)
#undef REFUSED
