/*
 * Types3: an FMI 3.0 co-simulation FMU of the tests, written in C, with a variable of every type
 * a fixed-step master transfers: for each of Float32, Float64, Int8, UInt8, Int16, UInt16,
 * Int32, UInt32, Int64, UInt64, Boolean, String and Binary an input <Type>_in and an output
 * <Type>_out, which after each step holds the value the input had at the step's start (a
 * delay: no output depends on an input at the same instant).  And a Float64 array vector_in[3]
 * with vector_out = 2 * vector_in (delayed as well), and two Float64 parameters that make it
 * misbehave on purpose: from discard_at on (when >= 0) fmi3DoStep
 * returns fmi3Discard asking to terminate, from error_at on it returns fmi3Error with a message,
 * from early_at on it returns early (halfway), though no host allowed it; at terminate_at it
 * stops and asks to end the simulation with fmi3OK (as the Reference FMUs' Stair does at t = 9);
 * from binary_error_at on its fmi3GetBinary and fmi3SetBinary return fmi3Error with a message.
 * A non-finite Float64 input is refused with fmi3Error.
 *
 * Value references: time 0; <Type>_in 1 + 2i and <Type>_out 2 + 2i in the order above; vector_in
 * 100, vector_out 101, discard_at 103, error_at 104, early_at 105, terminate_at 106, binary_error_at 107 (tests/fmi3_fmus.py writes
 * the modelDescription.xml to match).  The functions it does not need are generated stubs
 * (tests/native_hosts.py) that return fmi3Error.
 */
#include <math.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "fmi3Functions.h"

enum { F32, F64, I8, U8, I16, U16, I32, U32, I64, U64, BOOL, STR, BIN };
enum { VECTOR_IN = 100, VECTOR_OUT = 101, DISCARD_AT = 103, ERROR_AT = 104, EARLY_AT = 105, TERMINATE_AT = 106, BINARY_ERROR_AT = 107 };

typedef struct {
    fmi3Float32 f32[2]; fmi3Float64 f64[2]; fmi3Int8 i8[2]; fmi3UInt8 u8[2]; fmi3Int16 i16[2]; fmi3UInt16 u16[2];
    fmi3Int32 i32[2]; fmi3UInt32 u32[2]; fmi3Int64 i64[2]; fmi3UInt64 u64[2]; fmi3Boolean b[2];
    char *str[2];
    fmi3Byte *bin[2];
    size_t bin_size[2];
    double vector[2][3];
    double discard_at, error_at, early_at, terminate_at, binary_error_at, time;
    fmi3InstanceEnvironment env;
    fmi3LogMessageCallback log;
} Instance;

static fmi3Status fail(Instance *in, fmi3Status status, const char *format, ...)
{
    char message[512];
    va_list args;
    va_start(args, format);
    vsnprintf(message, sizeof message, format, args);
    va_end(args);
    if (in->log) in->log(in->env, status, status == fmi3Error ? "logStatusError" : "logStatusWarning", message);
    return status;
}

/* Which slot (0 in, 1 out) of which type a value reference is, or -1. */
static int slot(fmi3ValueReference vr, int type)
{
    if (vr == (fmi3ValueReference)(1 + 2 * type)) return 0;
    if (vr == (fmi3ValueReference)(2 + 2 * type)) return 1;
    return -1;
}

const char *fmi3GetVersion(void) { return fmi3Version; }

fmi3Status fmi3SetDebugLogging(fmi3Instance instance, fmi3Boolean loggingOn, size_t nCategories, const fmi3String categories[])
{ (void)instance; (void)loggingOn; (void)nCategories; (void)categories; return fmi3OK; }

fmi3Instance fmi3InstantiateCoSimulation(fmi3String instanceName, fmi3String instantiationToken, fmi3String resourcePath,
                                         fmi3Boolean visible, fmi3Boolean loggingOn, fmi3Boolean eventModeUsed,
                                         fmi3Boolean earlyReturnAllowed, const fmi3ValueReference requiredIntermediateVariables[],
                                         size_t nRequiredIntermediateVariables, fmi3InstanceEnvironment instanceEnvironment,
                                         fmi3LogMessageCallback logMessage, fmi3IntermediateUpdateCallback intermediateUpdate)
{
    (void)instanceName; (void)instantiationToken; (void)resourcePath; (void)visible; (void)loggingOn; (void)earlyReturnAllowed;
    (void)requiredIntermediateVariables; (void)nRequiredIntermediateVariables; (void)intermediateUpdate;
    if (eventModeUsed) return NULL;
    Instance *in = calloc(1, sizeof *in);
    if (!in) return NULL;
    in->env = instanceEnvironment;
    in->log = logMessage;
    in->discard_at = in->error_at = in->early_at = in->terminate_at = in->binary_error_at = -1.0;
    for (int k = 0; k < 2; ++k) in->str[k] = strdup("");
    return in;
}

void fmi3FreeInstance(fmi3Instance instance)
{
    Instance *in = instance;
    if (!in) return;
    for (int k = 0; k < 2; ++k) { free(in->str[k]); free(in->bin[k]); }
    free(in);
}

fmi3Status fmi3EnterInitializationMode(fmi3Instance instance, fmi3Boolean toleranceDefined, fmi3Float64 tolerance,
                                       fmi3Float64 startTime, fmi3Boolean stopTimeDefined, fmi3Float64 stopTime)
{
    (void)toleranceDefined; (void)tolerance; (void)stopTimeDefined; (void)stopTime;
    ((Instance *)instance)->time = startTime;
    return fmi3OK;
}

fmi3Status fmi3ExitInitializationMode(fmi3Instance instance) { (void)instance; return fmi3OK; }
fmi3Status fmi3Terminate(fmi3Instance instance) { (void)instance; return fmi3OK; }

/* The numeric types alike: a scalar input or output each. */
#define NUMERIC(Type, ctype, field, index) \
    fmi3Status fmi3Get##Type(fmi3Instance instance, const fmi3ValueReference vr[], size_t nvr, ctype values[], size_t nValues) \
    { \
        Instance *in = instance; \
        if (nValues != nvr) return fail(in, fmi3Error, "fmi3Get" #Type ": %zu values for %zu scalars", nValues, nvr); \
        for (size_t i = 0; i < nvr; ++i) { \
            int k = slot(vr[i], index); \
            if (k < 0) return fail(in, fmi3Error, "fmi3Get" #Type ": value reference %u is not a " #Type, vr[i]); \
            values[i] = in->field[k]; \
        } \
        return fmi3OK; \
    } \
    fmi3Status fmi3Set##Type(fmi3Instance instance, const fmi3ValueReference vr[], size_t nvr, const ctype values[], size_t nValues) \
    { \
        Instance *in = instance; \
        if (nValues != nvr) return fail(in, fmi3Error, "fmi3Set" #Type ": %zu values for %zu scalars", nValues, nvr); \
        for (size_t i = 0; i < nvr; ++i) { \
            if (slot(vr[i], index) != 0) return fail(in, fmi3Error, "fmi3Set" #Type ": value reference %u is not a " #Type " input", vr[i]); \
            in->field[0] = values[i]; \
        } \
        return fmi3OK; \
    }
NUMERIC(Float32, fmi3Float32, f32, F32)
NUMERIC(Int8, fmi3Int8, i8, I8)
NUMERIC(UInt8, fmi3UInt8, u8, U8)
NUMERIC(Int16, fmi3Int16, i16, I16)
NUMERIC(UInt16, fmi3UInt16, u16, U16)
NUMERIC(Int32, fmi3Int32, i32, I32)
NUMERIC(UInt32, fmi3UInt32, u32, U32)
NUMERIC(Int64, fmi3Int64, i64, I64)
NUMERIC(UInt64, fmi3UInt64, u64, U64)
NUMERIC(Boolean, fmi3Boolean, b, BOOL)
#undef NUMERIC

/* Float64 has the array, the two parameters and time besides. */
fmi3Status fmi3GetFloat64(fmi3Instance instance, const fmi3ValueReference vr[], size_t nvr, fmi3Float64 values[], size_t nValues)
{
    Instance *in = instance;
    size_t n = 0;
    for (size_t i = 0; i < nvr; ++i) {
        int k = slot(vr[i], F64);
        size_t count = vr[i] == VECTOR_IN || vr[i] == VECTOR_OUT ? 3 : 1;
        if (n + count > nValues) return fail(in, fmi3Error, "fmi3GetFloat64: nValues %zu is too small", nValues);
        if (k >= 0) values[n] = in->f64[k];
        else if (count == 3) memcpy(&values[n], in->vector[vr[i] == VECTOR_OUT], sizeof in->vector[0]);
        else if (vr[i] == 0) values[n] = in->time;
        else if (vr[i] == DISCARD_AT) values[n] = in->discard_at;
        else if (vr[i] == ERROR_AT) values[n] = in->error_at;
        else if (vr[i] == EARLY_AT) values[n] = in->early_at;
        else if (vr[i] == TERMINATE_AT) values[n] = in->terminate_at;
        else if (vr[i] == BINARY_ERROR_AT) values[n] = in->binary_error_at;
        else return fail(in, fmi3Error, "fmi3GetFloat64: value reference %u is not a Float64", vr[i]);
        n += count;
    }
    return n == nValues ? fmi3OK : fail(in, fmi3Error, "fmi3GetFloat64: nValues %zu, but the variables hold %zu", nValues, n);
}

fmi3Status fmi3SetFloat64(fmi3Instance instance, const fmi3ValueReference vr[], size_t nvr, const fmi3Float64 values[], size_t nValues)
{
    Instance *in = instance;
    size_t n = 0;
    for (size_t i = 0; i < nvr; ++i) {
        size_t count = vr[i] == VECTOR_IN ? 3 : 1;
        if (n + count > nValues) return fail(in, fmi3Error, "fmi3SetFloat64: nValues %zu is too small", nValues);
        for (size_t j = 0; j < count; ++j)
            if (!isfinite(values[n + j])) return fail(in, fmi3Error, "fmi3SetFloat64: value reference %u: %g is not finite", vr[i], values[n + j]);
        if (slot(vr[i], F64) == 0) in->f64[0] = values[n];
        else if (vr[i] == VECTOR_IN) memcpy(in->vector[0], &values[n], sizeof in->vector[0]);
        else if (vr[i] == DISCARD_AT) in->discard_at = values[n];
        else if (vr[i] == ERROR_AT) in->error_at = values[n];
        else if (vr[i] == EARLY_AT) in->early_at = values[n];
        else if (vr[i] == TERMINATE_AT) in->terminate_at = values[n];
        else if (vr[i] == BINARY_ERROR_AT) in->binary_error_at = values[n];
        else return fail(in, fmi3Error, "fmi3SetFloat64: value reference %u cannot be set", vr[i]);
        n += count;
    }
    return n == nValues ? fmi3OK : fail(in, fmi3Error, "fmi3SetFloat64: nValues %zu, but the variables hold %zu", nValues, n);
}

fmi3Status fmi3GetString(fmi3Instance instance, const fmi3ValueReference vr[], size_t nvr, fmi3String values[], size_t nValues)
{
    Instance *in = instance;
    (void)nValues;
    for (size_t i = 0; i < nvr; ++i) {
        int k = slot(vr[i], STR);
        if (k < 0) return fail(in, fmi3Error, "fmi3GetString: value reference %u is not a String", vr[i]);
        values[i] = in->str[k];
    }
    return fmi3OK;
}

fmi3Status fmi3SetString(fmi3Instance instance, const fmi3ValueReference vr[], size_t nvr, const fmi3String values[], size_t nValues)
{
    Instance *in = instance;
    (void)nValues;
    for (size_t i = 0; i < nvr; ++i) {
        if (slot(vr[i], STR) != 0) return fail(in, fmi3Error, "fmi3SetString: value reference %u is not a String input", vr[i]);
        free(in->str[0]);
        in->str[0] = strdup(values[i] ? values[i] : "");
    }
    return fmi3OK;
}

fmi3Status fmi3GetBinary(fmi3Instance instance, const fmi3ValueReference vr[], size_t nvr, size_t valueSizes[], fmi3Binary values[],
                         size_t nValues)
{
    Instance *in = instance;
    if (nValues != nvr) return fail(in, fmi3Error, "fmi3GetBinary: %zu values for %zu scalars", nValues, nvr);
    if (in->binary_error_at >= 0 && in->time >= in->binary_error_at)
        return fail(in, fmi3Error, "at t = %g s: fmi3GetBinary fails on purpose (binary_error_at)", in->time);
    for (size_t i = 0; i < nvr; ++i) {
        int k = slot(vr[i], BIN);
        if (k < 0) return fail(in, fmi3Error, "fmi3GetBinary: value reference %u is not a Binary", vr[i]);
        values[i] = in->bin[k];
        valueSizes[i] = in->bin_size[k];
    }
    return fmi3OK;
}

fmi3Status fmi3SetBinary(fmi3Instance instance, const fmi3ValueReference vr[], size_t nvr, const size_t valueSizes[],
                         const fmi3Binary values[], size_t nValues)
{
    Instance *in = instance;
    if (nValues != nvr) return fail(in, fmi3Error, "fmi3SetBinary: %zu values for %zu scalars", nValues, nvr);
    if (in->binary_error_at >= 0 && in->time >= in->binary_error_at)
        return fail(in, fmi3Error, "at t = %g s: fmi3SetBinary fails on purpose (binary_error_at)", in->time);
    for (size_t i = 0; i < nvr; ++i) {
        if (slot(vr[i], BIN) != 0) return fail(in, fmi3Error, "fmi3SetBinary: value reference %u is not a Binary input", vr[i]);
        free(in->bin[0]);
        in->bin[0] = malloc(valueSizes[i] ? valueSizes[i] : 1);
        memcpy(in->bin[0], values[i], valueSizes[i]);
        in->bin_size[0] = valueSizes[i];
    }
    return fmi3OK;
}

fmi3Status fmi3DoStep(fmi3Instance instance, fmi3Float64 currentCommunicationPoint, fmi3Float64 communicationStepSize,
                      fmi3Boolean noSetFMUStatePriorToCurrentPoint, fmi3Boolean *eventHandlingNeeded,
                      fmi3Boolean *terminateSimulation, fmi3Boolean *earlyReturn, fmi3Float64 *lastSuccessfulTime)
{
    Instance *in = instance;
    (void)noSetFMUStatePriorToCurrentPoint;
    double t = currentCommunicationPoint;
    *eventHandlingNeeded = fmi3False;
    *earlyReturn = fmi3False;
    *terminateSimulation = fmi3False;
    *lastSuccessfulTime = t + communicationStepSize;
    if (in->error_at >= 0 && t >= in->error_at) return fail(in, fmi3Error, "at t = %g s: an error on purpose (error_at)", t);
    if (in->early_at >= 0 && t >= in->early_at) {  /* though the host did not allow it: a broken FMU */
        *earlyReturn = fmi3True;
        *lastSuccessfulTime = t + communicationStepSize / 2;
        return fmi3OK;
    }
    if (in->discard_at >= 0 && t >= in->discard_at) {
        *terminateSimulation = fmi3True;
        *lastSuccessfulTime = t;
        return fail(in, fmi3Discard, "at t = %g s: the step is refused on purpose, terminate (discard_at)", t);
    }
    in->f32[1] = in->f32[0]; in->f64[1] = in->f64[0]; in->i8[1] = in->i8[0]; in->u8[1] = in->u8[0]; in->i16[1] = in->i16[0];
    in->u16[1] = in->u16[0]; in->i32[1] = in->i32[0]; in->u32[1] = in->u32[0]; in->i64[1] = in->i64[0]; in->u64[1] = in->u64[0];
    in->b[1] = in->b[0];
    free(in->str[1]);
    in->str[1] = strdup(in->str[0]);
    free(in->bin[1]);
    in->bin[1] = malloc(in->bin_size[0] ? in->bin_size[0] : 1);
    memcpy(in->bin[1], in->bin[0] ? in->bin[0] : (fmi3Byte *)"", in->bin_size[0]);
    in->bin_size[1] = in->bin_size[0];
    for (int j = 0; j < 3; ++j) in->vector[1][j] = 2.0 * in->vector[0][j];
    in->time = t + communicationStepSize;
    if (in->terminate_at >= 0 && t < in->terminate_at && in->terminate_at <= t + communicationStepSize) {
        in->time = in->terminate_at;  /* it stops there, as a model that has reached its end does */
        *terminateSimulation = fmi3True;
        *lastSuccessfulTime = in->terminate_at;
    }
    return fmi3OK;
}
