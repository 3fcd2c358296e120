/*
 * Our FMUs' Python slave behind the FMI 2.0 co-simulation API, on Linux and Windows: what pythonfmu's export
 * library does (import the slave module from the FMU's resources, instantiate the Fmi2Slave class
 * named after the model, call its methods, forward its log queue), written for speed.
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

#include "fmi2Functions.h"
#include "python_build.h"  /* INNER_SUFFIX, the kinds of value reference (written from the Python side's constants) */


typedef struct {
    PyObject *slave, *cls, *kwargs, *log_queue, *strings;
    PyObject *do_step, *refresh;  /* the slave's bound methods of the hot path */
    fmi2CallbackFunctions host;
    char *name;
    double *reals;        /* the fast path's values, by value reference */
    unsigned char *kinds; /* what each value reference is (the enum above) */
    unsigned char stale;  /* outputs must be recomputed before they are read */
    int terminated;       /* the last step asks to end the simulation: refused (as pythonfmu says), or said so */
    double last_successful_time;
    size_t count;         /* value references with a kind */
    char *error_since;    /* the exception that put the instance in error (its first line), or NULL */
    int logging_on;       /* the host's debug logging (fmi2Instantiate, fmi2SetDebugLogging) */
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

/* -- logging ----------------------------------------------------------------------------------- */

/* The text goes as the message itself, unformatted: the front, the only caller of this library,
 * escapes it for an FMI 2.0 host (fmi2_front.c); FMI 3.0's messages are plain text. */
static void log_text(Instance *in, fmi2Status status, const char *category, const char *text)
{
    if (in->host.logger) in->host.logger(in->host.componentEnvironment, in->name, status, category, text);
}

/* The end of a call that returns `status`: the slave's queued messages handed to the host (all of
 * them with logging on, or when the call does not return fmi2OK; else none) and the queue emptied.
 * Returns `status`: a message's own status is its tag, not the call's. */
static fmi2Status drain_log(Instance *in, fmi2Status status)
{
    Py_ssize_t n = in->log_queue ? PyList_Size(in->log_queue) : 0;
    if (n <= 0) return status;
    for (Py_ssize_t i = 0; (in->logging_on || status != fmi2OK) && i < n; ++i) {
        PyObject *msg = PyList_GetItem(in->log_queue, i);
        PyObject *said = attribute(msg, "status");
        PyObject *category = attribute(msg, "category");
        PyObject *text = attribute(msg, "msg");
        PyObject *text_str = text ? PyObject_Str(text) : NULL;
        PyObject *category_str = category && category != Py_None ? PyObject_Str(category) : NULL;
        long s = said ? PyLong_AsLong(said) : (long)fmi2Error;
        if (s < fmi2OK || s > fmi2Pending) s = fmi2Error;
        const char *t = text_str ? PyUnicode_AsUTF8AndSize(text_str, NULL) : NULL;
        const char *c = category_str ? PyUnicode_AsUTF8AndSize(category_str, NULL) : NULL;
        PyErr_Clear();
        log_text(in, (fmi2Status)s, c ? c : "logAll", t ? t : "(a message that is not text)");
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
    return value >= fmi2OK && value <= fmi2Fatal ? (int)value : -1;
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

/* The pending Python exception as fmi2Error, naming the FMI function, with its traceback; the
 * instance is in error from then on (the first error is the one named). */
static fmi2Status exception(Instance *in, const char *function)
{
    char name[256], text[1600], first[2048];
    char *printed = take_exception(name, sizeof name, text, sizeof text);
    snprintf(first, sizeof first, "%s: the slave raised %s: %s", function, name[0] ? name : "an exception", text);
    drain_log(in, fmi2Error);
    size_t size = strlen(first) + (printed ? strlen(printed) : 0) + 2;
    char *message = malloc(size);
    if (message) snprintf(message, size, printed ? "%s\n%s" : "%s", first, printed);
    log_text(in, fmi2Error, "logStatusError", message ? message : first);
    free(message); free(printed);
    if (!in->error_since) in->error_since = strdup(first);
    return fmi2Error;
}

/* A call that would go on simulating, made while the instance is in error: refused. */
static fmi2Status refused(Instance *in, const char *function)
{
    char message[2400];
    snprintf(message, sizeof message, "%s refused: the instance is in error since %s (call fmi2Reset, or fmi2SetFMUstate with a "
             "state saved before the error)", function, in->error_since);
    log_text(in, fmi2Error, "logStatusError", message);
    return fmi2Error;
}
#define GOING_ON(function) if (in->error_since) LEAVE(refused(in, function));

/* The end of every call that entered Python: the result's fate (an exception, the status it
 * answers, else fmi2OK) and the log. */
static fmi2Status finish(Instance *in, PyObject *result, const char *function)
{
    if (!result) return exception(in, function);
    int status = answered(result);
    Py_DECREF(result);
    return drain_log(in, status < 0 ? fmi2OK : (fmi2Status)status);
}

#define GIL PyGILState_STATE gil_ = PyGILState_Ensure(); fmi2Status status_;
#define ENTER Instance *in = (Instance *)c; GIL
#define LEAVE(status) do { status_ = (status); PyGILState_Release(gil_); return status_; } while (0)

/* -- instantiation ----------------------------------------------------------------------------- */

/* The model identifier, of this library's file name; NULL with the reason in *problem. */
static char *own_model_identifier(const char **problem)
{
    char own[4096];
    *problem = "cannot tell the model identifier from this library's file name";
    if (!plat_path_of((const void *)&own_model_identifier, own, sizeof own)) return NULL;
    const char *base = plat_last_separator(own);
    base = base ? base + 1 : own;
    size_t n = strlen(base), suffix = strlen(INNER_SUFFIX);
    if (n <= suffix || strcmp(base + n - suffix, INNER_SUFFIX) != 0) return NULL;
    char *model = malloc(n - suffix + 1);
    if (!model) { *problem = "out of memory"; return NULL; }
    memcpy(model, base, n - suffix);
    model[n - suffix] = '\0';
    return model;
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

static char *first_line(const char *path)
{
    FILE *f = fopen(path, "r");
    if (!f) return NULL;
    char line[1024];
    char *got = fgets(line, sizeof line, f);
    fclose(f);
    if (!got) return NULL;
    line[strcspn(line, "\r\n")] = '\0';
    return strdup(line);
}

/* Before the fast path's memory goes: the slave that used it keeps copies of the values. */
static void detach(Instance *in)
{
    if (!in->reals || !in->slave) return;
    PyObject *r = call(in->slave, "_fmi_detach", NULL, NULL, NULL);
    if (!r) PyErr_Clear();
    Py_XDECREF(r);
}

/* The running interpreter's minor version (3.12 -> 12), or -1 with a Python error. */
static long running_minor(void)
{
    PyObject *version = PySys_GetObject("version_info");  /* borrowed */
    PyObject *minor = version ? PySequence_GetItem(version, 1) : NULL;
    long m = minor ? PyLong_AsLong(minor) : -1;
    Py_XDECREF(minor);
    return m;
}

/* `path` at the end of sys.path unless it is there already: 1, or -1 on an error. */
static int append_path(PyObject *sys_path, const char *path)
{
    PyObject *entry = PyUnicode_FromString(path);
    int present = entry ? PySequence_Contains(sys_path, entry) : -1;
    if (present == 0) present = PyList_Append(sys_path, entry) == 0 ? 1 : -1;
    Py_XDECREF(entry);
    return present < 0 ? -1 : 1;
}

/* A self-contained FMU carries the standard-library modules its slave imports.  When the
 * interpreter it runs in is of that version but was started by another FMU (of ours, carrying
 * other modules, or a default one), its own folders go at the end of sys.path: the modules the
 * interpreter has are its own, the ones it lacks come from this FMU.  1, or -1 on an error. */
static int append_own_stdlib(PyObject *sys_path)
{
    char own[4096];
    if (!plat_path_of((const void *)&append_own_stdlib, own, sizeof own)) return 1;
    long m = running_minor();
    if (m < 0) return -1;
    const char *separator = plat_last_separator(own);
    int n = separator ? (int)(separator - own) : 0;
    for (size_t i = 0; i < sizeof BUNDLED_STDLIB / sizeof BUNDLED_STDLIB[0]; ++i) {
        char path[4200], part[128];
        snprintf(part, sizeof part, BUNDLED_STDLIB[i], m);
        snprintf(path, sizeof path, "%.*s/" BUNDLED_HOME "/%s", n, own, part);
        if (plat_exists(path) && append_path(sys_path, path) < 0) return -1;
    }
    return 1;
}

/* The folders the FMU's resources/sys_path.txt lists, appended to sys.path (what the process has
 * comes first, what it lacks from them), those that are there: a line "site-packages" names a
 * folder of the resources (the model's pure-Python requirements, for any CPython); a line
 * "3.11 /a/path" a folder of the building machine's CPython 3.11 (cosim build-fmu
 * --site-packages), for a CPython 3.11 only; in a folder of the resources, "{python}" stands for
 * the running CPython and platform, "cp311-linux-x86_64" (a self-contained FMU's compiled
 * requirements, one folder for each Python it carries).  1, or -1 on an error. */
static int append_listed_paths(PyObject *sys_path, const char *resources)
{
    char list[4200], line[4200], path[8400];
    snprintf(list, sizeof list, "%s/sys_path.txt", resources);
    FILE *f = fopen(list, "r");
    if (!f) return 1;
    long m = running_minor();
    int result = m < 0 ? -1 : 1;
    while (result > 0 && fgets(line, sizeof line, f)) {
        line[strcspn(line, "\r\n")] = '\0';
        int major = 0, minor = 0, used = 0;
        if (sscanf(line, "%d.%d %n", &major, &minor, &used) == 2) {  /* then `used` is where the path begins */
            if (major != 3 || minor != m) continue;
            snprintf(path, sizeof path, "%s", line + used);
        } else if (line[0] && line[0] != '#') {
            char *python = strstr(line, "{python}");
            if (python) {
                *python = '\0';
                snprintf(path, sizeof path, "%s/%scp3%ld-" PLAT_PYTHON_PLATFORM "%s", resources, line, m, python + strlen("{python}"));
            } else {
                snprintf(path, sizeof path, "%s/%s", resources, line);
            }
        } else {
            continue;
        }
        if (plat_exists(path)) result = append_path(sys_path, path);
    }
    fclose(f);
    return result;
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
    detach(in);  /* fmi2Reset: the old slave keeps copies, our memory goes */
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

fmi2Component fmi2Instantiate(fmi2String instanceName, fmi2Type fmuType, fmi2String fmuGUID,
                              fmi2String fmuResourceLocation, const fmi2CallbackFunctions *functions,
                              fmi2Boolean visible, fmi2Boolean loggingOn)
{
    (void)fmuGUID;
    Instance *in = calloc(1, sizeof *in);
    char *name = strdup(instanceName ? instanceName : "");
    if (!in || !name || !functions) {
        if (functions && functions->logger)
            functions->logger(functions->componentEnvironment, instanceName, fmi2Fatal, "logStatusFatal", "fmi2Instantiate: out of memory");
        free(in); free(name);
        return NULL;
    }
    in->host = *functions;
    in->name = name;
    in->logging_on = loggingOn;
    char problem[4200] = "";
    const char *no_model = "", *no_resources = "";
    char *model = own_model_identifier(&no_model), *resources = resource_path(fmuResourceLocation, &no_resources), *module = NULL;
    if (fmuType != fmi2CoSimulation) snprintf(problem, sizeof problem, "this FMU supports co-simulation only");
    else if (!model) snprintf(problem, sizeof problem, "%s", no_model);
    else if (!resources) snprintf(problem, sizeof problem, "%s", no_resources);
    if (!problem[0]) {
        char path[4096];
        snprintf(path, sizeof path, "%s/slavemodule.txt", resources);
        if (!(module = first_line(path))) snprintf(problem, sizeof problem, "cannot read %s", path);
    }
    if (problem[0]) {
        log_text(in, fmi2Fatal, "logStatusFatal", problem);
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
    }
    Py_XDECREF(folder);
    if (!ok) {
        exception(in, "fmi2Instantiate");
        free(in->error_since);
        Py_XDECREF(in->do_step); Py_XDECREF(in->refresh);
        Py_XDECREF(in->slave); Py_XDECREF(in->cls); Py_XDECREF(in->kwargs); Py_XDECREF(in->log_queue); Py_XDECREF(in->strings);
        PyGILState_Release(gil);
        free(model); free(resources); free(module); free(in->reals); free(in->kinds); free(in->name); free(in);
        return NULL;
    }
    drain_log(in, fmi2OK);
    PyGILState_Release(gil);
    free(model); free(resources); free(module);
    return in;
}

void fmi2FreeInstance(fmi2Component c)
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

const char *fmi2GetTypesPlatform(void) { return fmi2TypesPlatform; }
const char *fmi2GetVersion(void) { return fmi2Version; }

fmi2Status fmi2SetDebugLogging(fmi2Component c, fmi2Boolean loggingOn, size_t nCategories, const fmi2String categories[])
{
    (void)nCategories; (void)categories;  /* the library in front filters the categories */
    ((Instance *)c)->logging_on = loggingOn;
    return fmi2OK;
}

fmi2Status fmi2SetupExperiment(fmi2Component c, fmi2Boolean toleranceDefined, fmi2Real tolerance,
                               fmi2Real startTime, fmi2Boolean stopTimeDefined, fmi2Real stopTime)
{
    ENTER
    GOING_ON("fmi2SetupExperiment")
    PyObject *stop = stopTimeDefined ? PyFloat_FromDouble(stopTime) : (Py_INCREF(Py_None), Py_None);
    PyObject *tol = toleranceDefined ? PyFloat_FromDouble(tolerance) : (Py_INCREF(Py_None), Py_None);
    in->last_successful_time = startTime;
    PyObject *start = PyFloat_FromDouble(startTime);
    PyObject *r = start && stop && tol ? call(in->slave, "setup_experiment", start, stop, tol) : NULL;
    Py_XDECREF(start); Py_XDECREF(stop); Py_XDECREF(tol);
    LEAVE(finish(in, r, "fmi2SetupExperiment"));
}

#define SIMPLE(fmi, method) \
    fmi2Status fmi(fmi2Component c) { ENTER GOING_ON(#fmi) PyObject *r = call(in->slave, method, NULL, NULL, NULL); LEAVE(finish(in, r, #fmi)); }
SIMPLE(fmi2EnterInitializationMode, "enter_initialization_mode")
SIMPLE(fmi2ExitInitializationMode, "exit_initialization_mode")
SIMPLE(fmi2Terminate, "terminate")
#undef SIMPLE

fmi2Status fmi2Reset(fmi2Component c)
{
    ENTER
    if (!make_slave(in)) LEAVE(exception(in, "fmi2Reset"));
    free(in->error_since);
    in->error_since = NULL;  /* a new slave: out of error */
    LEAVE(drain_log(in, fmi2OK));
}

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

fmi2Status fmi2DoStep(fmi2Component c, fmi2Real currentCommunicationPoint, fmi2Real communicationStepSize, fmi2Boolean noSetFMUStatePriorToCurrentPoint)
{
    (void)noSetFMUStatePriorToCurrentPoint;
    ENTER
    GOING_ON("fmi2DoStep")
    PyObject *t = PyFloat_FromDouble(currentCommunicationPoint), *h = PyFloat_FromDouble(communicationStepSize);
    PyObject *r = t && h ? PyObject_CallFunctionObjArgs(in->do_step, t, h, NULL) : NULL;
    Py_XDECREF(t); Py_XDECREF(h);
    if (!r) LEAVE(exception(in, "fmi2DoStep"));
    int status = answered(r), accepted = status >= 0 ? status <= fmi2Warning : PyObject_IsTrue(r);
    int ends = accepted > 0 && r != Py_True && ends_simulation(r);
    int none = r == Py_None;
    Py_DECREF(r);
    if (accepted < 0) LEAVE(exception(in, "fmi2DoStep"));
    if (status < 0) status = accepted ? fmi2OK : fmi2Discard;
    /* a step is taken whole or refused whole: refused, the slave is where the step began (which a
     * state restored since may have moved from the end of the last step taken) */
    in->last_successful_time = currentCommunicationPoint + (accepted ? communicationStepSize : 0.0);
    in->terminated = !accepted || ends;
    drain_log(in, (fmi2Status)status);
    if (none) {  /* pythonfmu's rule (a false answer is a refused step), and the reason said: the usual slip */
        char message[200];
        snprintf(message, sizeof message, "fmi2DoStep at t = %.9g s: do_step returned None, which refuses the step "
                 "(fmi2Discard): a do_step returns True for a step taken", currentCommunicationPoint);
        log_text(in, fmi2Discard, "logStatusDiscard", message);
    }
    LEAVE((fmi2Status)status);
}

fmi2Status fmi2CancelStep(fmi2Component c) { (void)c; return fmi2Error; }  /* fmi2DoStep never returns fmi2Pending */

/* -- values ------------------------------------------------------------------------------------ */

/* The slow path: the slave's own method on lists, for whatever the fast path does not serve. */
static PyObject *vr_list(const fmi2ValueReference vr[], size_t nvr)
{
    PyObject *list = PyList_New((Py_ssize_t)nvr);
    for (size_t i = 0; list && i < nvr; ++i) PyList_SetItem(list, (Py_ssize_t)i, PyLong_FromUnsignedLong(vr[i]));
    return list;
}

static PyObject *call_get(Instance *in, const char *method, const fmi2ValueReference vr[], size_t nvr)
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

static fmi2Status call_set(Instance *in, const char *method, const fmi2ValueReference vr[], size_t nvr, PyObject *values)
{
    PyObject *vrs = vr_list(vr, nvr);
    PyObject *r = vrs && values ? call(in->slave, method, vrs, values, NULL) : NULL;
    Py_XDECREF(vrs); Py_XDECREF(values);
    return finish(in, r, method);
}

static int all_fast(const Instance *in, const fmi2ValueReference vr[], size_t nvr, int output)
{
    if (!in->reals) return 0;
    for (size_t i = 0; i < nvr; ++i) {
        if (vr[i] >= in->count) return 0;
        unsigned char k = in->kinds[vr[i]];
        if (output ? k != KIND_OUTPUT && k != KIND_INPUT && k != KIND_INPUT_NO_FEEDTHROUGH : k != KIND_INPUT && k != KIND_INPUT_NO_FEEDTHROUGH) return 0;
    }
    return 1;
}

fmi2Status fmi2GetReal(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, fmi2Real value[])
{
    Instance *in = (Instance *)c;
    if (all_fast(in, vr, nvr, 1)) {
        fmi2Status s = fmi2OK;
        if (in->stale) {
            PyGILState_STATE gil = PyGILState_Ensure();
            PyObject *r = PyObject_CallObject(in->refresh, NULL);
            s = finish(in, r, "fmi2GetReal");
            PyGILState_Release(gil);
            if (s > fmi2Warning) return s;
        }
        for (size_t i = 0; i < nvr; ++i) value[i] = in->reals[vr[i]];
        return s;  /* a warning logged while refreshing is the call's status too */
    }
    GIL
    PyObject *values = call_get(in, "get_real", vr, nvr);
    if (!values) LEAVE(exception(in, "fmi2GetReal"));
    for (size_t i = 0; i < nvr; ++i) value[i] = PyFloat_AsDouble(PyList_GetItem(values, (Py_ssize_t)i));
    Py_DECREF(values);
    if (PyErr_Occurred()) LEAVE(exception(in, "fmi2GetReal"));
    LEAVE(drain_log(in, fmi2OK));
}

fmi2Status fmi2SetReal(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, const fmi2Real value[])
{
    Instance *in = (Instance *)c;
    if (in->error_since) return refused(in, "fmi2SetReal");
    if (all_fast(in, vr, nvr, 0)) {
        size_t i = 0;
        while (i < nvr && isfinite(value[i])) ++i;
        if (i == nvr) {  /* finite inputs: taken as they are; anything else the slave itself refuses */
            for (i = 0; i < nvr; ++i) {
                in->reals[vr[i]] = value[i];
                if (in->kinds[vr[i]] == KIND_INPUT) in->stale = 1;
            }
            return fmi2OK;
        }
    }
    GIL
    PyObject *values = PyList_New((Py_ssize_t)nvr);
    for (size_t i = 0; values && i < nvr; ++i) PyList_SetItem(values, (Py_ssize_t)i, PyFloat_FromDouble(value[i]));
    LEAVE(call_set(in, "set_real", vr, nvr, values));
}

fmi2Status fmi2GetInteger(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, fmi2Integer value[])
{
    ENTER
    PyObject *values = call_get(in, "get_integer", vr, nvr);
    if (!values) LEAVE(exception(in, "fmi2GetInteger"));
    for (size_t i = 0; i < nvr; ++i) value[i] = (fmi2Integer)PyLong_AsLong(PyList_GetItem(values, (Py_ssize_t)i));
    Py_DECREF(values);
    if (PyErr_Occurred()) LEAVE(exception(in, "fmi2GetInteger"));
    LEAVE(drain_log(in, fmi2OK));
}

fmi2Status fmi2GetBoolean(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, fmi2Boolean value[])
{
    ENTER
    PyObject *values = call_get(in, "get_boolean", vr, nvr);
    if (!values) LEAVE(exception(in, "fmi2GetBoolean"));
    for (size_t i = 0; i < nvr; ++i) value[i] = PyObject_IsTrue(PyList_GetItem(values, (Py_ssize_t)i)) == 1;
    Py_DECREF(values);
    if (PyErr_Occurred()) LEAVE(exception(in, "fmi2GetBoolean"));
    LEAVE(drain_log(in, fmi2OK));
}

fmi2Status fmi2GetString(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, fmi2String value[])
{
    ENTER
    PyObject *values = call_get(in, "get_string", vr, nvr);
    if (!values) LEAVE(exception(in, "fmi2GetString"));
    PyList_SetSlice(in->strings, 0, PyList_Size(in->strings), NULL);  /* valid until the next call */
    for (size_t i = 0; i < nvr; ++i) {
        PyObject *bytes = PyUnicode_AsUTF8String(PyList_GetItem(values, (Py_ssize_t)i));
        if (!bytes) break;
        PyList_Append(in->strings, bytes);
        value[i] = PyBytes_AsString(bytes);
        Py_DECREF(bytes);
    }
    Py_DECREF(values);
    if (PyErr_Occurred()) LEAVE(exception(in, "fmi2GetString"));
    LEAVE(drain_log(in, fmi2OK));
}

#define SETTER(fmi, type, method, convert) \
    fmi2Status fmi(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, const type value[]) \
    { \
        ENTER \
        GOING_ON(#fmi) \
        PyObject *values = PyList_New((Py_ssize_t)nvr); \
        for (size_t i = 0; values && i < nvr; ++i) PyList_SetItem(values, (Py_ssize_t)i, convert(value[i])); \
        LEAVE(call_set(in, method, vr, nvr, values)); \
    }
SETTER(fmi2SetInteger, fmi2Integer, "set_integer", PyLong_FromLong)
SETTER(fmi2SetBoolean, fmi2Boolean, "set_boolean", PyBool_FromLong)
SETTER(fmi2SetString, fmi2String, "set_string", PyUnicode_FromString)
#undef SETTER

/* -- FMU state: python_slave_states.inc ---------------------------------------------------------- */

#include "python_slave_states.inc"

/* -- what our FMUs do not offer (their modelDescription says so) --------------------------------- */

static fmi2Status unsupported(fmi2Component c, const char *function)
{
    Instance *in = (Instance *)c;
    char message[256];
    snprintf(message, sizeof message, "%s is not supported by this FMU", function);
    log_text(in, fmi2Error, "logStatusError", message);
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
    *value = ((Instance *)c)->last_successful_time;
    return fmi2OK;
}

fmi2Status fmi2GetBooleanStatus(fmi2Component c, const fmi2StatusKind s, fmi2Boolean *value)
{
    if (s != fmi2Terminated) return fmi2Discard;
    *value = ((Instance *)c)->terminated ? fmi2True : fmi2False;
    return fmi2OK;
}
