/*
 * The FMU states (included by python_slave.c, whose Instance, ENTER/LEAVE, call and log helpers it
 * uses): getting, setting and freeing them, their serialization, and the one list of the states
 * the FMU handed out, whichever standard's front asks.  A state is the Python slave's own object
 * (its _get_fmu_state()) with the instance's time beside it; serialized, the bytes its class
 * writes (_fmu_state_to_bytes), which it alone reads back (_fmu_state_from_bytes), then the time's
 * eight.
 */

typedef struct {
    PyObject *object;  /* its reference held */
    double time;
} Saved;

/* Every state handed out is remembered until it is freed, so that a pointer that is not one of
 * them is refused by name instead of being taken for a state (a crash).  The list is the
 * library's, not an instance's: a state may be restored into another instance of the FMU, and
 * outlives the instance that saved it.  Touched only with the GIL held.  One importer mistake is
 * common enough to be served: fmusim 0.0.39 hands the free function the state itself instead of
 * its address. */
static Saved **states = NULL;
static size_t n_states = 0, states_capacity = 0;

static Py_ssize_t state_index(const void *state)
{
    for (size_t i = 0; state && i < n_states; ++i) if (states[i] == state) return (Py_ssize_t)i;
    return -1;
}

static int remember_state(Saved *state)
{
    if (n_states == states_capacity) {
        size_t capacity = states_capacity ? 2 * states_capacity : 4;
        Saved **grown = realloc(states, capacity * sizeof *grown);
        if (!grown) return 0;
        states = grown;
        states_capacity = capacity;
    }
    states[n_states++] = state;
    return 1;
}

/* Frees the state; the list itself goes with its last state, because the front unloads this
 * library when its last instance is freed, and a list left allocated then would be lost at every
 * unload (48 bytes a time: tests/test_leaks.py). */
static void forget_state(Py_ssize_t i)
{
    Py_DECREF(states[i]->object);
    free(states[i]);
    states[i] = states[--n_states];
    if (n_states == 0) {
        free(states);
        states = NULL;
        states_capacity = 0;
    }
}

static int not_a_state(Instance *in, const char *function)
{
    char message[256];
    snprintf(message, sizeof message, "%s: the FMU state given is not one this FMU handed out (or it was freed)", function);
    log_text(in, SLAVE_ERROR, "logStatusError", message);
    return SLAVE_ERROR;
}

static int refuse_state(Instance *in, const char *function, const char *why)
{
    char message[512];
    snprintf(message, sizeof message, "%s: %s", function, why);
    log_text(in, SLAVE_ERROR, "logStatusError", message);
    return SLAVE_ERROR;
}

/* Put `object` (a new reference) and `time` where *state points: over the state given there,
 * which must be one of the list, or as a new one. */
static int hand_out(Instance *in, void **state, PyObject *object, double time, const char *function)
{
    if (*state) {
        Py_ssize_t i = state_index(*state);
        if (i < 0) { Py_DECREF(object); return not_a_state(in, function); }
        Py_DECREF(states[i]->object);  /* the standard: a given state is overwritten */
        states[i]->object = object;
        states[i]->time = time;
        return SLAVE_OK;
    }
    Saved *saved = malloc(sizeof *saved);
    if (!saved || !remember_state(saved)) {
        free(saved);
        Py_DECREF(object);
        return refuse_state(in, function, "out of memory for one more FMU state");
    }
    saved->object = object;
    saved->time = time;
    *state = saved;
    return SLAVE_OK;
}

int slave_get_state(void *c, void **state)
{
    ENTER
    GOING_ON(NAME(get_state))  /* a state saved in error would restore as one saved before it */
    if (!state) LEAVE(refuse_state(in, NAME(get_state), "no place for the state given"));
    if (*state && state_index(*state) < 0) LEAVE(not_a_state(in, NAME(get_state)));  /* before the slave's work */
    PyObject *object = call(in->slave, "_get_fmu_state", NULL, NULL, NULL);
    if (!object) LEAVE(exception(in, NAME(get_state)));
    int status = hand_out(in, state, object, in->time, NAME(get_state));
    LEAVE(drain_log(in, status));
}

int slave_set_state(void *c, void *state)
{
    ENTER
    Py_ssize_t i = state_index(state);
    if (i < 0) LEAVE(not_a_state(in, NAME(set_state)));
    PyObject *r = call(in->slave, "_set_fmu_state", states[i]->object, NULL, NULL);
    int status = finish(in, r, NAME(set_state));
    if (status <= SLAVE_WARNING) {
        in->time = states[i]->time;
        if (in->error_since) {  /* back at a state saved before the error */
            free(in->error_since);
            in->error_since = NULL;
        }
    }
    LEAVE(status);
}

int slave_free_state(void *c, void **state)
{
    ENTER
    if (!state) LEAVE(SLAVE_OK);
    Py_ssize_t mistaken = state_index((void *)state);  /* compared only: nothing read through it */
    if (mistaken >= 0) {
        forget_state(mistaken);
        /* freed as the host meant it: OK (fmusim stops at anything else), the note for a host that logs */
        char message[256];
        snprintf(message, sizeof message, "%s was given the FMU state itself, not the address of the variable holding it; "
                 "the state is freed, the variable still points to it", NAME(free_state));
        log_text(in, SLAVE_OK, "logAll", message);
        LEAVE(SLAVE_OK);
    }
    if (!*state) LEAVE(SLAVE_OK);
    Py_ssize_t i = state_index(*state);
    if (i < 0) LEAVE(not_a_state(in, NAME(free_state)));
    forget_state(i);
    *state = NULL;
    LEAVE(SLAVE_OK);
}

/* The slave's bytes of a state of the list (a new reference), or NULL with a Python error. */
static PyObject *state_bytes(Instance *in, Py_ssize_t i)
{
    return call(in->cls, "_fmu_state_to_bytes", states[i]->object, NULL, NULL);
}

int slave_state_size(void *c, void *state, size_t *size)
{
    ENTER
    Py_ssize_t i = state_index(state);
    if (i < 0) LEAVE(not_a_state(in, NAME(state_size)));
    PyObject *bytes = state_bytes(in, i);
    if (!bytes) LEAVE(exception(in, NAME(state_size)));
    *size = (size_t)PyBytes_Size(bytes) + sizeof(double);
    Py_DECREF(bytes);
    LEAVE(drain_log(in, SLAVE_OK));
}

int slave_serialize_state(void *c, void *state, unsigned char serialized[], size_t size)
{
    ENTER
    Py_ssize_t i = state_index(state);
    if (i < 0) LEAVE(not_a_state(in, NAME(serialize_state)));
    PyObject *bytes = state_bytes(in, i);
    if (!bytes) LEAVE(exception(in, NAME(serialize_state)));
    size_t n = (size_t)PyBytes_Size(bytes);
    if (n + sizeof(double) > size) {
        Py_DECREF(bytes);
        char why[256];
        snprintf(why, sizeof why, "a buffer of %zu bytes is smaller than the %zu %s said", size, n + sizeof(double), NAME(state_size));
        LEAVE(refuse_state(in, NAME(serialize_state), why));
    }
    memcpy(serialized, PyBytes_AsString(bytes), n);
    memcpy(serialized + n, &states[i]->time, sizeof(double));
    Py_DECREF(bytes);
    LEAVE(drain_log(in, SLAVE_OK));
}

/* Bytes that are not a state of this FMU: the slave said why (a ValueError); nothing of the
 * instance was touched, so it is an Error, not the end of the instance. */
static int refused_bytes(Instance *in)
{
    if (!PyErr_ExceptionMatches(PyExc_ValueError)) return exception(in, NAME(deserialize_state));
    char name[256], text[1600];
    take_exception(name, sizeof name, text, sizeof text);
    return refuse_state(in, NAME(deserialize_state), text[0] ? text : "the bytes are not a state of this FMU");
}

int slave_deserialize_state(void *c, const unsigned char serialized[], size_t size, void **state)
{
    ENTER
    if (size < sizeof(double)) {
        char why[128];
        snprintf(why, sizeof why, "%zu bytes are not a serialized state of this FMU", size);
        LEAVE(refuse_state(in, NAME(deserialize_state), why));
    }
    if (!state) LEAVE(refuse_state(in, NAME(deserialize_state), "no place for the state given"));
    if (*state && state_index(*state) < 0) LEAVE(not_a_state(in, NAME(deserialize_state)));  /* before the slave's work */
    PyObject *bytes = PyBytes_FromStringAndSize((const char *)serialized, (Py_ssize_t)(size - sizeof(double)));
    PyObject *object = bytes ? call(in->cls, "_fmu_state_from_bytes", bytes, NULL, NULL) : NULL;
    Py_XDECREF(bytes);
    if (!object) LEAVE(refused_bytes(in));
    double time;
    memcpy(&time, serialized + size - sizeof(double), sizeof(double));
    int status = hand_out(in, state, object, time, NAME(deserialize_state));
    LEAVE(drain_log(in, status));
}
