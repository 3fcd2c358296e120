/*
 * Our FMUs' Python slave behind the slave interface (slave_api.h), on Linux and Windows, for the
 * front of either standard: what pythonfmu's export library does (import the slave module from
 * the FMU's resources, instantiate the Fmi2Slave class named after the model, call its methods,
 * forward its log queue), written for speed.  Below, the calls go by their FMI 2.0 names; an FMI
 * 3.0 front's are its own, and so are the names in the messages (SlaveNames).
 *
 * Built with the stable ABI of 3.10 (python_abi.h), so one build serves any Python 3.10 or newer;
 * its C-API symbols resolve against the interpreter of the process, which the front
 * (fmi2_front.c or fmi3_front.c, the library the host loads, in front of this one) has made
 * available.  It is shipped in the FMU as <modelIdentifier> followed by INNER_SUFFIX
 * (<modelIdentifier>.python.so on Linux) in place of pythonfmu's library.  Why not pythonfmu's: each of its
 * calls builds Python lists, parses a format string, and decodes four attribute names to drain
 * the log queue (22 us per step of the paper's loop on FMUs that do nothing), and it answers a
 * Python exception with fmi2Fatal after releasing the slave, which makes a later fmi2FreeInstance
 * corrupt the interpreter.
 *
 * The fast path.  A slave that offers ``_fmi_layout()`` (fmu_glue.Slave does) keeps the values of
 * its Real inputs and outputs in memory this library owns (``reals``, indexed by value
 * reference, handed to the slave as a memoryview) with a flag byte ``stale`` that says its
 * outputs must be recomputed: this library sets it for the inputs it writes itself, the slave
 * for every other change (its setters, its set-up and initialization, a restored state), each
 * once, by whoever makes the change.  Then fmi2SetReal of finite input values and fmi2GetReal of fresh
 * outputs never enter Python at all; reading a stale output calls the slave's ``_refresh()``
 * once; fmi2DoStep is one method call.  Anything else - a parameter, a non-finite input, another
 * type, an unknown value reference, a slave without the layout - takes the slow path through the
 * slave's own ``get_real``/``set_real``/... methods, with the same results.
 *
 * A Python exception that escapes the slave is fmi2Error (pythonfmu's library answers fmi2Fatal and
 * releases the slave): its type, text and traceback go to the log, and the instance is in error
 * from then on, as the standard's state machine says: a call that would go on simulating
 * (fmi2DoStep, a set, the set-up and initialization, fmi2Terminate) is refused with fmi2Error and
 * the first error named, while the values can still be read, a state saved before restored
 * (fmi2SetFMUstate), the instance reset (fmi2Reset) or freed.
 *
 * A call's status is pythonfmu's rule: what the slave's method answered, never what it logged.
 * A method that returns normally is fmi2OK; fmi2DoStep is fmi2OK for a true answer and
 * fmi2Discard for a false one; an exception is fmi2Error (above).  A method may also answer a
 * status itself: an Fmi2Status (pythonfmu's) or Fmi3Status (PythonFMU3's) value, or a result with
 * one as its ``status`` (PythonFMU3's Fmi3StepResult), is the call's status (our own slaves answer
 * their refusals so, fmu_glue/slave.py).  A message the slave queued carries its status as a tag
 * of its own: it reaches the host with logging on (the front filters its categories), and with
 * logging off only when the call it came with does not return fmi2OK (then it explains the
 * call; a call that succeeds says nothing with logging off, as pythonfmu's library and FMI 3.0
 * have it).  A message of this library's own goes with the status it returns.
 */
#ifndef _GNU_SOURCE
#define _GNU_SOURCE
#endif
#include "platform.h"
#include "python_abi.h"  /* the stable ABI of 3.10, declared without Python's headers */

#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "slave_api.h"
#include "python_build.h"  /* INNER_SUFFIX, the kinds of value reference (written from the Python side's constants) */


typedef struct {
    PyObject *slave, *cls, *kwargs, *log_queue, *strings;
    PyObject *do_step, *refresh;  /* the slave's bound methods of the hot path */
    SlaveLogger *log;     /* the front's, with its environment */
    void *environment;
    const SlaveNames *names;  /* the calling standard's words, for the messages */
    char *name;
    double *reals;        /* the fast path's values, by value reference */
    unsigned char *kinds; /* what each value reference is (the enum above) */
    unsigned char stale;  /* outputs must be recomputed before they are read */
    int terminated;       /* the last step asks to end the simulation: refused (as pythonfmu says), or said so */
    double time;          /* the independent variable: the start time, then the end of each step taken (its start, refused) */
    size_t count;         /* value references with a kind */
    char *error_since;    /* the exception that put the instance in error (its first line), or NULL */
    int logging_on;       /* the host's debug logging (at instantiation, then slave_set_logging) */
} Instance;

/* -- names ------------------------------------------------------------------------------------- */

/* The attribute names this library looks up, each an interned string made once and kept (the
 * interpreter is never finalized).  A name made anew at every call, as PyObject_CallMethod and
 * PyObject_GetAttrString make it, is then remembered by CPython's attribute caches against each
 * new instance: memory in use that grows with the instances an FMU makes (16 KB over 400
 * instantiations measured, tests/test_leaks.py) where an interned name is the same object every
 * time.  Touched only with the GIL held. */
static PyObject *interned(const char *text)
{
    static struct { const char *text; PyObject *name; } names[48];
    size_t i = 0;
    for (; i < sizeof names / sizeof names[0] && names[i].text; ++i)
        if (names[i].text == text || strcmp(names[i].text, text) == 0) return names[i].name;
    PyObject *name = PyUnicode_InternFromString(text);
    if (name && i < sizeof names / sizeof names[0]) { names[i].text = text; names[i].name = name; }
    return name;  /* past the table (never, with the names below): a reference no one drops */
}

static PyObject *attribute(PyObject *object, const char *text)
{
    PyObject *name = interned(text);
    return name ? PyObject_GetAttr(object, name) : NULL;
}

/* object.method(a, b, c), the arguments up to the first NULL. */
static PyObject *call(PyObject *object, const char *method, PyObject *a, PyObject *b, PyObject *c)
{
    PyObject *name = interned(method);
    return name ? PyObject_CallMethodObjArgs(object, name, a, b, c, NULL) : NULL;
}

/* -- answers: how a method's result, an exception and the slave's log become a call's status and
 * its messages (python_slave_answers.inc) ------------------------------------------------------- */

#include "python_slave_answers.inc"

#define GIL PyGILState_STATE gil_ = PyGILState_Ensure(); int status_;
#define ENTER Instance *in = (Instance *)c; GIL
#define NAME(call) (in->names->call)
#define LEAVE(status) do { status_ = (status); PyGILState_Release(gil_); return status_; } while (0)

/* -- instantiation ----------------------------------------------------------------------------- */

#include "python_slave_paths.inc"  /* where the model and its Python come from */

/* Before the fast path's memory goes: the slave that used it keeps copies of the values. */
static void detach(Instance *in)
{
    if (!in->reals || !in->slave) return;
    PyObject *r = call(in->slave, "_fmi_detach", NULL, NULL, NULL);
    if (!r) PyErr_Clear();
    Py_XDECREF(r);
}

/* Make the slave object from in->cls and in->kwargs and bind the fast path if it offers one. */
static int make_slave(Instance *in)
{
    PyObject *args = PyTuple_New(0);
    PyObject *slave = args ? PyObject_Call(in->cls, args, in->kwargs) : NULL;
    Py_XDECREF(args);
    if (!slave) return 0;
    PyObject *queue = call(slave, "_get_log_queue", NULL, NULL, NULL);
    PyObject *do_step = queue ? attribute(slave, "do_step") : NULL;
    if (!do_step) { Py_XDECREF(queue); Py_DECREF(slave); return 0; }
    detach(in);  /* a reset: the old slave keeps copies, our memory goes */
    Py_XDECREF(in->slave); Py_XDECREF(in->log_queue); Py_XDECREF(in->do_step); Py_XDECREF(in->refresh);
    in->slave = slave;
    in->log_queue = queue;
    in->do_step = do_step;
    in->refresh = NULL;
    free(in->reals); free(in->kinds);
    in->reals = NULL; in->kinds = NULL; in->count = 0; in->stale = 1; in->terminated = 0;
    PyObject *offers = interned("_fmi_layout");
    if (!offers) return 0;
    if (!PyObject_HasAttr(slave, offers)) return 1;  /* a foreign slave: the slow path only */
    PyObject *layout = call(slave, "_fmi_layout", NULL, NULL, NULL);  /* bytes: a kind per value reference */
    if (!layout) return 0;
    char *kinds; Py_ssize_t n;
    if (PyBytes_AsStringAndSize(layout, &kinds, &n) != 0) { Py_DECREF(layout); return 0; }
    in->reals = calloc(n ? (size_t)n : 1, sizeof *in->reals);
    in->kinds = malloc(n ? (size_t)n : 1);
    if (!in->reals || !in->kinds) { Py_DECREF(layout); PyErr_NoMemory(); return 0; }
    memcpy(in->kinds, kinds, (size_t)n);
    in->count = (size_t)n;
    Py_DECREF(layout);
    PyObject *reals = PyMemoryView_FromMemory((char *)in->reals, n * (Py_ssize_t)sizeof(double), PyBUF_WRITE);
    PyObject *stale = PyMemoryView_FromMemory((char *)&in->stale, 1, PyBUF_WRITE);
    PyObject *bound = reals && stale ? call(slave, "_fmi_attach", reals, stale, NULL) : NULL;
    Py_XDECREF(reals); Py_XDECREF(stale);
    if (!bound) return 0;
    Py_DECREF(bound);
    return (in->refresh = attribute(slave, "_fmi_refresh")) != NULL;
}

/* The exported functions: the interface, and nothing else. */
#define EXPORTED(name, result, parameters) PLAT_EXPORT result name parameters;
SLAVE_FUNCTIONS(EXPORTED)
#undef EXPORTED

/* ``resources`` as the slave is given it: its separators '/' (a Windows path's too, as a file URI
 * has them) and none at its end; a new string. */
static char *resources_folder(const char *resources)
{
    char *folder = strdup(resources);
    if (!folder) return NULL;
#if defined(_WIN32)
    for (char *p = folder; *p; ++p) if (*p == '\\') *p = '/';
#endif
    size_t n = strlen(folder);
    while (n > 1 && folder[n - 1] == '/') folder[--n] = '\0';
    return folder;
}

void *slave_instantiate(const char *instance, const char *resources_given, int visible, int logging_on,
                        SlaveLogger *log, void *environment, const SlaveNames *names, int model_exchange)
{
    Instance *in = calloc(1, sizeof *in);
    char *name = strdup(instance ? instance : "");
    char *resources = resources_given ? resources_folder(resources_given) : NULL;
    if (!in || !name || (resources_given && !resources)) {
        char message[256];
        snprintf(message, sizeof message, "%s: out of memory", names->instantiate);
        if (log) log(environment, instance, SLAVE_FATAL, "logStatusFatal", message);
        free(in); free(name); free(resources);
        return NULL;
    }
    in->log = log;
    in->environment = environment;
    in->names = names;
    in->name = name;
    in->logging_on = logging_on;
    char problem[4200] = "";
    const char *no_model = "";
    char *model = own_model_identifier(&no_model), *module = NULL;
    if (!model) snprintf(problem, sizeof problem, "%s", no_model);
    else if (!resources) snprintf(problem, sizeof problem, "no resources folder given");
    if (!problem[0]) {
        char path[4096];
        snprintf(path, sizeof path, "%s/slavemodule.txt", resources);
        if (!(module = first_line(path))) snprintf(problem, sizeof problem, "cannot read %s", path);
    }
    if (problem[0]) {
        log_text(in, SLAVE_FATAL, "logStatusFatal", problem);
        free(model); free(resources); free(module); free(in->name); free(in);
        return NULL;
    }
    PyGILState_STATE gil = PyGILState_Ensure();
    int ok = 0;
    PyObject *sys_path = PySys_GetObject("path");  /* borrowed */
    PyObject *folder = PyUnicode_FromString(resources);
    if (sys_path && folder) {
        int present = PySequence_Contains(sys_path, folder);
        if (present == 0) present = PyList_Insert(sys_path, 0, folder) == 0 ? 1 : -1;
        if (present == 1) present = append_own_stdlib(sys_path);
        if (present == 1) present = append_listed_paths(sys_path, resources);
        PyObject *mod = present == 1 ? PyImport_ImportModule(module) : NULL;
        in->cls = mod ? PyObject_GetAttrString(mod, model) : NULL;
        Py_XDECREF(mod);
        in->kwargs = in->cls ? Py_BuildValue("{s:s,s:s,s:O}", "instance_name", in->name, "resources", resources,
                                             "visible", visible ? Py_True : Py_False) : NULL;
        in->strings = in->kwargs ? PyList_New(0) : NULL;
        ok = in->strings && make_slave(in);
        if (ok && model_exchange && PyObject_HasAttr(in->slave, interned("get_continuous_state_derivatives")) != 1) {
            PyErr_Format(PyExc_TypeError, "the model %s offers no model exchange interface (it has no "
                         "get_continuous_state_derivatives): instantiate it for co-simulation", model);
            ok = 0;
        }
    }
    Py_XDECREF(folder);
    if (!ok) {
        exception(in, NAME(instantiate));
        free(in->error_since);
        Py_XDECREF(in->do_step); Py_XDECREF(in->refresh);
        Py_XDECREF(in->slave); Py_XDECREF(in->cls); Py_XDECREF(in->kwargs); Py_XDECREF(in->log_queue); Py_XDECREF(in->strings);
        PyGILState_Release(gil);
        free(model); free(resources); free(module); free(in->reals); free(in->kinds); free(in->name); free(in);
        return NULL;
    }
    drain_log(in, SLAVE_OK);
    PyGILState_Release(gil);
    free(model); free(resources); free(module);
    return in;
}

void slave_free(void *c)
{
    if (!c) return;
    Instance *in = (Instance *)c;
    PyGILState_STATE gil = PyGILState_Ensure();
    detach(in);
    Py_XDECREF(in->slave); Py_XDECREF(in->cls); Py_XDECREF(in->kwargs); Py_XDECREF(in->log_queue); Py_XDECREF(in->strings);
    Py_XDECREF(in->do_step); Py_XDECREF(in->refresh);
    PyGILState_Release(gil);
    free(in->reals); free(in->kinds); free(in->name); free(in->error_since); free(in);
}

/* -- the simple calls --------------------------------------------------------------------------- */

void slave_set_logging(void *c, int on)
{
    ((Instance *)c)->logging_on = on;  /* the front filters the categories */
}

int slave_setup(void *c, int tolerance_defined, double tolerance, double start_time, int stop_defined, double stop_time)
{
    ENTER
    GOING_ON(NAME(setup))
    PyObject *stop = stop_defined ? PyFloat_FromDouble(stop_time) : (Py_INCREF(Py_None), Py_None);
    PyObject *tol = tolerance_defined ? PyFloat_FromDouble(tolerance) : (Py_INCREF(Py_None), Py_None);
    in->time = start_time;
    PyObject *start = PyFloat_FromDouble(start_time);
    PyObject *r = start && stop && tol ? call(in->slave, "setup_experiment", start, stop, tol) : NULL;
    Py_XDECREF(start); Py_XDECREF(stop); Py_XDECREF(tol);
    LEAVE(finish(in, r, NAME(setup)));
}

#define SIMPLE(function, call_name, method) \
    int function(void *c) { ENTER GOING_ON(NAME(call_name)) PyObject *r = call(in->slave, method, NULL, NULL, NULL); LEAVE(finish(in, r, NAME(call_name))); }
SIMPLE(slave_enter_initialization, enter_initialization, "enter_initialization_mode")
SIMPLE(slave_exit_initialization, exit_initialization, "exit_initialization_mode")
SIMPLE(slave_terminate, terminate, "terminate")
#undef SIMPLE

int slave_reset(void *c)
{
    ENTER
    if (!make_slave(in)) LEAVE(exception(in, NAME(reset)));
    free(in->error_since);
    in->error_since = NULL;  /* a new slave: out of error */
    in->time = 0.0;
    LEAVE(drain_log(in, SLAVE_OK));
}

double slave_time(void *c) { return ((Instance *)c)->time; }
int slave_terminated(void *c) { return ((Instance *)c)->terminated; }

/* A step result other than True that is true (a PythonFMU3 model's Fmi3StepResult, through its
 * face, fmi2_face.py): whether it asks, the step taken, to end the simulation (its
 * terminateSimulation; a result that does not say, does not). */
static int ends_simulation(PyObject *result)
{
    PyObject *flag = attribute(result, "terminateSimulation");
    int ends = flag ? PyObject_IsTrue(flag) : 0;
    Py_XDECREF(flag);
    PyErr_Clear();
    return ends > 0;
}

int slave_do_step(void *c, double current, double step)
{
    ENTER
    GOING_ON(NAME(do_step))
    PyObject *t = PyFloat_FromDouble(current), *h = PyFloat_FromDouble(step);
    PyObject *r = t && h ? PyObject_CallFunctionObjArgs(in->do_step, t, h, NULL) : NULL;
    Py_XDECREF(t); Py_XDECREF(h);
    if (!r) LEAVE(exception(in, NAME(do_step)));
    int status = answered(r), accepted = status >= 0 ? status <= SLAVE_WARNING : PyObject_IsTrue(r);
    int ends = accepted > 0 && r != Py_True && ends_simulation(r);
    int none = r == Py_None;
    Py_DECREF(r);
    if (accepted < 0) LEAVE(exception(in, NAME(do_step)));
    if (status < 0) status = accepted ? SLAVE_OK : SLAVE_DISCARD;
    /* a step is taken whole or refused whole: refused, the slave is where the step began (which a
     * state restored since may have moved from the end of the last step taken) */
    in->time = current + (accepted ? step : 0.0);
    in->terminated = !accepted || ends;
    drain_log(in, status);
    if (none) {  /* pythonfmu's rule (a false answer is a refused step), and the reason said: the usual slip */
        char message[200];
        snprintf(message, sizeof message, "%s at t = %.9g s: do_step returned None, which refuses the step "
                 "(%sDiscard): a do_step returns True for a step taken", NAME(do_step), current, NAME(standard));
        log_text(in, SLAVE_DISCARD, "logStatusDiscard", message);
    }
    LEAVE(status);
}

/* -- values ------------------------------------------------------------------------------------ */

/* The slow path: the slave's own method on lists, for whatever the fast path does not serve. */
static PyObject *vr_list(const unsigned int vr[], size_t nvr)
{
    PyObject *list = PyList_New((Py_ssize_t)nvr);
    for (size_t i = 0; list && i < nvr; ++i) PyList_SetItem(list, (Py_ssize_t)i, PyLong_FromUnsignedLong(vr[i]));
    return list;
}

static PyObject *call_get(Instance *in, const char *method, const unsigned int vr[], size_t nvr)
{
    PyObject *vrs = vr_list(vr, nvr);
    PyObject *values = vrs ? call(in->slave, method, vrs, NULL, NULL) : NULL;
    Py_XDECREF(vrs);
    if (values && PyList_Size(values) != (Py_ssize_t)nvr) {
        PyErr_Format(PyExc_TypeError, "%s returned %zd values for %zu value references", method, PyList_Size(values), nvr);
        Py_DECREF(values);
        return NULL;
    }
    return values;
}

static int call_set(Instance *in, const char *method, const unsigned int vr[], size_t nvr, PyObject *values)
{
    PyObject *vrs = vr_list(vr, nvr);
    PyObject *r = vrs && values ? call(in->slave, method, vrs, values, NULL) : NULL;
    Py_XDECREF(vrs); Py_XDECREF(values);
    return finish(in, r, method);
}

static int all_fast(const Instance *in, const unsigned int vr[], size_t nvr, int output)
{
    if (!in->reals) return 0;
    for (size_t i = 0; i < nvr; ++i) {
        if (vr[i] >= in->count) return 0;
        unsigned char k = in->kinds[vr[i]];
        if (output ? k != KIND_OUTPUT && k != KIND_INPUT && k != KIND_INPUT_NO_FEEDTHROUGH : k != KIND_INPUT && k != KIND_INPUT_NO_FEEDTHROUGH) return 0;
    }
    return 1;
}

/* A getter's slow path (the GIL held): the slave's `method` on the value references, each value
 * `v` of its list made the FMI value by `convert`. */
#define SLOW_GET(fmi, method, convert) \
    PyObject *values = call_get(in, method, vr, nvr); \
    if (!values) LEAVE(exception(in, fmi)); \
    for (size_t i = 0; i < nvr; ++i) { PyObject *v = PyList_GetItem(values, (Py_ssize_t)i); value[i] = convert; } \
    Py_DECREF(values); \
    if (PyErr_Occurred()) LEAVE(exception(in, fmi)); \
    LEAVE(drain_log(in, SLAVE_OK));

int slave_get_real(void *c, const unsigned int vr[], size_t nvr, double value[])
{
    Instance *in = (Instance *)c;
    if (all_fast(in, vr, nvr, 1)) {
        int s = SLAVE_OK;
        if (in->stale) {
            PyGILState_STATE gil = PyGILState_Ensure();
            PyObject *r = PyObject_CallObject(in->refresh, NULL);
            s = finish(in, r, NAME(get_real));
            PyGILState_Release(gil);
            if (s > SLAVE_WARNING) return s;
        }
        for (size_t i = 0; i < nvr; ++i) value[i] = in->reals[vr[i]];
        return s;  /* a warning logged while refreshing is the call's status too */
    }
    GIL
    SLOW_GET(NAME(get_real), "get_real", PyFloat_AsDouble(v))
}

int slave_set_real(void *c, const unsigned int vr[], size_t nvr, const double value[])
{
    Instance *in = (Instance *)c;
    if (in->error_since) return refused(in, NAME(set_real));
    if (all_fast(in, vr, nvr, 0)) {
        size_t i = 0;
        while (i < nvr && isfinite(value[i])) ++i;
        if (i == nvr) {  /* finite inputs: taken as they are; anything else the slave itself refuses */
            for (i = 0; i < nvr; ++i) {
                in->reals[vr[i]] = value[i];
                if (in->kinds[vr[i]] == KIND_INPUT) in->stale = 1;
            }
            return SLAVE_OK;
        }
    }
    GIL
    PyObject *values = PyList_New((Py_ssize_t)nvr);
    for (size_t i = 0; values && i < nvr; ++i) PyList_SetItem(values, (Py_ssize_t)i, PyFloat_FromDouble(value[i]));
    LEAVE(call_set(in, "set_real", vr, nvr, values));
}

#define GETTER(function, call_name, type, method, convert) \
    int function(void *c, const unsigned int vr[], size_t nvr, type value[]) { ENTER SLOW_GET(NAME(call_name), method, convert) }
GETTER(slave_get_integer, get_integer, int, "get_integer", (int)PyLong_AsLong(v))
GETTER(slave_get_boolean, get_boolean, int, "get_boolean", PyObject_IsTrue(v) == 1)
#undef GETTER
#undef SLOW_GET

int slave_get_string(void *c, const unsigned int vr[], size_t nvr, const char *value[])
{
    ENTER
    PyObject *values = call_get(in, "get_string", vr, nvr);
    if (!values) LEAVE(exception(in, NAME(get_string)));
    PyList_SetSlice(in->strings, 0, PyList_Size(in->strings), NULL);  /* valid until the next call */
    for (size_t i = 0; i < nvr; ++i) {
        PyObject *bytes = PyUnicode_AsUTF8String(PyList_GetItem(values, (Py_ssize_t)i));
        if (!bytes) break;
        PyList_Append(in->strings, bytes);
        value[i] = PyBytes_AsString(bytes);
        Py_DECREF(bytes);
    }
    Py_DECREF(values);
    if (PyErr_Occurred()) LEAVE(exception(in, NAME(get_string)));
    LEAVE(drain_log(in, SLAVE_OK));
}

#define SETTER(function, call_name, type, method, convert) \
    int function(void *c, const unsigned int vr[], size_t nvr, type value[]) \
    { \
        ENTER \
        GOING_ON(NAME(call_name)) \
        PyObject *values = PyList_New((Py_ssize_t)nvr); \
        for (size_t i = 0; values && i < nvr; ++i) PyList_SetItem(values, (Py_ssize_t)i, convert(value[i])); \
        LEAVE(call_set(in, method, vr, nvr, values)); \
    }
SETTER(slave_set_integer, set_integer, const int, "set_integer", PyLong_FromLong)
SETTER(slave_set_boolean, set_boolean, const int, "set_boolean", PyBool_FromLong)
SETTER(slave_set_string, set_string, const char *const, "set_string", PyUnicode_FromString)
#undef SETTER

/* -- FMU state: python_slave_states.inc ---------------------------------------------------------- */

#include "python_slave_states.inc"

/* -- model exchange: python_slave_exchange.inc --------------------------------------------------- */

#include "python_slave_exchange.inc"
