/*
 * The slave library's FMU states (included by python_slave.c, whose Instance, ENTER/LEAVE, call
 * and log helpers it uses): fmi2GetFMUstate, fmi2SetFMUstate and fmi2FreeFMUstate, their
 * serialization, and the library's list of the states it handed out.  A state is the Python
 * slave's own object (its _get_fmu_state()); serialized, the bytes its class writes
 * (_fmu_state_to_bytes), which it alone reads back (_fmu_state_from_bytes).
 */

/* Every state handed out is remembered until it is freed, so that a pointer that is not one of
 * them is refused by name instead of being taken for a Python object (a crash).  The list is the
 * library's, not an instance's: a state may be restored into another instance of the FMU, and
 * outlives the instance that saved it.  Touched only with the GIL held.  One importer mistake is
 * common enough to be served: fmusim 0.0.39 hands fmi2FreeFMUstate (and fmi3FreeFMUState) the
 * state itself instead of its address. */
static PyObject **states = NULL;  /* each holds its reference */
static size_t n_states = 0, states_capacity = 0;

static Py_ssize_t state_index(const Instance *in, const void *state)
{
    (void)in;
    for (size_t i = 0; state && i < n_states; ++i) if (states[i] == state) return (Py_ssize_t)i;
    return -1;
}

static int remember_state(Instance *in, PyObject *state)
{
    (void)in;
    if (n_states == states_capacity) {
        size_t capacity = states_capacity ? 2 * states_capacity : 4;
        PyObject **grown = realloc(states, capacity * sizeof *grown);
        if (!grown) return 0;
        states = grown;
        states_capacity = capacity;
    }
    states[n_states++] = state;
    return 1;
}

/* Drops the state's reference; the list itself goes with its last state, because the front
 * unloads this library when its last instance is freed, and a list left allocated then would be
 * lost at every unload (48 bytes a time: tests/test_leaks.py). */
static void forget_state(Instance *in, Py_ssize_t i)
{
    (void)in;
    Py_DECREF(states[i]);
    states[i] = states[--n_states];
    if (n_states == 0) {
        free(states);
        states = NULL;
        states_capacity = 0;
    }
}

static fmi2Status not_a_state(Instance *in, const char *function)
{
    char message[256];
    snprintf(message, sizeof message, "%s: the FMU state given is not one this FMU handed out (or it was freed)", function);
    log_text(in, fmi2Error, "logStatusError", message);
    return fmi2Error;
}

/* Put `saved` (a new reference) where *state points: over the state given there, which must be
 * this instance's, or as a new one. */
static fmi2Status hand_out(Instance *in, fmi2FMUstate *state, PyObject *saved, const char *function)
{
    if (*state) {
        Py_ssize_t i = state_index(in, *state);
        if (i < 0) { Py_DECREF(saved); return not_a_state(in, function); }
        Py_DECREF(states[i]);  /* the standard: a given state is overwritten */
        states[i] = saved;
    } else if (!remember_state(in, saved)) {
        Py_DECREF(saved);
        log_text(in, fmi2Error, "logStatusError", "out of memory for one more FMU state");
        return fmi2Error;
    }
    *state = saved;
    return fmi2OK;
}

fmi2Status fmi2GetFMUstate(fmi2Component c, fmi2FMUstate *state)
{
    ENTER
    GOING_ON("fmi2GetFMUstate")  /* a state saved in error would restore as one saved before it */
    if (!state) { log_text(in, fmi2Error, "logStatusError", "fmi2GetFMUstate: no place for the state given"); LEAVE(fmi2Error); }
    PyObject *saved = call(in->slave, "_get_fmu_state", NULL, NULL, NULL);
    if (!saved) LEAVE(exception(in, "fmi2GetFMUstate"));
    fmi2Status status = hand_out(in, state, saved, "fmi2GetFMUstate");
    LEAVE(drain_log(in, status));
}

fmi2Status fmi2SetFMUstate(fmi2Component c, fmi2FMUstate state)
{
    ENTER
    if (state_index(in, state) < 0) LEAVE(not_a_state(in, "fmi2SetFMUstate"));
    PyObject *r = call(in->slave, "_set_fmu_state", (PyObject *)state, NULL, NULL);
    fmi2Status status = finish(in, r, "fmi2SetFMUstate");
    if (status <= fmi2Warning && in->error_since) {  /* back at a state saved before the error */
        free(in->error_since);
        in->error_since = NULL;
    }
    LEAVE(status);
}

fmi2Status fmi2FreeFMUstate(fmi2Component c, fmi2FMUstate *state)
{
    ENTER
    if (!state) LEAVE(fmi2OK);
    Py_ssize_t mistaken = state_index(in, (void *)state);  /* compared only: nothing read through it */
    if (mistaken >= 0) {
        forget_state(in, mistaken);
        /* freed as the host meant it: fmi2OK (fmusim stops at anything else), the note for a host that logs */
        log_text(in, fmi2OK, "logAll", "fmi2FreeFMUstate was given the FMU state itself, not the address of "
                 "the variable holding it; the state is freed, the variable still points to it");
        LEAVE(fmi2OK);
    }
    if (!*state) LEAVE(fmi2OK);
    Py_ssize_t i = state_index(in, *state);
    if (i < 0) LEAVE(not_a_state(in, "fmi2FreeFMUstate"));
    forget_state(in, i);
    *state = NULL;
    LEAVE(fmi2OK);
}

static PyObject *state_bytes(Instance *in, fmi2FMUstate state)
{
    return call(in->cls, "_fmu_state_to_bytes", (PyObject *)state, NULL, NULL);
}

fmi2Status fmi2SerializedFMUstateSize(fmi2Component c, fmi2FMUstate state, size_t *size)
{
    ENTER
    if (state_index(in, state) < 0) LEAVE(not_a_state(in, "fmi2SerializedFMUstateSize"));
    PyObject *bytes = state_bytes(in, state);
    if (!bytes) LEAVE(exception(in, "fmi2SerializedFMUstateSize"));
    *size = (size_t)PyBytes_Size(bytes);
    Py_DECREF(bytes);
    LEAVE(drain_log(in, fmi2OK));
}

fmi2Status fmi2SerializeFMUstate(fmi2Component c, fmi2FMUstate state, fmi2Byte serializedState[], size_t size)
{
    ENTER
    if (state_index(in, state) < 0) LEAVE(not_a_state(in, "fmi2SerializeFMUstate"));
    PyObject *bytes = state_bytes(in, state);
    if (!bytes) LEAVE(exception(in, "fmi2SerializeFMUstate"));
    if ((size_t)PyBytes_Size(bytes) > size) {
        Py_DECREF(bytes);
        log_text(in, fmi2Error, "logStatusError", "fmi2SerializeFMUstate: the buffer is smaller than fmi2SerializedFMUstateSize said");
        LEAVE(fmi2Error);
    }
    memcpy(serializedState, PyBytes_AsString(bytes), (size_t)PyBytes_Size(bytes));
    Py_DECREF(bytes);
    LEAVE(drain_log(in, fmi2OK));
}

/* Bytes that are not a state of this FMU: the slave said why (a ValueError); nothing of the
 * instance was touched, so it is an fmi2Error, not the end of the instance. */
static fmi2Status refused_bytes(Instance *in)
{
    if (!PyErr_ExceptionMatches(PyExc_ValueError)) return exception(in, "fmi2DeSerializeFMUstate");
    char name[256], text[1600], message[2048];
    take_exception(name, sizeof name, text, sizeof text);
    snprintf(message, sizeof message, "fmi2DeSerializeFMUstate: %s", text[0] ? text : "the bytes are not a state of this FMU");
    log_text(in, fmi2Error, "logStatusError", message);
    return fmi2Error;
}

fmi2Status fmi2DeSerializeFMUstate(fmi2Component c, const fmi2Byte serializedState[], size_t size, fmi2FMUstate *state)
{
    ENTER
    PyObject *bytes = PyBytes_FromStringAndSize(serializedState, (Py_ssize_t)size);
    PyObject *saved = bytes ? call(in->cls, "_fmu_state_from_bytes", bytes, NULL, NULL) : NULL;
    Py_XDECREF(bytes);
    if (!saved) LEAVE(refused_bytes(in));
    fmi2Status status = hand_out(in, state, saved, "fmi2DeSerializeFMUstate");
    LEAVE(drain_log(in, status));
}

