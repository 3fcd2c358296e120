/*
 * The model exchange calls of the slave library (included by python_slave.c, whose Instance, name
 * helpers and answers it uses): each is the slave's method of PythonFMU3's name, so that a model
 * written for PythonFMU3's model exchange moves here unchanged, and a method the slave does not
 * define has the meaning the standard gives an FMU without it:
 *
 *   set_time(t)                              (absent: the slave's attribute ``time`` is set)
 *   get_continuous_states() -> n floats      set_continuous_states(list of n floats)
 *   get_continuous_state_derivatives() -> n floats
 *   get_event_indicators() -> n floats       (absent: none)
 *   get_nominals_of_continuous_states(n) -> n floats   (absent: 1.0 each)
 *   enter_event_mode(), enter_continuous_time_mode()   (absent: nothing to do)
 *   update_discrete_states() -> a result with PythonFMU3's fields discreteStatesNeedUpdate,
 *       terminateSimulation, nominalContinuousStatesChanged, valuesOfContinuousStatesChanged,
 *       nextEventTimeDefined, nextEventTime (absent, or None, or a field left out: false)
 *   completed_integrator_step() -> (enter_event_mode, terminate_simulation)   (absent, None: neither)
 *
 * A method that raises is an Error with its traceback (the instance in error, as for every call);
 * one that answers a status, that status.  A vector of the wrong length, or a value that is not a
 * number, is an Error naming the method, the length and the call.
 */

static int offers(Instance *in, const char *method)
{
    PyObject *name = interned(method);
    return name && PyObject_HasAttr(in->slave, name) == 1;
}

static const char *const VECTOR_METHODS[] = {"get_continuous_states", "set_continuous_states", "get_continuous_state_derivatives",
                                             "get_event_indicators", "get_nominals_of_continuous_states"};

int slave_set_time(void *c, double t)
{
    ENTER
    GOING_ON(NAME(set_time))
    PyObject *value = PyFloat_FromDouble(t);
    in->time = t;
    if (!value) LEAVE(exception(in, NAME(set_time)));
    if (offers(in, "set_time")) {
        PyObject *r = call(in->slave, "set_time", value, NULL, NULL);
        Py_DECREF(value);
        LEAVE(finish(in, r, NAME(set_time)));
    }
    int set = PyObject_SetAttr(in->slave, interned("time"), value);
    Py_DECREF(value);
    if (set != 0) LEAVE(exception(in, NAME(set_time)));
    LEAVE(drain_log(in, SLAVE_OK));
}

/* A Python TypeError naming `method` and `function`: its result is not `n` numbers. */
static int wrong_vector(Instance *in, const char *method, const char *function, size_t n, Py_ssize_t got)
{
    if (!PyErr_Occurred())
        PyErr_Format(PyExc_TypeError, "%s returned %zd values where the model declares %zu", method, got, n);
    return exception(in, function);
}

int slave_vector(void *c, int which, double values[], size_t n)
{
    ENTER
    if (which < SLAVE_STATES || which > SLAVE_NOMINALS) LEAVE(SLAVE_ERROR);
    const char *method = VECTOR_METHODS[which], *function = NAME(vector[which]);
    if (which == SLAVE_SET_STATES) {
        GOING_ON(function)
        PyObject *list = PyList_New((Py_ssize_t)n);
        for (size_t i = 0; list && i < n; ++i) PyList_SetItem(list, (Py_ssize_t)i, PyFloat_FromDouble(values[i]));
        PyObject *r = list && !PyErr_Occurred() ? call(in->slave, method, list, NULL, NULL) : NULL;
        Py_XDECREF(list);
        LEAVE(finish(in, r, function));
    }
    if (!offers(in, method)) {  /* the standard's meaning of an FMU without it */
        if (which == SLAVE_NOMINALS) { for (size_t i = 0; i < n; ++i) values[i] = 1.0; LEAVE(SLAVE_OK); }
        if (which == SLAVE_EVENT_INDICATORS && n == 0) LEAVE(SLAVE_OK);
    }
    PyObject *size = which == SLAVE_NOMINALS ? PyLong_FromLong((long)n) : NULL;
    PyObject *r = which != SLAVE_NOMINALS || size ? call(in->slave, method, size, NULL, NULL) : NULL;
    Py_XDECREF(size);
    if (!r) LEAVE(exception(in, function));
    Py_ssize_t got = PySequence_Size(r);
    if (got != (Py_ssize_t)n) { Py_DECREF(r); LEAVE(wrong_vector(in, method, function, n, got)); }
    for (size_t i = 0; i < n; ++i) {
        PyObject *item = PySequence_GetItem(r, (Py_ssize_t)i);
        values[i] = item ? PyFloat_AsDouble(item) : -1.0;
        Py_XDECREF(item);
    }
    Py_DECREF(r);
    if (PyErr_Occurred()) LEAVE(exception(in, function));
    LEAVE(drain_log(in, SLAVE_OK));
}

/* How many values the getter `which` (SLAVE_STATES, SLAVE_EVENT_INDICATORS) answers now: FMI
 * 3.0's fmi3GetNumberOfContinuousStates and fmi3GetNumberOfEventIndicators. */
int slave_count(void *c, int which, size_t *n)
{
    ENTER
    *n = 0;
    if (which != SLAVE_STATES && which != SLAVE_EVENT_INDICATORS) LEAVE(SLAVE_ERROR);
    const char *method = VECTOR_METHODS[which], *function = NAME(vector[which]);
    if (which == SLAVE_EVENT_INDICATORS && !offers(in, method)) LEAVE(SLAVE_OK);
    PyObject *r = call(in->slave, method, NULL, NULL, NULL);
    if (!r) LEAVE(exception(in, function));
    Py_ssize_t got = PySequence_Size(r);
    Py_DECREF(r);
    if (got < 0) LEAVE(exception(in, function));
    *n = (size_t)got;
    LEAVE(drain_log(in, SLAVE_OK));
}

int slave_enter_mode(void *c, int event_mode)
{
    ENTER
    const char *method = event_mode ? "enter_event_mode" : "enter_continuous_time_mode";
    const char *function = event_mode ? NAME(enter_event_mode) : NAME(enter_continuous_time_mode);
    GOING_ON(function)
    if (!offers(in, method)) LEAVE(SLAVE_OK);
    LEAVE(finish(in, call(in->slave, method, NULL, NULL, NULL), function));
}

/* The truth of `result`'s field `field` (0 when it has none); -1 with a Python error. */
static int field_flag(PyObject *result, const char *field)
{
    PyObject *name = interned(field);
    if (!name || PyObject_HasAttr(result, name) != 1) return 0;
    PyObject *value = PyObject_GetAttr(result, name);
    int flag = value ? PyObject_IsTrue(value) : -1;
    Py_XDECREF(value);
    return flag;
}

int slave_update_discrete_states(void *c, SlaveEvents *events)
{
    ENTER
    GOING_ON(NAME(update_discrete_states))
    memset(events, 0, sizeof *events);
    if (!offers(in, "update_discrete_states")) LEAVE(SLAVE_OK);
    PyObject *r = call(in->slave, "update_discrete_states", NULL, NULL, NULL);
    if (!r) LEAVE(exception(in, NAME(update_discrete_states)));
    int status = answered(r);
    if (r != Py_None) {
        int *flags[] = {&events->need_update, &events->terminate, &events->nominals_changed, &events->values_changed,
                        &events->next_event_defined};
        const char *fields[] = {"discreteStatesNeedUpdate", "terminateSimulation", "nominalContinuousStatesChanged",
                                "valuesOfContinuousStatesChanged", "nextEventTimeDefined"};
        for (size_t i = 0; i < sizeof flags / sizeof flags[0]; ++i) *flags[i] = field_flag(r, fields[i]);
        PyObject *next = events->next_event_defined == 1 ? attribute(r, "nextEventTime") : NULL;
        if (next) { events->next_event_time = PyFloat_AsDouble(next); Py_DECREF(next); }
    }
    Py_DECREF(r);
    if (PyErr_Occurred()) LEAVE(exception(in, NAME(update_discrete_states)));
    if (events->terminate) in->terminated = 1;
    LEAVE(drain_log(in, status < 0 ? SLAVE_OK : status));
}

int slave_completed_integrator_step(void *c, int *enter_event_mode, int *terminate)
{
    ENTER
    GOING_ON(NAME(completed_integrator_step))
    *enter_event_mode = *terminate = 0;
    if (!offers(in, "completed_integrator_step")) LEAVE(SLAVE_OK);
    PyObject *r = call(in->slave, "completed_integrator_step", NULL, NULL, NULL);
    if (!r) LEAVE(exception(in, NAME(completed_integrator_step)));
    if (r != Py_None) {
        PyObject *first = PySequence_GetItem(r, 0), *second = first ? PySequence_GetItem(r, 1) : NULL;
        *enter_event_mode = first ? PyObject_IsTrue(first) == 1 : 0;
        *terminate = second ? PyObject_IsTrue(second) == 1 : 0;
        Py_XDECREF(first); Py_XDECREF(second);
    }
    Py_DECREF(r);
    if (PyErr_Occurred()) LEAVE(exception(in, NAME(completed_integrator_step)));
    if (*terminate) in->terminated = 1;
    LEAVE(drain_log(in, SLAVE_OK));
}
