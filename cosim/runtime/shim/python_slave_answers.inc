/*
 * How a call of the slave library ends (included by python_slave.c, whose Instance and name
 * helpers it uses): the slave's queued messages handed to the host, the status a method's result
 * answers (pythonfmu's rule, python_slave.c), a Python exception as an Error with its traceback
 * (the instance in error from then on), and the refusal of a call made in error.
 */

/* -- logging ----------------------------------------------------------------------------------- */

/* The text goes as the message itself, unformatted: the front, the only caller of this library,
 * escapes it for an FMI 2.0 host (fmi2_front.c); FMI 3.0's messages are plain text. */
static void log_text(Instance *in, int status, const char *category, const char *text)
{
    if (in->log) in->log(in->environment, in->name, status, category, text);
}

/* The end of a call that returns `status`: the slave's queued messages handed to the host (all of
 * them with logging on, or when the call does not return OK; else none) and the queue emptied.
 * Returns `status`: a message's own status is its tag, not the call's. */
static int drain_log(Instance *in, int status)
{
    Py_ssize_t n = in->log_queue ? PyList_Size(in->log_queue) : 0;
    if (n <= 0) return status;
    for (Py_ssize_t i = 0; (in->logging_on || status != SLAVE_OK) && i < n; ++i) {
        PyObject *msg = PyList_GetItem(in->log_queue, i);
        PyObject *said = attribute(msg, "status");
        PyObject *category = attribute(msg, "category");
        PyObject *text = attribute(msg, "msg");
        PyObject *text_str = text ? PyObject_Str(text) : NULL;
        PyObject *category_str = category && category != Py_None ? PyObject_Str(category) : NULL;
        long s = said ? PyLong_AsLong(said) : (long)SLAVE_ERROR;
        if (s < SLAVE_OK || s > SLAVE_PENDING) s = SLAVE_ERROR;
        const char *t = text_str ? PyUnicode_AsUTF8AndSize(text_str, NULL) : NULL;
        const char *c = category_str ? PyUnicode_AsUTF8AndSize(category_str, NULL) : NULL;
        PyErr_Clear();
        log_text(in, (int)s, c ? c : "logAll", t ? t : "(a message that is not text)");
        Py_XDECREF(said); Py_XDECREF(category); Py_XDECREF(text); Py_XDECREF(text_str); Py_XDECREF(category_str);
    }
    PyList_SetSlice(in->log_queue, 0, n, NULL);
    return status;
}

/* A status value of pythonfmu's Fmi2Status or PythonFMU3's Fmi3Status (each FMU has its own copy
 * of its package, so the enumeration is known by its name; the two agree from OK to Fatal), or -1. */
static int status_value(PyObject *object)
{
    PyObject *type = PyObject_Type(object);
    PyObject *name = type ? attribute(type, "__name__") : NULL;
    const char *n = name ? PyUnicode_AsUTF8AndSize(name, NULL) : NULL;
    long value = n && (strcmp(n, "Fmi2Status") == 0 || strcmp(n, "Fmi3Status") == 0) ? PyLong_AsLong(object) : -1;
    Py_XDECREF(type); Py_XDECREF(name);
    PyErr_Clear();
    return value >= SLAVE_OK && value <= SLAVE_FATAL ? (int)value : -1;
}

/* The status a method's result answers: a status value itself, or a result whose `status` is one
 * (PythonFMU3's Fmi3StepResult); -1 for any other result (None, a truth value, the values read). */
static int answered(PyObject *result)
{
    if (result == Py_None || result == Py_True || result == Py_False) return -1;  /* the usual answers, at once */
    int status = status_value(result);
    if (status >= 0) return status;
    PyObject *inner = PyObject_HasAttr(result, interned("status")) ? attribute(result, "status") : NULL;
    status = inner ? status_value(inner) : -1;
    Py_XDECREF(inner);
    PyErr_Clear();
    return status;
}

/* The pending Python exception, cleared: its type name and text (either may be empty) into
 * `name` and `text`, and its traceback as Python prints it, a new string (NULL without one). */
static char *take_exception(char *name, size_t name_size, char *text, size_t text_size)
{
    PyObject *type, *value, *traceback;
    PyErr_Fetch(&type, &value, &traceback);
    PyErr_NormalizeException(&type, &value, &traceback);
    PyObject *said = value ? PyObject_Str(value) : NULL;
    PyObject *type_name = type ? attribute(type, "__name__") : NULL;
    const char *t = said ? PyUnicode_AsUTF8AndSize(said, NULL) : NULL;
    const char *n = type_name ? PyUnicode_AsUTF8AndSize(type_name, NULL) : NULL;
    PyErr_Clear();
    snprintf(name, name_size, "%s", n ? n : "");
    snprintf(text, text_size, "%s", t ? t : "");
    char *printed = NULL;
    PyObject *module = type && value ? PyImport_ImportModule("traceback") : NULL;
    PyObject *lines = module ? call(module, "format_exception", type, value, traceback ? traceback : Py_None) : NULL;
    PyObject *nothing = lines ? PyUnicode_FromString("") : NULL;
    PyObject *whole = nothing ? call(nothing, "join", lines, NULL, NULL) : NULL;
    const char *w = whole ? PyUnicode_AsUTF8AndSize(whole, NULL) : NULL;
    if (w) {
        size_t length = strlen(w);
        while (length && w[length - 1] == '\n') --length;
        if ((printed = malloc(length + 1))) { memcpy(printed, w, length); printed[length] = '\0'; }
    }
    PyErr_Clear();  /* no traceback module (or no memory for it): the type and the text still go */
    Py_XDECREF(module); Py_XDECREF(lines); Py_XDECREF(nothing); Py_XDECREF(whole);
    Py_XDECREF(said); Py_XDECREF(type_name); Py_XDECREF(type); Py_XDECREF(value); Py_XDECREF(traceback);
    return printed;
}

/* The pending Python exception as an Error, naming the FMI function, with its traceback; the
 * instance is in error from then on (the first error is the one named). */
static int exception(Instance *in, const char *function)
{
    char name[256], text[1600], first[2048];
    char *printed = take_exception(name, sizeof name, text, sizeof text);
    snprintf(first, sizeof first, "%s: the slave raised %s: %s", function, name[0] ? name : "an exception", text);
    drain_log(in, SLAVE_ERROR);
    size_t size = strlen(first) + (printed ? strlen(printed) : 0) + 2;
    char *message = malloc(size);
    if (message) snprintf(message, size, printed ? "%s\n%s" : "%s", first, printed);
    log_text(in, SLAVE_ERROR, "logStatusError", message ? message : first);
    free(message); free(printed);
    if (!in->error_since) in->error_since = strdup(first);
    return SLAVE_ERROR;
}

/* A call that would go on simulating, made while the instance is in error: refused. */
static int refused(Instance *in, const char *function)
{
    char message[2400];
    snprintf(message, sizeof message, "%s refused: the instance is in error since %s (call %s, or %s with a "
             "state saved before the error)", function, in->error_since, in->names->reset, in->names->set_state);
    log_text(in, SLAVE_ERROR, "logStatusError", message);
    return SLAVE_ERROR;
}
#define GOING_ON(function) if (in->error_since) LEAVE(refused(in, function));

/* The end of every call that entered Python: the result's fate (an exception, the status it
 * answers, else OK) and the log. */
static int finish(Instance *in, PyObject *result, const char *function)
{
    if (!result) return exception(in, function);
    int status = answered(result);
    Py_DECREF(result);
    return drain_log(in, status < 0 ? SLAVE_OK : status);
}
